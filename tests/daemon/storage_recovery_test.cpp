// SPDX-License-Identifier: Apache-2.0
// Issue 17 items 2 and 3 against the real binaries (plumbsim, plumbd, plumbctl): storage
// that opens late gets its calibrations into the pipeline, with no sample stored
// uncalibrated meanwhile; a corrupt database gets its calibrations back from the export,
// and a sensor whose calibration could not come back is shown as such.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

#include "plumb/reading.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/storage/writer.hpp"
#include "process_util.hpp"
#include "rig.hpp"
#include "socket_client.hpp"
#include "tower_toml.hpp"

namespace {

using namespace plumb::testing;  // the support library (tests/support)
using namespace std::chrono_literals;

std::string config_text(const TempDir& dir, const std::string& socket, const std::string& db) {
  return ab_config_toml("recovery", dir / "bus", socket, db);
}

void write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

std::optional<nlohmann::json> result(const std::string& socket, const std::string& method) {
  auto r = request(socket, method, {}, 2s);
  if (!r || !r->value("ok", false)) return std::nullopt;
  return (*r)["result"];
}

// Waits until storage is healthy and has committed at least `at_least` samples.
bool wait_healthy(const std::string& socket, std::uint64_t at_least, std::chrono::seconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    if (auto r = result(socket, "status")) {
      const auto& h = (*r)["health"];
      if (h["storage_state"] == "healthy" &&
          h["samples_committed"].get<std::uint64_t>() >= at_least)
        return true;
    }
    std::this_thread::sleep_for(50ms);
  }
  return false;
}

plumb::storage::Calibration additive(const std::string& sensor, double pitch) {
  plumb::storage::Calibration c;
  c.sensor_id = sensor;
  c.model = "additive";
  c.parameters = {{"pitch_correction_deg", pitch, 0.001}, {"roll_correction_deg", -pitch, 0.001}};
  c.provenance_json = R"({"source":"storage_recovery_test"})";
  c.applied_by = "test";
  return c;
}

plumb::storage::WriterOptions writer_options(const std::string& db) {
  plumb::storage::WriterOptions o;
  o.db_path = db;
  o.batch_max_delay = 5ms;
  return o;
}

class StorageRecoveryDaemon : public ::testing::Test {
 protected:
  void SetUp() override {
    write(dir_ / "scenario.json", scenario_ab_json(5));
    std::filesystem::create_directories(dir_ / "state");
    sim_ = std::make_unique<SimProcess>(dir_, dir_ / "scenario.json");
    ASSERT_TRUE(sim_->ready()) << sim_->err();
    write(dir_ / "plumbd.toml", config_text(dir_, sock_, db_));
  }
  void TearDown() override {
    if (sim_) {
      EXPECT_EQ(sim_->stop(), 0);
    }
  }
  std::string log() const { return read_file(dir_ / "d.err"); }
  std::unique_ptr<DaemonProcess> start_daemon() {
    return std::make_unique<DaemonProcess>(dir_, dir_ / "plumbd.toml");
  }

  TempDir dir_;
  const std::string sock_ = dir_ / "plumbd.sock";
  const std::string db_ = dir_ / "state/plumb.db";
  std::unique_ptr<SimProcess> sim_;
};

