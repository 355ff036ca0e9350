// SPDX-License-Identifier: Apache-2.0
// The socket server's worker lanes: bounded queues, one thread each, answers posted to the
// loop through an eventfd (request_worker.hpp).
#include "request_worker.hpp"

#include <fmt/format.h>
#include <pthread.h>
#include <spdlog/spdlog.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>

#include "plumb/daemon/runtime.hpp"

namespace plumb::daemon {

RequestWorker::RequestWorker(Runtime& runtime, std::size_t queue_capacity,
                             std::function<void(const protocol::Request&)> hook)
    : runtime_(runtime), capacity_(queue_capacity), hook_(std::move(hook)) {
  read_.lane = Lane::read;
  change_.lane = Lane::change;
}

Result<std::unique_ptr<RequestWorker>> RequestWorker::start(
    Runtime& runtime, std::size_t queue_capacity,
    std::function<void(const protocol::Request&)> hook) {
  std::unique_ptr<RequestWorker> w(new RequestWorker(runtime, queue_capacity, std::move(hook)));
  w->event_ = UniqueFd(::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC));
  if (!w->event_.valid())
    return fail(Errc::io_error, fmt::format("eventfd: {}", std::strerror(errno)));
  // Jobs left running by an earlier stop resume now. Made before the lanes run: they wake it.
  w->reprocessor_ = std::make_unique<Reprocessor>(runtime, runtime.config());
  w->read_.thread = std::thread([p = w.get()] { p->run(p->read_); });
  w->change_.thread = std::thread([p = w.get()] { p->run(p->change_); });
  pthread_setname_np(w->read_.thread.native_handle(), "req-read");
  pthread_setname_np(w->change_.thread.native_handle(), "req-change");
  return w;
}

RequestWorker::~RequestWorker() {
  {
    std::lock_guard lk(mu_);
    stop_.store(true);
  }
  cv_.notify_all();
  for (auto* l : {&read_, &change_}) {
    if (l->thread.joinable()) l->thread.join();
  }
  reprocessor_.reset();  // after the lanes, which wake it
}

bool RequestWorker::full(Lane lane) const {
  std::lock_guard lk(mu_);
  return (lane == Lane::read ? read_ : change_).queue.size() >= capacity_;
}

bool RequestWorker::submit(WorkerJob& job) {
  {
    std::lock_guard lk(mu_);
    auto& l = job.request.lane == Lane::read ? read_ : change_;
    if (l.queue.size() >= capacity_) return false;
    l.queue.push_back(std::move(job));
  }
  cv_.notify_all();
  return true;
}

std::vector<WorkerDone> RequestWorker::take_done() {
  std::uint64_t n = 0;
  (void)!::read(event_.get(), &n, sizeof n);  // EAGAIN when nothing new: fine
  std::lock_guard lk(mu_);
  std::vector<WorkerDone> out;
  out.swap(done_);
  return out;
}

void RequestWorker::post(WorkerDone done) {
  {
    std::lock_guard lk(mu_);
    done_.push_back(std::move(done));
  }
  const std::uint64_t one = 1;
  (void)!::write(event_.get(), &one, sizeof one);
}

storage::Reader* RequestWorker::reader_for(LaneState& lane, const std::string& path) {
  if (lane.reader && lane.reader_path == path) return &*lane.reader;
  lane.reader.reset();
  auto r = storage::Reader::open(path);
  if (!r) {
    spdlog::warn("socket: cannot open {} for reading: {}", path, r.error().message);
    return nullptr;
  }
  lane.reader.emplace(std::move(*r));
  lane.reader_path = path;
  return &*lane.reader;
}

// Changes whose writer answer came after their client got storage_timeout: the pipeline
// uses them now, in the order the writer took them (it answers in that order).
void RequestWorker::finish_late(LaneState& lane) {
  while (!lane.late.empty()) {
    auto& job = lane.late.front();
    if (job.request.stored.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return;
    // The lane's connection may be in use by the job that called us: only its own path.
    std::optional<storage::Reader> other;
    storage::Reader* rd = nullptr;
    if (lane.reader && lane.reader_path == job.request.db_path) {
      rd = &*lane.reader;
    } else if (auto r = storage::Reader::open(job.request.db_path)) {
      other.emplace(std::move(*r));
      rd = &*other;
    }
    const std::string reply = finish_change(job.request, rd, runtime_);
    spdlog::info("socket: {} of {} by {} completed after its timeout: {}",
                 protocol::to_string(job.request.request.method), job.request.request.sensor,
                 job.request.peer, reply.substr(0, std::min<std::size_t>(reply.size(), 200)));
    if (job.request.request.method == protocol::Method::calib_apply && reprocessor_)
      reprocessor_->wake();
    lane.late.pop_front();
  }
}

void RequestWorker::run(LaneState& lane) {
  for (;;) {
    std::optional<WorkerJob> job;
    {
      std::unique_lock lk(mu_);
      const auto ready = [&] { return stop_.load() || !lane.queue.empty(); };
      if (lane.late.empty()) {
        cv_.wait(lk, ready);
      } else {
        cv_.wait_for(lk, std::chrono::milliseconds(100), ready);
      }
      if (stop_.load()) return;
      if (!lane.queue.empty()) {
        job.emplace(std::move(lane.queue.front()));
        lane.queue.pop_front();
      }
    }
    finish_late(lane);
    if (!job) continue;
    const bool change = job->request.lane == Lane::change;
    // A read for a client that left costs nothing more; a change is completed regardless
    // (the writer has it, and the pipeline must follow storage).
    if (!change && job->client_gone->load()) continue;
    if (hook_) hook_(job->request.request);
    auto answer = answer_slow(job->request, reader_for(lane, job->request.db_path), runtime_, stop_,
                              [&] { finish_late(lane); });
    // A reader opened while the -shm file is not writable (a database chmod 444: SQLite
    // creates -wal and -shm with its mode) makes SQLite's per-process wal-index of that file
    // read-only for every connection of this process, the writer's reopen included, for as
    // long as it stays open: the writer could not resume after the mode is fixed (issue 17
    // item 4; StorageRecovery.ReadOnlyFileFixedByChmodIsPickedUpOnceReadersOfTheFaultAreClosed).
    // Such a reader is not kept between requests.
    if (lane.reader && ::access((lane.reader_path + "-shm").c_str(), W_OK) != 0) {
      lane.reader.reset();
    }
    // A calib.apply with reprocess_from has stored its job by now: the reprocessor, asleep
    // until a job exists, looks at the table.
    if (change && job->request.request.method == protocol::Method::calib_apply && reprocessor_)
      reprocessor_->wake();
    WorkerDone done{job->client_key, job->client_serial, std::move(answer.reply)};
    if (answer.pending) lane.late.push_back(std::move(*job));
    post(std::move(done));
  }
}

}  // namespace plumb::daemon
