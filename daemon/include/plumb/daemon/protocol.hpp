// SPDX-License-Identifier: Apache-2.0
// plumbd's local socket protocol, version 1: request parsing and validation, reply framing.
//
// Pure functions over text (no I/O, no Runtime), so that they are unit-tested line by line
// and fuzzed (fuzz/protocol_fuzz.cpp). The wire format, every method, every error code and
// the changelog are in docs/protocol.md; this header and that page change together.
//
// Framing: one JSON object per line ('\n'), requests and replies alike. Every reply carries
// "v": kProtocolVersion. A request that is not valid JSON, too long, or not a valid request
// gets an error reply and the connection stays usable.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "plumb/model/geometry.hpp"
#include "plumb/result.hpp"
#include "plumb/storage/types.hpp"

namespace plumb::daemon::protocol {

inline constexpr int kProtocolVersion = 1;
// A request line longer than this (without its '\n') is refused with request_too_large.
inline constexpr std::size_t kMaxRequestBytes = 64 * 1024;
inline constexpr std::int64_t kMaxHistoryPoints = 100'000;
inline constexpr std::int64_t kDefaultHistoryPoints = 1000;
inline constexpr std::int64_t kMaxEvents = 10'000;
// export: samples per page (docs/protocol.md "Export"): a page is at most ~3 MB of JSON.
inline constexpr std::int64_t kDefaultExportPage = 2000;
inline constexpr std::int64_t kMaxExportPage = 10'000;
// tower.set_reference, tower / tower.history "since" a time: the stored tower values used are
// the ones nearest the time, at most this far from it (docs/protocol.md "Tower reference
// epochs"; tower values are stored once a minute, docs/storage.md §3).
inline constexpr std::int64_t kTowerValuesToleranceNs = 600LL * 1'000'000'000;
// calib.session.upload: a job file is sent in chunks of at most this many bytes (before
// base64, which adds a third: 43,692 bytes on the line), up to kMaxSessionFileBytes in all.
inline constexpr std::size_t kMaxUploadChunkBytes = 32 * 1024;
inline constexpr std::size_t kMaxSessionFileBytes = 8 * 1024 * 1024;

// Numbered error codes (docs/protocol.md "Errors"). Numbers are never reused.
enum class ErrorCode : int {
  parse_error = 1,         // the line is not JSON
  invalid_request = 2,     // JSON, but not a request object (method missing, wrong types)
  unknown_method = 3,
  invalid_params = 4,      // a parameter missing, of the wrong type or out of range
  request_too_large = 5,   // longer than kMaxRequestBytes
  permission_denied = 6,   // the peer's credentials do not allow the method
  not_found = 7,           // unknown sensor, no such calibration
  storage_error = 8,       // the database could not answer
  calibration_rejected = 9,  // the calibration document is unusable
  too_many_clients = 10,   // sent once, then the connection is closed
  internal = 11,
  unsupported_version = 12,  // "v" in the request is not a version this daemon speaks
  unavailable = 13,        // the daemon cannot serve this now (e.g. no tower snapshot yet)
  busy = 14,               // the queue of requests that read or change storage is full
  storage_timeout = 15,    // the storage writer did not answer a change in time
  session_rejected = 16,   // a calibration session step cannot be done (stopped, groups vs marks)
  upload_mismatch = 17,    // an upload chunk out of order, or length / sha256 not as announced
};
const char* to_string(ErrorCode code) noexcept;

struct ProtocolError {
  ErrorCode code = ErrorCode::internal;
  std::string message;
};

// What a method needs from the peer's credentials.
enum class Access : std::uint8_t { read, change };

enum class Method : std::uint8_t {
  status,
  sensors,
  latest,
  history,
  events,
  tower,
  calib_show,
  calib_history,
  calib_apply,
  calib_rollback,
  reload,
  watch,
  calib_session_start,
  calib_session_mark,
  calib_session_stop,
  calib_session_upload,
  calib_session_add,
  calib_session_show,
  calib_session_list,
  calib_solve,
  calib_reprocess_status,
  tower_set_reference,  // "tower.set_reference" (docs/protocol.md "Tower reference epochs")
  tower_history,        // "tower.history"
  alarms,               // "alarms" (docs/alarms.md, docs/protocol.md)
  alarms_ack,           // "alarms.ack"
  export_samples,       // "export": stored samples page by page (docs/protocol.md "Export")
};
const char* to_string(Method m) noexcept;  // the wire name, e.g. "calib.apply"
std::optional<Method> method_from_string(std::string_view name) noexcept;
Access access_of(Method m) noexcept;

enum class HistoryValues : std::uint8_t { corrected, raw };

struct Request {
  std::string id_json = "null";  // the request's "id", echoed verbatim (JSON text)
  Method method = Method::status;
  // Parameters; which ones apply depends on the method (docs/protocol.md).
  std::string sensor;  // empty = all sensors where optional
  std::int64_t from_utc_ns = 0;
  std::int64_t to_utc_ns = 0;
  std::int64_t points = kDefaultHistoryPoints;
  HistoryValues values = HistoryValues::corrected;
  std::vector<std::string> kinds;  // events: event kinds to keep (empty = all)
  std::int64_t limit = 1000;       // events: most recent first, at most this many
  storage::Calibration calibration;  // calib.apply: parsed from the document
  std::string reason;                // calib.apply / calib.rollback: free text for the log
  // calib.rollback "to": a calibration id, or 0 for "none" (the identity); absent: one step
  // back in the sensor's history (docs/protocol.md).
  std::optional<std::int64_t> rollback_to;
  // Field calibration (docs/protocol.md "Calibration sessions").
  std::int64_t session_id = 0;              // calib.session.*: "session"
  std::vector<std::int64_t> session_ids;    // calib.solve / calib.apply: "sessions"
  std::string label;                        // calib.session.start "label", mark "note"
  std::string upload_id;                    // calib.session.upload / add: "upload"
  std::int64_t offset = 0;                  // calib.session.upload: byte offset of the chunk
  std::string data;                         // calib.session.upload: the chunk (decoded)
  std::string file_name;                    // calib.session.add: "name"
  std::int64_t length = -1;                 // calib.session.add: announced size
  std::string sha256;                       // calib.session.add: announced hex digest
  std::string format;                       // calib.session.add: "gsi" | "csv" | "" (by name)
  std::vector<model::LayoutPoint> layout_points;  // calib.session.add: "layout" (optional)
  std::optional<double> omega_deg;          // calib.session.add: "omega_deg"
  std::optional<double> window_s;           // calib.session.add: "window_s" (settled window)
  std::optional<double> group_gap_s;        // calib.session.add: "group_gap_s" (file times)
  std::vector<std::string> overrides;       // calib.apply: quality gates overridden
  std::optional<std::int64_t> reprocess_from_utc_ns;  // calib.apply: 0 = all stored samples
  // tower / tower.history "since": a time (utc_ns), or "reference" (the tower's stored
  // reference epoch; tower.history's default). tower without either: no change reported.
  std::optional<std::int64_t> since_utc_ns;
  bool since_reference = false;
  std::optional<std::int64_t> at_utc_ns;  // tower.set_reference "utc_ns"; absent = now
  std::string alarm_id;  // alarms.ack "id" (its "reason" goes to `reason`)
  // export: the cursor, the last sample time of the previous page (this page starts after it).
  std::optional<std::int64_t> after_utc_ns;
};

// Parses and validates one request line (without '\n'). now_utc_ns fills defaults such as
// history's "to". On error the id is still recovered into *id_json when possible.
Result<Request, ProtocolError> parse_request(std::string_view line, std::int64_t now_utc_ns,
                                             std::string* id_json = nullptr);

// A calibration document -> the calibration to store, for one sensor. Accepted documents:
//  - the output of `plumbctl calib solve --json` (model: its "recommended" unless `model`
//    names one; the mounting model needs "yaw_estimable": true);
//  - an exported calibration: an object with "model" and "parameters" (a list of
//    {name, value, std_error} or an object name -> value), as calib.show and the storage
//    export "<db>.calibrations.json" write them; a whole export file is accepted when it
//    holds exactly one calibration for the sensor (the last one).
// document_json is JSON text; model is "", "additive" or "mounting".
Result<storage::Calibration, ProtocolError> calibration_from_document(
    std::string_view document_json, const std::string& sensor_id, const std::string& model);

// Reply lines (each ends with '\n'). result_json must be a JSON object or value.
std::string ok_reply(const std::string& id_json, const std::string& result_json);
std::string error_reply(const std::string& id_json, ErrorCode code, std::string_view message);
// One streamed watch line: {"v":1,"id":...,"event":"reading","reading":{...}}.
std::string stream_line(const std::string& id_json, const std::string& event,
                        const std::string& payload_json);

// JSON of a sample with the names of docs/conventions.md §7; times as utc_ns and ISO 8601.
std::string sample_json(const storage::Sample& s);

}  // namespace plumb::daemon::protocol