// Item 3: the database holds a calibration of sensor a, but is locked by another process
// when plumbd starts (as unwritable or read-only storage would be): the pipeline cannot
// read it. When the lock goes, the calibration reaches the pipeline, and every good sample
// of a, those buffered meanwhile included, is stored corrected with it.
TEST_F(StorageRecoveryDaemon, CalibrationsReachThePipelineWhenStorageOpensLate) {
  std::int64_t cal_id = 0;
  {
    auto w = plumb::storage::Writer::start(writer_options(db_));
    auto id = w->add_calibration(additive("a", 0.25), true, "survey").get();
    ASSERT_TRUE(id) << id.error().message;
    cal_id = *id;
  }
  auto other = plumb::storage::Db::open(db_, SQLITE_OPEN_READWRITE);
  ASSERT_TRUE(other);
  ASSERT_TRUE(other->exec("PRAGMA locking_mode=EXCLUSIVE; BEGIN EXCLUSIVE;"));
  auto daemon = start_daemon();
  // Faulted, sensors polled and buffered, a uncalibrated for now.
  bool buffered = false;
  const auto end = std::chrono::steady_clock::now() + 40s;
  while (!buffered && std::chrono::steady_clock::now() < end) {
    if (auto r = result(sock_, "status")) {
      buffered = (*r)["health"]["storage_state"] == "faulted" &&
                 (*r)["health"]["samples_accepted"].get<std::uint64_t>() >= 20;
    }
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_TRUE(buffered) << log();
  auto before = result(sock_, "sensors");
  ASSERT_TRUE(before);
  for (const auto& s : (*before)["sensors"]) EXPECT_EQ(s["calibration_id"], 0) << s.dump();

  ASSERT_TRUE(other->exec("COMMIT"));
  other->close();
  ASSERT_TRUE(wait_healthy(sock_, 40, 60s)) << log();
  auto after = result(sock_, "sensors");
  ASSERT_TRUE(after);
  for (const auto& s : (*after)["sensors"]) {
    EXPECT_EQ(s["calibration_id"], s["id"] == "a" ? cal_id : 0) << s.dump();
  }
  EXPECT_NE(log().find("sensor a: calibration " + std::to_string(cal_id) + " from storage"),
            std::string::npos)
      << log();
  ASSERT_EQ(daemon->stop(30s), 0) << log();

  auto reader = plumb::storage::Reader::open(db_);
  ASSERT_TRUE(reader);
  auto a = reader->samples("a", 0, std::numeric_limits<std::int64_t>::max());
  ASSERT_TRUE(a);
  ASSERT_GE(a->size(), 20u);
  std::size_t good = 0;
  for (const auto& s : *a) {
    if ((s.sample.quality & plumb::kQualityBadMask) != 0) continue;
    ++good;
    ASSERT_TRUE(s.sample.corrected)
        << "sample at " << s.sample.time.utc_ns << " stored uncalibrated";
    EXPECT_EQ(s.sample.corrected->calibration_id, cal_id);
  }
  EXPECT_GE(good, 20u);
}

// Item 2: the database is truncated to half; plumbd moves it aside and restores the
// calibrations from the export, says so, and corrects with them at once.
TEST_F(StorageRecoveryDaemon, CorruptDatabaseComesBackWithItsCalibrations) {
  std::int64_t cal_a = 0;
  {
    auto w = plumb::storage::Writer::start(writer_options(db_));
    std::uint64_t seq = 0;
    for (int i = 0; i < 3000; ++i) {
      plumb::storage::Sample s;
      s.sensor_id = i % 2 ? "a" : "b";
      s.time.utc_ns = 1'765'000'000'000'000'000 + i * 1'000'000'000LL;
      s.time.mono_ns = 1'000'000'000 + i * 1'000'000'000LL;
      s.x_deg = 0.01 * (i % 17);
      seq = w->enqueue(s);
    }
    ASSERT_TRUE(w->wait_committed(seq, 20s));
    ASSERT_TRUE(w->add_calibration(additive("a", 0.1), true, "survey").get());
    ASSERT_TRUE(w->add_calibration(additive("b", 0.2), true, "survey").get());
    ASSERT_TRUE(w->add_calibration(additive("b", 0.3), true, "survey 2").get());
    auto id = w->add_calibration(additive("a", 0.4), true, "survey 2").get();
    ASSERT_TRUE(id);
    cal_a = *id;
  }
  std::filesystem::resize_file(db_, std::filesystem::file_size(db_) / 2);
  auto daemon = start_daemon();
  ASSERT_TRUE(wait_healthy(sock_, 10, 60s)) << log();
  EXPECT_NE(log().find("4 calibrations and 4 activations were restored"), std::string::npos)
      << log();
  auto st = result(sock_, "status");
  ASSERT_TRUE(st);
  const auto& rec = (*st)["health"]["storage_recovery"];
  ASSERT_TRUE(rec.is_object()) << st->dump();
  EXPECT_EQ(rec["calibrations_restored"], 4);
  EXPECT_TRUE((*st)["health"]["uncalibrated_after_recovery"].empty());
  auto sensors = result(sock_, "sensors");
  ASSERT_TRUE(sensors);
  for (const auto& s : (*sensors)["sensors"]) {
    EXPECT_NE(s["calibration_id"], 0) << s.dump();
    EXPECT_EQ(s["uncalibrated_after_recovery"], false) << s.dump();
    if (s["id"] == "a") {
      EXPECT_EQ(s["calibration_id"], cal_a);
    }
  }
  ASSERT_EQ(daemon->stop(30s), 0) << log();
}

// Item 2: corrupt database and no export: the sensors are "uncalibrated after recovery" in
// status and sensors, JSON and text, not an ordinary CALIB 0.
TEST_F(StorageRecoveryDaemon, SensorsWithoutARestoredCalibrationAreShownAsLost) {
  write(db_, std::string(20000, 'x'));
  auto daemon = start_daemon();
  ASSERT_TRUE(wait_healthy(sock_, 10, 60s)) << log();
  auto st = result(sock_, "status");
  ASSERT_TRUE(st);
  EXPECT_EQ((*st)["health"]["uncalibrated_after_recovery"], nlohmann::json({"a", "b"}))
      << st->dump();
  EXPECT_NE((*st)["health"]["summary"].get<std::string>().find("UNCALIBRATED AFTER RECOVERY"),
            std::string::npos);
  auto sensors = result(sock_, "sensors");
  ASSERT_TRUE(sensors);
  for (const auto& s : (*sensors)["sensors"])
    EXPECT_EQ(s["uncalibrated_after_recovery"], true) << s.dump();
  const std::string out = dir_ / "ctl.out";
  ASSERT_EQ(std::system(
                (std::string(PLUMBCTL_PATH) + " sensors --socket " + sock_ + " > " + out + " 2>&1")
                    .c_str()),
            0);
  const std::string text = read_file(out);
  EXPECT_NE(text.find("LOST"), std::string::npos) << text;
  EXPECT_NE(text.find("uncalibrated after recovery"), std::string::npos) << text;
  ASSERT_EQ(
      std::system((std::string(PLUMBCTL_PATH) + " status --socket " + sock_ + " > " + out + " 2>&1")
                      .c_str()),
      0);
  EXPECT_NE(read_file(out).find("uncalibrated after recovery: a, b"), std::string::npos)
      << read_file(out);
  // A calibration applied now clears it for that sensor.
  write(
      dir_ / "cal.json",
      R"({"model":"additive","parameters":{"pitch_correction_deg":0.1,"roll_correction_deg":0.2}})");
  ASSERT_EQ(std::system((std::string(PLUMBCTL_PATH) + " calib apply a --file " +
                         (dir_ / "cal.json") + " --socket " + sock_ + " > " + out + " 2>&1")
                            .c_str()),
            0)
      << read_file(out);
  auto st2 = result(sock_, "status");
  ASSERT_TRUE(st2);
  EXPECT_EQ((*st2)["health"]["uncalibrated_after_recovery"], nlohmann::json({"b"}));
  ASSERT_EQ(daemon->stop(30s), 0) << log();
}

// Item 4 against the daemon, as the reproduction ran it: a user that is not root (plumbd as
// `nobody` under setpriv when the test runs as root) with `chmod 444 plumb.db`, so SQLite
// makes -wal and -shm read-only too, and clients asking for status meanwhile (their reads
// open connections during the fault). `chmod 644` on the three files must be picked up
// while plumbd runs: the samples buffered meanwhile are committed without a restart or a
// SIGTERM, so that a SIGKILL after that loses none of them. Before the fix status still
// said "attempt to write a readonly database" 30 s later, and the buffered samples were
// committed only at SIGTERM.
TEST_F(StorageRecoveryDaemon, ReadOnlyDatabaseFixedByChmodIsCommittedWithoutARestart) {
  std::vector<std::string> as_user;
  if (::geteuid() == 0) {
    // Root ignores file modes: plumbd runs as nobody, which owns the state and the socket's
    // directory and may open the simulated bus.
    const std::string setpriv = "/usr/bin/setpriv";
    if (::access(setpriv.c_str(), X_OK) != 0)
      GTEST_SKIP() << "setpriv (util-linux) is not installed";
    const uid_t nobody = 65534;
    std::filesystem::permissions(
        dir_.path(), std::filesystem::perms::owner_all | std::filesystem::perms::group_read |
                         std::filesystem::perms::group_exec | std::filesystem::perms::others_read |
                         std::filesystem::perms::others_exec);
    ASSERT_EQ(::chown(dir_.path().c_str(), nobody, nobody), 0) << std::strerror(errno);
    ASSERT_EQ(::chown((dir_ / "state").c_str(), nobody, nobody), 0);
    ASSERT_EQ(::chmod((dir_ / "bus/bus0").c_str(), 0666), 0) << std::strerror(errno);
    as_user = {setpriv, "--reuid=65534", "--regid=65534", "--clear-groups"};
  }
  auto text = config_text(dir_, sock_, db_);
  const std::string batch = "batch_max_ms = 100\n";
  text.replace(text.find(batch), batch.size(), batch + "durability_window_s = 1\n");
  write(dir_ / "plumbd.toml", text);
  auto start = [&] {
    auto argv = as_user;
    argv.push_back(PLUMBD_PATH);
    argv.push_back("--config");
    argv.push_back(dir_ / "plumbd.toml");
    return std::make_unique<Child>(argv, std::map<std::string, std::string>{}, dir_ / "d.out",
                                   dir_ / "d.err");
  };
  {
    auto first = start();
    ASSERT_TRUE(wait_healthy(sock_, 10, 60s)) << log();
    first->signal(SIGTERM);
    ASSERT_EQ(first->wait(30s), 0) << log();
  }
  ASSERT_FALSE(std::filesystem::exists(db_ + "-wal")) << "a clean stop removes the WAL";
  ASSERT_EQ(::chmod(db_.c_str(), 0444), 0);
  auto daemon = start();
  std::uint64_t accepted = 0;
  const auto end = std::chrono::steady_clock::now() + 40s;
  while (std::chrono::steady_clock::now() < end) {
    auto r = result(sock_, "status");
    (void)result(sock_, "latest");  // a read during the fault, as a technician's would be
    if (r && (*r)["health"]["storage_state"] == "faulted" &&
        (*r)["health"]["samples_accepted"].get<std::uint64_t>() >= 30) {
      accepted = (*r)["health"]["samples_accepted"].get<std::uint64_t>();
      EXPECT_NE((*r)["health"].dump().find("readonly"), std::string::npos) << r->dump();
      break;
    }
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_GE(accepted, 30u) << "storage never faulted read-only\n" << log();
  for (const char* suffix : {"", "-wal", "-shm"}) {
    const std::string p = db_ + suffix;
    if (std::filesystem::exists(p)) {
      ASSERT_EQ(::chmod(p.c_str(), 0644), 0) << p;
    }
  }
  // Writing resumes within the writer's back-off (at most 8 s between retries) and the
  // buffered samples are committed, while the clients go on reading.
  std::uint64_t committed = 0;
  const auto fixed_by = std::chrono::steady_clock::now() + 40s;
  while (std::chrono::steady_clock::now() < fixed_by) {
    if (auto r = result(sock_, "status"); r && (*r)["health"]["storage_state"] == "healthy") {
      committed = (*r)["health"]["samples_committed"].get<std::uint64_t>();
      if (committed >= accepted) break;
    }
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_GE(committed, accepted) << "the fixed file was not picked up\n" << log();
  // No SIGTERM: what was reported committed is in the file after a SIGKILL.
  daemon->signal(SIGKILL);
  (void)daemon->wait(10s);
  auto reader = plumb::storage::Reader::open(db_);
  ASSERT_TRUE(reader);
  std::size_t stored = 0;
  for (const char* id : {"a", "b"}) {
    auto rows = reader->samples(id, 0, std::numeric_limits<std::int64_t>::max());
    ASSERT_TRUE(rows);
    stored += rows->size();
  }
  // The first run's samples plus at least every one this run had accepted when fixed.
  EXPECT_GE(stored, accepted + 10) << log();
}

}  // namespace
