// SPDX-License-Identifier: Apache-2.0
// The socket server's workers: requests that read or change storage run here, off the loop
// (private to plumb::daemon; docs/protocol.md "Transport").
//
// Two lanes, one thread each, each with a bounded queue: `read` (history, events, calib.show,
// calib.history, latest from storage) and `change` (calib.apply, calib.rollback, which wait on
// the storage writer). Each thread has its own read connection. Answers are posted back to
// the loop: event_fd() becomes readable and take_done() hands them over. A job whose client
// has left is skipped when it has not started (changes still complete: the writer has them).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "plumb/result.hpp"
#include "plumb/unique_fd.hpp"
#include "reprocess.hpp"
#include "request_handler.hpp"

namespace plumb::daemon {

class Runtime;

struct WorkerJob {
  int client_key = -1;              // the client's fd when the job was queued ...
  std::uint64_t client_serial = 0;  // ... and its serial (fds are reused)
  std::shared_ptr<std::atomic<bool>> client_gone;
  SlowRequest request;
};

struct WorkerDone {
  int client_key = -1;
  std::uint64_t client_serial = 0;
  std::string reply;
};

class RequestWorker {
 public:
  // hook (tests): runs on the worker thread before each job.
  static Result<std::unique_ptr<RequestWorker>> start(
      Runtime& runtime, std::size_t queue_capacity,
      std::function<void(const protocol::Request&)> hook = {});
  ~RequestWorker();  // stops both lanes (a wait on the writer ends within 50 ms)
  RequestWorker(const RequestWorker&) = delete;
  RequestWorker& operator=(const RequestWorker&) = delete;

  [[nodiscard]] int event_fd() const noexcept { return event_.get(); }
  // False (and the job untouched) when the lane's queue is full.
  bool submit(WorkerJob& job);
  [[nodiscard]] bool full(Lane lane) const;
  // The answers ready so far (reads the eventfd).
  std::vector<WorkerDone> take_done();

 private:
  struct LaneState {
    Lane lane = Lane::read;
    std::deque<WorkerJob> queue;
    std::thread thread;
    std::optional<storage::Reader> reader;
    std::string reader_path;
    std::deque<WorkerJob> late;  // changes that timed out, completed in order (change lane)
  };
  RequestWorker(Runtime& runtime, std::size_t queue_capacity,
                std::function<void(const protocol::Request&)> hook);
  void run(LaneState& lane);
  void finish_late(LaneState& lane);
  storage::Reader* reader_for(LaneState& lane, const std::string& path);
  void post(WorkerDone done);

  Runtime& runtime_;
  std::size_t capacity_;
  std::function<void(const protocol::Request&)> hook_;
  UniqueFd event_;
  mutable std::mutex mu_;  // guards the queues, done_ and stop_
  std::condition_variable cv_;
  LaneState read_;
  LaneState change_;
  std::vector<WorkerDone> done_;
  std::atomic<bool> stop_{false};
  std::unique_ptr<Reprocessor> reprocessor_;  // calib apply --reprocess-from jobs
};

}  // namespace plumb::daemon
