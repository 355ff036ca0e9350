// SPDX-License-Identifier: Apache-2.0
// One page of the "export" method (export_page.hpp, docs/protocol.md "Export").
#include "export_page.hpp"

#include <algorithm>
#include <nlohmann/json.hpp>

#include "sample_json.hpp"

namespace plumb::daemon {

std::string export_page(const protocol::Request& r, storage::Reader* rd) {
  using json = nlohmann::json;
  using protocol::ErrorCode;
  if (rd == nullptr) {
    return protocol::error_reply(r.id_json, ErrorCode::storage_error,
                                 "the database cannot be opened");
  }
  // Samples are unique per (utc_ns, sensor) (docs/storage.md §2), so the last time of a page
  // is an exact cursor: the next page starts 1 ns after it.
  const std::int64_t lo =
      r.after_utc_ns ? std::max(r.from_utc_ns, *r.after_utc_ns + 1) : r.from_utc_ns;
  storage::SqlResult<std::vector<storage::StoredSample>> rows =
      std::vector<storage::StoredSample>{};
  if (lo < r.to_utc_ns) {
    // One more than the page: whether another page follows, without an empty last request.
    rows = rd->samples(r.sensor, lo, r.to_utc_ns, r.limit + 1);
    if (!rows)
      return protocol::error_reply(r.id_json, ErrorCode::storage_error, rows.error().message);
  }
  const bool more = static_cast<std::int64_t>(rows->size()) > r.limit;
  if (more) rows->resize(static_cast<std::size_t>(r.limit));
  // Each sample as `latest` and `watch` give it, plus what only storage knows: the
  // monotonic time and the boot it was taken in (docs/conventions.md §7).
  std::string samples = "[";
  for (std::size_t i = 0; i < rows->size(); ++i) {
    const auto& row = (*rows)[i];
    std::string one = sample_json(row.sample);
    one.pop_back();  // the closing brace
    one += ",\"mono_ns\":" + std::to_string(row.sample.time.mono_ns) +
           ",\"boot_id\":" + json(row.boot_id).dump() + "}";
    if (i > 0) samples += ',';
    samples += one;
  }
  samples += "]";
  const json next = more ? json(rows->back().sample.time.utc_ns) : json(nullptr);
  const json head = {
      {"sensor", r.sensor}, {"from_utc_ns", r.from_utc_ns}, {"to_utc_ns", r.to_utc_ns}};
  // The samples are already JSON text: spliced in rather than parsed again.
  std::string result = head.dump();
  result.pop_back();  // the closing brace
  result += ",\"next_after_utc_ns\":" + next.dump() + ",\"samples\":" + samples + "}";
  return protocol::ok_reply(r.id_json, result);
}

}  // namespace plumb::daemon
