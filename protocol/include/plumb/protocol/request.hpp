// SPDX-License-Identifier: Apache-2.0
// A request of plumbd's socket protocol, parsed and validated (docs/protocol.md): what
// plumbd reads from a request line. Pure: text in, a Request or a numbered error out, so it
// is unit-tested line by line (tests/protocol) and fuzzed (fuzz/protocol_fuzz.cpp).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "plumb/model/geometry.hpp"
#include "plumb/protocol/vocabulary.hpp"
#include "plumb/result.hpp"
#include "plumb/storage/types.hpp"

namespace plumb::protocol {

struct ProtocolError {
  ErrorCode code = ErrorCode::internal;
  std::string message;
};

struct Request {
  std::string id_json = "null";  // the request's "id", echoed verbatim (JSON text)
  Method method = Method::status;
  // Parameters; which ones apply depends on the method (docs/protocol.md).
  std::string sensor;  // empty = all sensors where optional
  std::int64_t from_utc_ns = 0;
  std::int64_t to_utc_ns = 0;
  std::int64_t points = kDefaultHistoryPoints;
  HistoryValues values = HistoryValues::corrected;
  std::vector<std::string> kinds;    // events: event kinds to keep (empty = all)
  std::int64_t limit = 1000;         // events: most recent first, at most this many
  storage::Calibration calibration;  // calib.apply: parsed from the document
  std::string reason;                // calib.apply / calib.rollback: free text for the log
  // calib.rollback "to": a calibration id, or 0 for "none" (the identity); absent: one step
  // back in the sensor's history (docs/protocol.md).
  std::optional<std::int64_t> rollback_to;
  // Field calibration (docs/protocol.md "Calibration sessions").
  std::int64_t session_id = 0;                    // calib.session.*: "session"
  std::vector<std::int64_t> session_ids;          // calib.solve / calib.apply: "sessions"
  std::string label;                              // calib.session.start "label", mark "note"
  std::string upload_id;                          // calib.session.upload / add: "upload"
  std::int64_t offset = 0;                        // calib.session.upload: byte offset of the chunk
  std::string data;                               // calib.session.upload: the chunk (decoded)
  std::string file_name;                          // calib.session.add: "name"
  std::int64_t length = -1;                       // calib.session.add: announced size
  std::string sha256;                             // calib.session.add: announced hex digest
  std::string format;                             // calib.session.add: "gsi" | "csv" | "" (by name)
  std::vector<model::LayoutPoint> layout_points;  // calib.session.add: "layout" (optional)
  std::optional<double> omega_deg;                // calib.session.add: "omega_deg"
  std::optional<double> window_s;                 // calib.session.add: "window_s" (settled window)
  std::optional<double> group_gap_s;              // calib.session.add: "group_gap_s" (file times)
  std::vector<std::string> overrides;             // calib.apply: quality gates overridden
  std::optional<std::int64_t> reprocess_from_utc_ns;  // calib.apply: 0 = all stored samples
  // tower / tower.history "since": a time (utc_ns), or "reference" (the tower's stored
  // reference epoch; tower.history's default). tower without either: no change reported.
  std::optional<std::int64_t> since_utc_ns;
  bool since_reference = false;
  std::optional<std::int64_t> at_utc_ns;  // tower.set_reference "utc_ns"; absent = now
  std::string alarm_id;                   // alarms.ack "id" (its "reason" goes to `reason`)
  // export: the cursor, the last sample time of the previous page (this page starts after it).
  std::optional<std::int64_t> after_utc_ns;
};

// Parses and validates one request line (without '\n'). now_utc_ns fills defaults such as
// history's "to". On error the id is still recovered into *id_json when possible.
Result<Request, ProtocolError> parse_request(std::string_view line, std::int64_t now_utc_ns,
                                             std::string* id_json = nullptr);

}  // namespace plumb::protocol
