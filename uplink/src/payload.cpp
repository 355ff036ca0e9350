// SPDX-License-Identifier: Apache-2.0
// Topics and JSON payloads (payload.hpp; docs/uplink.md "Payloads").
#include "plumb/uplink/payload.hpp"

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>

#include "plumb/reading.hpp"

namespace plumb::uplink {
namespace {

using nlohmann::json;
constexpr std::int64_t kMinuteNs = 60'000'000'000;

// Welford's running mean and M2 (sum of squared deviations); std is the sample standard
// deviation (n - 1), as storage's AxisStats (docs/storage.md "Rollups").
struct Running {
  std::int64_t n = 0;
  double mean = 0, m2 = 0;
  void add(double v) {
    ++n;
    const double d = v - mean;
    mean += d / static_cast<double>(n);
    m2 += d * (v - mean);
  }
  [[nodiscard]] double std_dev() const {
    return n > 1 ? std::sqrt(m2 / static_cast<double>(n - 1)) : 0.0;
  }
};

void put(json& j, const char* key, double v) {
  if (std::isfinite(v)) j[key] = round6(v);
}

std::int64_t minute_of(std::int64_t utc_ns) {
  std::int64_t m = utc_ns / kMinuteNs;
  if (m * kMinuteNs > utc_ns) --m;
  return m * kMinuteNs;
}

}  // namespace

std::string topic_level(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    out.push_back(c == '/' || c == '+' || c == '#' || u < 0x20 || u == 0x7f ? '_' : c);
  }
  if (out.empty()) out = "_";
  return out;
}

Topics::Topics(std::string prefix, std::string_view tower)
    : base_(std::move(prefix) + "/" + topic_level(tower)) {}

double round6(double v) noexcept { return std::round(v * 1e6) / 1e6; }

std::vector<MinuteRollup> minute_rollups(const std::vector<storage::KeyedSample>& rows) {
  struct Acc {
    Running x, y, xt, yt;
  };
  std::map<std::pair<std::string, std::int64_t>, Acc> acc;
  for (const auto& r : rows) {
    const auto& s = r.stored.sample;
    auto& a = acc[{s.sensor_id, minute_of(s.time.utc_ns)}];
    if ((s.quality & kQualityBadMask) != 0 || !std::isfinite(s.x_deg) || !std::isfinite(s.y_deg))
      continue;
    a.x.add(s.x_deg);
    a.y.add(s.y_deg);
    if (s.corrected && std::isfinite(s.corrected->xt_deg) && std::isfinite(s.corrected->yt_deg)) {
      a.xt.add(s.corrected->xt_deg);
      a.yt.add(s.corrected->yt_deg);
    }
  }
  std::vector<MinuteRollup> out;
  out.reserve(acc.size());
  for (const auto& [k, a] : acc) {
    MinuteRollup m;
    m.sensor_id = k.first;
    m.start_utc_ns = k.second;
    m.n = a.x.n;
    m.x_mean_deg = a.x.mean;
    m.y_mean_deg = a.y.mean;
    m.x_std_deg = a.x.std_dev();
    m.y_std_deg = a.y.std_dev();
    m.nc = a.xt.n;
    m.xt_mean_deg = a.xt.mean;
    m.yt_mean_deg = a.yt.mean;
    m.xt_std_deg = a.xt.std_dev();
    m.yt_std_deg = a.yt.std_dev();
    out.push_back(std::move(m));
  }
  return out;
}

std::string samples_payload(std::string_view tower, std::string_view sensor,
                            const std::vector<const storage::StoredSample*>& samples) {
  json a = json::array();
  for (const auto* st : samples) {
    const auto& s = st->sample;
    json r;
    r["utc_ns"] = s.time.utc_ns;
    put(r, "x_deg", s.x_deg);
    put(r, "y_deg", s.y_deg);
    if (s.corrected) {
      put(r, "xt_deg", s.corrected->xt_deg);
      put(r, "yt_deg", s.corrected->yt_deg);
      put(r, "tilt_deg", s.corrected->tilt_deg);
      put(r, "lean_azimuth_deg", s.corrected->lean_azimuth_deg);
      r["calibration_id"] = s.corrected->calibration_id;
    }
    if (s.temperature_c) put(r, "temperature_c", *s.temperature_c);
    r["quality"] = s.quality;
    a.push_back(std::move(r));
  }
  return json{{"tower", tower}, {"sensor", sensor}, {"samples", std::move(a)}}.dump();
}

