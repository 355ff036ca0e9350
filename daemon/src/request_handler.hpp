// SPDX-License-Identifier: Apache-2.0
// Answers parsed protocol requests (private to plumb::daemon). Two halves:
//  - RequestHandler runs on the socket server's loop (the main thread): it answers what the
//    Runtime has in memory (status, sensors, latest, tower, watch, reload) at once, and turns
//    what needs storage into a SlowRequest;
//  - answer_slow() runs on a worker thread (request_worker.hpp) from the SlowRequest alone,
//    with a read connection of that thread, and touches the Runtime only through
//    set_calibration (which locks). The Runtime's configuration and writer belong to the main
//    thread (reload replaces them), so everything a slow request needs is copied in first.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "plumb/config/config.hpp"
#include "plumb/daemon/peer_auth.hpp"
#include "plumb/daemon/pipeline.hpp"
#include "plumb/protocol/protocol.hpp"
#include "plumb/storage/reader.hpp"
#include "plumb/storage/sqlite.hpp"

namespace plumb::daemon {

class Runtime;

// Which worker lane a slow request goes to. Changes have a lane of their own: they wait on
// the storage writer (up to storage_wait), and run in the order they were given to it.
enum class Lane : std::uint8_t { read, change };

struct SlowRequest {
  protocol::Request request;
  Lane lane = Lane::read;
  std::string peer;                     // PeerCredentials::describe()
  std::string db_path;                  // the configuration's storage path when the request arrived
  std::vector<std::string> sensor_ids;  // configured sensors, in configuration order
  std::map<std::string, std::int64_t> pipeline_calibration_ids;
  // latest: each sensor's last polled sample, nullopt = read the last stored one.
  std::vector<std::pair<std::string, std::optional<storage::Sample>>> latest;
  // events: those accepted by the writer and not stored yet, shown with "stored": false.
  std::vector<storage::Event> unstored_events;
  // calib.apply: the calibration given to the writer (applied_by and time set).
  storage::Calibration calibration;
  // calib.apply / calib.rollback: the writer's answer (the calibration id to make active).
  std::future<storage::SqlResult<std::int64_t>> stored;
  std::chrono::milliseconds storage_wait{10'000};
  // calib.session.stop: the writer's answer.
  std::future<storage::SqlStatus> stored_status;
  std::int64_t at_utc_ns = 0;  // calib.session.start/mark/stop: the time taken
  // calib.session.add: the uploaded file (checked against length and sha256 on the loop).
  std::string file_content;
  // calib.session.add, calib.solve, calib.apply with sessions: the configuration (axis
  // mapping of the sensor, its noise class) when the request arrived.
  std::shared_ptr<const config::Config> config;
  // tower with "since", tower.history, tower.set_reference (tower_reference.hpp): the tower
  // snapshot when the request arrived, and set_reference's writer answer.
  std::optional<TowerSnapshot> tower_snapshot;
  std::future<storage::SqlResult<storage::TowerReference>> stored_reference;
  // alarms.ack (alarm_requests.hpp): the alarm's row, replied once stored_status is committed.
  std::string alarm_row;
};

class RequestHandler {
 public:
  RequestHandler(Runtime& runtime, std::int64_t started_utc_ns,
                 std::chrono::milliseconds storage_wait)
      : runtime_(runtime), started_utc_ns_(started_utc_ns), storage_wait_(storage_wait) {}

  // The lane a request needs, or nullopt when the loop answers it from memory.
  [[nodiscard]] std::optional<Lane> lane_of(const protocol::Request& r) const;
  // The reply line for a request the peer is allowed to make, or the SlowRequest to hand to
  // a worker (a change is given to the storage writer here, in arrival order). watch and
  // reload are answered here too; the server does the streaming and the reload request.
  std::variant<std::string, SlowRequest> handle(const protocol::Request& r,
                                                const PeerCredentials& peer, std::size_t clients);
  // The socket's access problems (a configured group missing), shown by `status`.
  void set_access_warnings(std::vector<std::string> w) { access_warnings_ = std::move(w); }

 private:
  bool known_sensor(const std::string& id) const;
  std::string status(const protocol::Request& r, std::size_t clients);
  std::string sensors(const protocol::Request& r);
  std::string tower(const protocol::Request& r);
  SlowRequest slow(const protocol::Request& r, const PeerCredentials& peer, Lane lane);
  std::string upload(const protocol::Request& r);

  // calib.session.upload: files arriving in chunks, by upload id (docs/protocol.md).
  struct Upload {
    std::int64_t session = 0;
    std::string bytes;
    std::chrono::steady_clock::time_point used;
  };
  std::map<std::string, Upload> uploads_;
  std::uint64_t upload_serial_ = 0;

  std::vector<std::string> access_warnings_;
  Runtime& runtime_;
  std::int64_t started_utc_ns_;
  std::chrono::milliseconds storage_wait_;
};

// Worker side. reader may be null (the database cannot be opened). A change whose writer
// answer did not come within storage_wait gets storage_timeout and is left *pending: the
// worker completes it later with finish_change() (the pipeline then uses it).
struct SlowAnswer {
  std::string reply;
  bool pending = false;
};
// A wait on the writer ends early when *stopping becomes true (the daemon stops); when the
// writer's answer is there, before_finish runs first (the worker completes earlier pending
// changes, which the writer answered before this one).
SlowAnswer answer_slow(SlowRequest& request, storage::Reader* reader, Runtime& runtime,
                       const std::atomic<bool>& stopping,
                       const std::function<void()>& before_finish = {});
// For a pending change whose writer answer is ready: makes the pipeline use it. Returns the
// reply it would have had (for the log).
std::string finish_change(SlowRequest& request, storage::Reader* reader, Runtime& runtime);
// calib.apply once the writer answered with the new calibration's id: the pipeline uses
// request.calibration (with that id) from now on. The reply line.
std::string apply_stored(SlowRequest& request, storage::SqlResult<std::int64_t> id,
                         Runtime& runtime);

}  // namespace plumb::daemon
