// SPDX-License-Identifier: Apache-2.0
// plumbd's logging: spdlog to stderr, with journald priority prefixes when stderr is the
// journal, repeats rate-limited.
//
// systemd's journal reads a "<N>" prefix on a stderr line as its syslog priority
// (sd-daemon(3): SD_ERR "<3>", SD_WARNING "<4>", SD_INFO "<6>", SD_DEBUG "<7>"). The prefix
// is written only when the fd is the journal's stream: systemd sets JOURNAL_STREAM to
// "DEV:INODE" of the stream it connected stderr to (systemd.exec(5), "Environment variables
// set or propagated by the service manager"), and fstat(2) of the fd must give the same
// pair; on a terminal, a pipe or a file the lines carry no prefix. A dead
// sensor logs the same message every poll; identical messages (same logger, level and text
// after digits are masked) are written at most once per window, and the next one written
// says how many were suppressed.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

namespace spdlog {
class logger;
}

namespace plumb::daemon {

struct LoggingOptions {
  std::string level = "info";         // trace, debug, info, warning, error
  std::int64_t repeat_window_s = 60;  // 0: no rate limiting
  int fd = 2;                         // where lines go (stderr; tests pass a pipe)
};

// True when fd is the stream JOURNAL_STREAM names (its st_dev:st_ino, decimal).
bool is_journal_stream(int fd);

// Creates the logger and makes it spdlog's default. Safe to call again on reload.
std::shared_ptr<spdlog::logger> setup_logging(const LoggingOptions& options);

}  // namespace plumb::daemon
