// SPDX-License-Identifier: Apache-2.0
// The socket server in-process, with a real Runtime polling plumbsim over ptys and a real
// SQLite file: storage requests run on worker lanes, so a held one does not delay `latest`
// from another client, replies keep request order per client, a full lane answers busy, a
// client that left costs nothing, and a storage writer that does not answer gives
// storage_timeout, the change being applied when it does (docs/protocol.md).
#include <grp.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <sqlite3.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>

#include "plumb/config/config.hpp"
#include "plumb/daemon/runtime.hpp"
#include "plumb/daemon/socket_server.hpp"
#include "process_util.hpp"
#include "raw_conn.hpp"

namespace {

using namespace std::chrono_literals;
using json = nlohmann::json;
using plumb::testing::Child;
using plumb::testing::Conn;
using plumb::testing::TempDir;

// Holds worker requests of one method until released (or 60 s, so a failure cannot hang).
class Gate {
 public:
  void enter(const std::string& method) {
    std::unique_lock lk(mu_);
    ++entered_[method];
    cv_.notify_all();
    if (method != held_) return;
    cv_.wait_for(lk, 60s, [&] { return released_; });
  }
  void hold(std::string method) {
    std::lock_guard lk(mu_);
    held_ = std::move(method);
    released_ = false;
  }
  void release() {
    std::lock_guard lk(mu_);
    released_ = true;
    cv_.notify_all();
  }
  bool wait_entered(const std::string& method, int n, std::chrono::milliseconds timeout) {
    std::unique_lock lk(mu_);
    return cv_.wait_for(lk, timeout, [&] { return entered_[method] >= n; });
  }
  int entered(const std::string& method) {
    std::lock_guard lk(mu_);
    return entered_[method];
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::map<std::string, int> entered_;
  std::string held_;
  bool released_ = true;
};

// plumbsim's tower3 behind an in-process Runtime and SocketServer, serviced by a loop thread
// as plumbd's main loop does.
class SocketWorker : public ::testing::Test {
 protected:
  void SetUp() override {
    std::system(("mkdir -p '" + dir_ / "bus" + "' '" + dir_ / "state" + "' '" + dir_ / "run" + "'")
                    .c_str());
    sim_ = std::make_unique<Child>(
        std::vector<std::string>{PLUMBSIM_PATH, "--scenario", PLUMB_SCENARIO, "--link-dir",
                                 dir_ / "bus"},
        std::map<std::string, std::string>{}, dir_ / "sim.out", dir_ / "sim.err");
    ASSERT_TRUE(plumb::testing::wait_for_text(dir_ / "sim.out", "\"bus\":\"bus1\"", 20s))
        << plumb::testing::read_file(dir_ / "sim.err");
    setenv("PLUMB_BUS_DIR", (dir_ / "bus").c_str(), 1);
    setenv("STATE_DIRECTORY", (dir_ / "state").c_str(), 1);
    setenv("RUNTIME_DIRECTORY", (dir_ / "run").c_str(), 1);
    auto cfg = plumb::config::parse(plumb::config::embedded_default(), "embedded");
    ASSERT_TRUE(cfg) << cfg.error().message();
    db_path_ = cfg->storage.path;
    auto rt = plumb::daemon::Runtime::start(std::move(*cfg));
    ASSERT_TRUE(rt) << rt.error().message;
    runtime_ = std::move(*rt);

    plumb::daemon::SocketServerOptions so;
    so.path = dir_ / "run/plumbd.sock";
    socket_ = so.path;
    // This process's own group reads and changes (root or not).
    const group* g = getgrgid(getgid());
    ASSERT_NE(g, nullptr);
    so.read_group = g->gr_name;
    so.admin_group = g->gr_name;
    so.worker_queue = 2;
    so.storage_wait = 1000ms;
    so.worker_hook = [this](const plumb::protocol::Request& r) {
      gate_.enter(plumb::protocol::to_string(r.method));
    };
    auto server = plumb::daemon::SocketServer::start(*runtime_, so);
    ASSERT_TRUE(server) << server.error().message;
    server_ = std::move(*server);
    loop_ = std::thread([this] {
      while (!stop_.load()) {
        const int t = server_->timeout_ms();
        pollfd p{server_->fd(), POLLIN, 0};
        (void)poll(&p, 1, t < 0 || t > 50 ? 50 : t);
        server_->service();
      }
    });
    // Ready when every sensor has a polled sample (then `latest` is answered from memory).
    const auto deadline = std::chrono::steady_clock::now() + 30s;
    bool ready = false;
    while (!ready && std::chrono::steady_clock::now() < deadline) {
      Conn c(socket_);
      auto s = c.call_request({{"id", 0}, {"method", "sensors"}});
      if (s && (*s)["ok"].get<bool>()) {
        ready = !(*s)["result"]["sensors"].empty();
        for (const auto& v : (*s)["result"]["sensors"])
          ready = ready && !v["latest_utc_ns"].is_null();
      }
      if (!ready) std::this_thread::sleep_for(100ms);  // poll period of the wait
    }
    ASSERT_TRUE(ready) << "no sample from every sensor of plumbsim within 30 s";
  }