std::string rollups_payload(std::string_view tower, std::string_view sensor,
                            const std::vector<const MinuteRollup*>& rollups, bool with_std) {
  json a = json::array();
  for (const auto* m : rollups) {
    json r;
    r["utc_ns"] = m->start_utc_ns;
    r["n"] = m->n;
    // The corrected tower-frame tilt when the sensor is calibrated, else the raw axes: the
    // byte budget (docs/uplink.md "Backhaul cost") has room for one pair of means; the rest
    // is stored (and the deviations can be asked for: rollup_std).
    if (m->nc > 0) {
      put(r, "xt_deg", m->xt_mean_deg);
      put(r, "yt_deg", m->yt_mean_deg);
      if (with_std) {
        put(r, "xt_std_deg", m->xt_std_deg);
        put(r, "yt_std_deg", m->yt_std_deg);
      }
      if (m->nc != m->n) r["nc"] = m->nc;
    } else if (m->n > 0) {
      put(r, "x_deg", m->x_mean_deg);
      put(r, "y_deg", m->y_mean_deg);
      if (with_std) {
        put(r, "x_std_deg", m->x_std_deg);
        put(r, "y_std_deg", m->y_std_deg);
      }
    }
    a.push_back(std::move(r));
  }
  return json{{"tower", tower}, {"sensor", sensor}, {"period_s", 60}, {"rollups", std::move(a)}}
      .dump();
}

std::string tower_payload(std::string_view tower, std::string_view base,
                          const std::vector<storage::TowerValue>& values) {
  json a = json::array();
  for (const auto& v : values) {
    json r;
    r["utc_ns"] = v.utc_ns;
    r["level"] = v.level;
    if (v.level != 0) {
      put(r, "xt_deg", v.xt_deg);
      put(r, "yt_deg", v.yt_deg);
    }
    put(r, "dx_t_m", v.dx_t_m);
    put(r, "dy_t_m", v.dy_t_m);
    put(r, "dn_m", v.dn_m);
    put(r, "de_m", v.de_m);
    a.push_back(std::move(r));
  }
  return json{{"tower", tower}, {"base", base}, {"values", std::move(a)}}.dump();
}

std::string events_payload(std::string_view tower,
                           const std::vector<const storage::KeyedEvent*>& events) {
  json a = json::array();
  for (const auto* e : events) {
    json r = {{"id", e->id},
              {"utc_ns", e->event.time.utc_ns},
              {"kind", e->kind},
              {"detail", e->event.detail}};
    if (!e->event.sensor_id.empty()) r["sensor"] = e->event.sensor_id;
    a.push_back(std::move(r));
  }
  return json{{"tower", tower}, {"events", std::move(a)}}.dump();
}

std::string status_payload(std::string_view tower, std::string_view state, std::string_view reason,
                           std::optional<std::int64_t> utc_ns, std::string_view version) {
  json j = {{"tower", tower}, {"state", state}};
  if (!reason.empty()) j["reason"] = reason;
  if (utc_ns) j["utc_ns"] = *utc_ns;
  if (!version.empty()) j["version"] = version;
  return j.dump();
}

std::optional<AlarmMessage> alarm_message(std::string_view tower, const storage::KeyedEvent& e) {
  json d = json::parse(e.event.detail, nullptr, false);
  if (d.is_discarded() || !d.is_object() || !d.contains("id")) return std::nullopt;
  AlarmMessage m;
  const json& id = d["id"];
  if (id.is_string()) {
    m.id = id.get<std::string>();
  } else if (id.is_number_integer()) {
    m.id = std::to_string(id.get<std::int64_t>());
  } else {
    return std::nullopt;
  }
  d["tower"] = tower;
  d["event_kind"] = e.kind;
  d["event_id"] = e.id;
  d["utc_ns"] = e.event.time.utc_ns;
  m.payload = d.dump();
  return m;
}

}  // namespace plumb::uplink
