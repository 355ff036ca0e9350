// SPDX-License-Identifier: Apache-2.0
// plumbd's logging sink: journald priority prefixes and repeat suppression (see logging.hpp).
#include "plumb/daemon/logging.hpp"

#include <spdlog/sinks/base_sink.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <string>
#include <unordered_map>

namespace plumb::daemon {
namespace {

// sd-daemon(3) priority prefixes, by spdlog level.
const char* priority_prefix(spdlog::level::level_enum l) {
  switch (l) {
    case spdlog::level::critical:
      return "<2>";
    case spdlog::level::err:
      return "<3>";
    case spdlog::level::warn:
      return "<4>";
    case spdlog::level::info:
      return "<6>";
    default:
      return "<7>";  // debug, trace
  }
}

class JournalSink final : public spdlog::sinks::base_sink<std::mutex> {
 public:
  JournalSink(int fd, std::int64_t window_s)
      : fd_(fd), window_(std::chrono::seconds(window_s)), prefix_(is_journal_stream(fd)) {}

 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    const auto now = std::chrono::steady_clock::now();
    std::size_t suppressed = 0;
    if (window_.count() > 0) {
      std::string key =
          fmt::format("{}|{}|", static_cast<int>(msg.level),
                      std::string_view(msg.logger_name.data(), msg.logger_name.size()));
      // Numbers vary between repeats ("timeout after 203 ms"); names with digits ("L1",
      // "ttyUSB0") do not: mask digit runs that do not follow a letter.
      bool in_run = false;       // inside a run of letters and digits
      bool run_is_name = false;  // ... that began with a letter
      for (char c : std::string_view(msg.payload.data(), msg.payload.size())) {
        const auto u = static_cast<unsigned char>(c);
        if (std::isalnum(u) == 0) {
          in_run = false;
          key.push_back(c);
          continue;
        }
        if (!in_run) {
          in_run = true;
          run_is_name = std::isalpha(u) != 0;
        }
        if (std::isdigit(u) != 0 && !run_is_name) {
          if (key.back() != '#') key.push_back('#');
        } else {
          key.push_back(c);
        }
      }
      if (seen_.size() > kMaxKeys) prune(now);
      auto [it, fresh] = seen_.try_emplace(std::move(key), Entry{now, 0});
      if (!fresh) {
        if (now - it->second.last < window_) {
          ++it->second.suppressed;
          return;
        }
        suppressed = it->second.suppressed;
        it->second = Entry{now, 0};
      }
    }
    spdlog::memory_buf_t formatted;
    if (suppressed > 0) {
      const std::string payload = fmt::format(
          "[{} similar message{} suppressed] {}", suppressed, suppressed == 1 ? "" : "s",
          std::string_view(msg.payload.data(), msg.payload.size()));
      spdlog::details::log_msg copy = msg;
      copy.payload = payload;
      formatter_->format(copy, formatted);
    } else {
      formatter_->format(msg, formatted);
    }
    std::string line = prefix_ ? priority_prefix(msg.level) : "";
    line.append(formatted.data(), formatted.size());
    write_all(line);
  }

  void flush_() override {}

 private:
  struct Entry {
    std::chrono::steady_clock::time_point last;
    std::size_t suppressed;
  };
  static constexpr std::size_t kMaxKeys = 4096;

  void prune(std::chrono::steady_clock::time_point now) {
    for (auto it = seen_.begin(); it != seen_.end();) {
      it = now - it->second.last >= window_ ? seen_.erase(it) : std::next(it);
    }
    if (seen_.size() > kMaxKeys) seen_.clear();  // a flood of distinct messages
  }

  void write_all(const std::string& s) const {
    std::size_t off = 0;
    while (off < s.size()) {
      const ssize_t n = ::write(fd_, s.data() + off, s.size() - off);
      if (n <= 0) return;  // nowhere left to report a logging failure
      off += static_cast<std::size_t>(n);
    }
  }

  int fd_;
  std::chrono::seconds window_;
  bool prefix_;  // the fd is the journal's stream: "<N>" priorities
  std::unordered_map<std::string, Entry> seen_;
};

}  // namespace

bool is_journal_stream(int fd) {
  const char* env = std::getenv("JOURNAL_STREAM");
  if (env == nullptr || *env == '\0') return false;
  std::uintmax_t dev = 0;
  std::uintmax_t ino = 0;
  char tail = 0;
  if (std::sscanf(env, "%" SCNuMAX ":%" SCNuMAX "%c", &dev, &ino, &tail) != 2) return false;
  struct stat st {};
  if (::fstat(fd, &st) != 0) return false;
  return static_cast<std::uintmax_t>(st.st_dev) == dev &&
         static_cast<std::uintmax_t>(st.st_ino) == ino;
}

std::shared_ptr<spdlog::logger> setup_logging(const LoggingOptions& options) {
  auto sink = std::make_shared<JournalSink>(options.fd, options.repeat_window_s);
  // The journal adds its own time stamps; keep the line short: "plumbd: warning: text".
  sink->set_pattern("%n: %l: %v");
  auto logger = std::make_shared<spdlog::logger>("plumbd", sink);
  logger->set_level(spdlog::level::from_str(options.level == "warning" ? "warn" : options.level));
  logger->flush_on(spdlog::level::trace);
  spdlog::set_default_logger(logger);
  return logger;
}

}  // namespace plumb::daemon
