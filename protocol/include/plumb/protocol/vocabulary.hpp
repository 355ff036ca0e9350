// SPDX-License-Identifier: Apache-2.0
// The vocabulary of plumbd's local socket protocol, version 1, for both ends (plumbd answers
// in it, plumbctl asks in it): the version, the limits, the method names with the access
// each needs, and the numbered error codes. docs/protocol.md is the reference for every
// method, every code and the changelog; this header and that page change together.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace plumb::protocol {

// Every request may carry "v"; every reply and stream line carries it (docs/protocol.md
// "Framing").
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
  parse_error = 1,      // the line is not JSON
  invalid_request = 2,  // JSON, but not a request object (method missing, wrong types)
  unknown_method = 3,
  invalid_params = 4,        // a parameter missing, of the wrong type or out of range
  request_too_large = 5,     // longer than kMaxRequestBytes
  permission_denied = 6,     // the peer's credentials do not allow the method
  not_found = 7,             // unknown sensor, no such calibration
  storage_error = 8,         // the database could not answer
  calibration_rejected = 9,  // the calibration document is unusable
  too_many_clients = 10,     // sent once, then the connection is closed
  internal = 11,
  unsupported_version = 12,  // "v" in the request is not a version this daemon speaks
  unavailable = 13,          // the daemon cannot serve this now (e.g. no tower snapshot yet)
  busy = 14,                 // the queue of requests that read or change storage is full
  storage_timeout = 15,      // the storage writer did not answer a change in time
  session_rejected = 16,     // a calibration session step cannot be done (stopped, groups vs marks)
  upload_mismatch = 17,      // an upload chunk out of order, or length / sha256 not as announced
};
const char* to_string(ErrorCode code) noexcept;
// The code of a reply's error.code; nullopt for a number this version does not define.
std::optional<ErrorCode> error_code_from_int(std::int64_t code) noexcept;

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
// "status, sensors, ...": every method's wire name, in the order of the enum.
std::string method_names();

// history "values": the corrected tower-frame tilt (default) or the raw device axes.
enum class HistoryValues : std::uint8_t { corrected, raw };
const char* to_string(HistoryValues v) noexcept;  // "corrected", "raw"

}  // namespace plumb::protocol
