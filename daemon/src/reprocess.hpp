// SPDX-License-Identifier: Apache-2.0
// The background re-correction of `calib apply --reprocess-from` (docs/protocol.md
// calib.reprocess.status; docs/storage.md reprocess_jobs). Private to plumb::daemon.
//
// One thread. It takes the oldest job in state "running" from the reprocess_jobs table
// (so jobs left running by a stop or a crash resume at start, at their stored next_utc_ns),
// reads a bounded chunk of stored samples with its own read connection, corrects their raw
// values under the job's calibration and hands the chunk to the writer as one command
// (Writer::reprocess_chunk: the re-correction, the rollup rebuild of the hours touched and
// the job's progress in one transaction). It waits for that command before reading the next
// chunk, so the writer's normal sample batches run between chunks: a batch waits at most one
// chunk. Polling itself never waits on the writer (enqueue is non-blocking).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "plumb/config/config.hpp"

namespace plumb::daemon {

class Runtime;

struct ReprocessOptions {
  std::int64_t chunk_samples = 2000;  // samples per writer command
  std::int64_t idle_poll_ms = 1000;   // retry delay while the table cannot be read
  std::int64_t pause_between_ms = 5;  // between chunks, after the writer answered
};

class Reprocessor {
 public:
  Reprocessor(Runtime& runtime, config::Config config, ReprocessOptions options = {});
  ~Reprocessor();  // stops within one chunk; the job stays "running" and resumes next start
  Reprocessor(const Reprocessor&) = delete;
  Reprocessor& operator=(const Reprocessor&) = delete;

  void wake();  // a new job was queued: the thread sleeps until then

 private:
  void run();

  Runtime& runtime_;
  config::Config config_;
  ReprocessOptions options_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool woken_ = false;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace plumb::daemon