  void TearDown() override {
    gate_.release();
    stop_.store(true);
    if (loop_.joinable()) loop_.join();
    server_.reset();
    if (runtime_) runtime_->stop();
    runtime_.reset();
    if (sim_) {
      sim_->signal(SIGTERM);
      (void)sim_->wait(10s);
    }
  }

  TempDir dir_;
  std::unique_ptr<Child> sim_;
  std::unique_ptr<plumb::daemon::Runtime> runtime_;
  std::unique_ptr<plumb::daemon::SocketServer> server_;
  std::thread loop_;
  std::atomic<bool> stop_{false};
  std::string socket_, db_path_;
  Gate gate_;
};

// plumbctl sends a request that was refused as busy (error 14: not taken) again, backing
// off, so a technician's command waits out a full storage queue instead of failing.
TEST_F(SocketWorker, PlumbctlRetriesABusyRefusal) {
  gate_.hold("history");
  Conn a(socket_), c1(socket_), c2(socket_);
  ASSERT_TRUE(a.send({{"id", 1}, {"method", "history"}, {"params", {{"sensor", "L1-wit"}}}}));
  ASSERT_TRUE(gate_.wait_entered("history", 1, 20s));
  ASSERT_TRUE(c1.send({{"id", 2}, {"method", "events"}}));
  ASSERT_TRUE(c2.send({{"id", 3}, {"method", "events"}}));
  Conn probe(socket_);  // the read lane is full: one held, two queued (worker_queue = 2)
  auto busy = probe.call_request({{"id", 4}, {"method", "calib.history"}});
  ASSERT_TRUE(busy);
  ASSERT_EQ((*busy)["error"]["code"], 14) << busy->dump();

  const std::string out = dir_ / "ctl.out", err = dir_ / "ctl.err";
  plumb::testing::Child ctl({PLUMBCTL_PATH, "calib", "history", "--json", "--socket", socket_}, {},
                            out, err);
  // Released once plumbctl has met the full queue (it says so), or after 20 s.
  EXPECT_TRUE(plumb::testing::wait_for_text(err, "busy", 20s)) << plumb::testing::read_file(err);
  gate_.release();
  EXPECT_EQ(ctl.wait(30s), 0) << plumb::testing::read_file(err);
  EXPECT_NE(plumb::testing::read_file(out).find("L1-wit"), std::string::npos)
      << plumb::testing::read_file(out);
  EXPECT_TRUE(a.reply(20s));
}

TEST_F(SocketWorker, HeldHistoryDoesNotDelayOthersAndRepliesKeepRequestOrder) {
  gate_.hold("history");
  Conn a(socket_);
  ASSERT_TRUE(a.ok());
  // Pipelined: a storage request, then one the loop could answer at once.
  ASSERT_TRUE(a.send({{"id", 1}, {"method", "history"}, {"params", {{"sensor", "L1-wit"}}}}));
  ASSERT_TRUE(a.send({{"id", 2}, {"method", "status"}}));
  ASSERT_TRUE(gate_.wait_entered("history", 1, 20s));

  // Another client is served from memory while the history is held.
  Conn b(socket_);
  for (int i = 0; i < 3; ++i) {
    auto latest = b.call_request({{"id", 10 + i}, {"method", "latest"}});
    ASSERT_TRUE(latest) << "latest not answered while a history is held";
    EXPECT_TRUE((*latest)["ok"].get<bool>()) << latest->dump();
    EXPECT_EQ((*latest)["id"], 10 + i);
    EXPECT_FALSE((*latest)["result"]["samples"].empty());
  }
  auto status = b.call_request({{"id", 20}, {"method", "status"}});
  ASSERT_TRUE(status);
  EXPECT_TRUE((*status)["ok"].get<bool>());

  // The read lane: one held, two queued (worker_queue = 2), the next one is busy. (The loop
  // takes connections that became readable in that order: epoll's ready list is FIFO.)
  Conn c1(socket_), c2(socket_), c3(socket_);
  ASSERT_TRUE(c1.send({{"id", 31}, {"method", "events"}}));
  ASSERT_TRUE(c2.send({{"id", 32}, {"method", "events"}}));
  auto busy = c3.call_request({{"id", 33}, {"method", "calib.history"}});
  ASSERT_TRUE(busy);
  ASSERT_FALSE((*busy)["ok"].get<bool>()) << busy->dump();
  EXPECT_EQ((*busy)["id"], 33);
  EXPECT_EQ((*busy)["error"]["code"], 14) << busy->dump();
  EXPECT_EQ((*busy)["error"]["name"], "busy");
  // c1 leaves before its turn: once the server has seen it go (a, b, c2, c3 remain), its
  // queued request is skipped.
  c1.close_now();
  bool left = false;
  for (int i = 0; i < 200 && !left; ++i) {
    auto st = b.call_request({{"id", 40 + i}, {"method", "status"}});
    ASSERT_TRUE(st);
    left = (*st)["result"]["daemon"]["clients"] == 4;
    if (!left) std::this_thread::sleep_for(50ms);
  }
  ASSERT_TRUE(left);
  // Nothing for a's status yet: it waits behind a's history.
  EXPECT_FALSE(a.reply(300ms)) << "a reply overtook the held history";

  gate_.release();
  auto r1 = a.reply(20s);
  auto r2 = a.reply(20s);
  ASSERT_TRUE(r1 && r2);
  EXPECT_EQ((*r1)["id"], 1);
  EXPECT_TRUE((*r1)["ok"].get<bool>()) << r1->dump();
  EXPECT_EQ((*r1)["result"]["sensor"], "L1-wit");
  EXPECT_EQ((*r2)["id"], 2);
  EXPECT_TRUE((*r2)["result"].contains("health"));
  auto r32 = c2.reply(20s);
  ASSERT_TRUE(r32);
  EXPECT_EQ((*r32)["id"], 32);
  EXPECT_TRUE((*r32)["ok"].get<bool>()) << r32->dump();
  // c1's events request was queued before c2's and skipped: only c2's reached the worker.
  EXPECT_EQ(gate_.entered("events"), 1);
  // c3 was refused, not dropped: it may ask again.
  auto again = c3.call_request({{"id", 35}, {"method", "calib.history"}}, 20s);
  ASSERT_TRUE(again);
  EXPECT_TRUE((*again)["ok"].get<bool>()) << again->dump();
}

TEST_F(SocketWorker, StalledWriterGivesStorageTimeoutAndTheChangeLandsLater) {
  // Another connection holds the database's write lock: the writer's batches fail (busy)
  // and it holds commands back until it can write again, as with a stalled disk.
  sqlite3* lock = nullptr;
  ASSERT_EQ(sqlite3_open(db_path_.c_str(), &lock), SQLITE_OK);
  // The writer may be inside a commit right now: wait for it rather than fail (busy).
  sqlite3_busy_timeout(lock, 10'000);
  ASSERT_EQ(sqlite3_exec(lock, "BEGIN EXCLUSIVE", nullptr, nullptr, nullptr), SQLITE_OK)
      << sqlite3_errmsg(lock);
  const auto faulted_by = std::chrono::steady_clock::now() + 30s;
  while (runtime_->writer().stats().state != plumb::storage::WriterState::faulted &&
         std::chrono::steady_clock::now() < faulted_by) {
    std::this_thread::sleep_for(100ms);
  }
  ASSERT_EQ(runtime_->writer().stats().state, plumb::storage::WriterState::faulted);

  Conn c(socket_);
  const json doc = {
      {"model", "additive"},
      {"parameters", {{"pitch_correction_deg", 0.0123}, {"roll_correction_deg", -0.0456}}}};
  auto applied = c.call_request(
      {{"id", 5},
       {"method", "calib.apply"},
       {"params", {{"sensor", "L2-jy"}, {"document", doc}, {"reason", "stall test"}}}},
      30s);
  ASSERT_TRUE(applied);
  ASSERT_FALSE((*applied)["ok"].get<bool>()) << applied->dump();
  EXPECT_EQ((*applied)["error"]["code"], 15) << applied->dump();
  EXPECT_EQ((*applied)["error"]["name"], "storage_timeout");
  // The loop still answers meanwhile, storage reads too (WAL readers are not blocked).
  auto status = c.call_request({{"id", 6}, {"method", "status"}});
  ASSERT_TRUE(status && (*status)["ok"].get<bool>());

  ASSERT_EQ(sqlite3_exec(lock, "ROLLBACK", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(lock);
  // The writer resumes and stores the calibration; the worker then hands it to the pipeline.
  bool landed = false;
  json last;
  const auto deadline = std::chrono::steady_clock::now() + 40s;
  while (!landed && std::chrono::steady_clock::now() < deadline) {
    auto show =
        c.call_request({{"id", 7}, {"method", "calib.show"}, {"params", {{"sensor", "L2-jy"}}}});
    if (show && (*show)["ok"].get<bool>()) {
      last = *show;
      const auto& s = (*show)["result"]["sensors"][0];
      landed = s["calibration_id"].get<std::int64_t>() != 0 &&
               s["pipeline_calibration_id"] == s["calibration_id"] && !s["calibration"].is_null();
    }
    if (!landed) std::this_thread::sleep_for(100ms);  // poll period of the wait
  }
  ASSERT_TRUE(landed) << last.dump();
  const auto& cal = last["result"]["sensors"][0]["calibration"];
  EXPECT_EQ(cal["model"], "additive");
  bool pitch = false;
  for (const auto& p : cal["parameters"]) {
    pitch = pitch || (p["name"] == "pitch_correction_deg" && p["value"].get<double>() == 0.0123);
  }
  EXPECT_TRUE(pitch) << cal.dump();
}

}  // namespace
