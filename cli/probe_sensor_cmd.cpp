// SPDX-License-Identifier: Apache-2.0
// plumbctl probe --sensor: one configured sensor's settings for the probe (probe_sensor.hpp).
// (A *_cmd.cpp file: linked into plumbctl with plumb::config and plumb::daemon.)
#include <fmt/format.h>

#include <cstdlib>

#include "plumb/config/config.hpp"
#include "plumb/daemon/pipeline.hpp"
#include "plumb/storage/reader.hpp"
#include "probe_sensor.hpp"

namespace plumbctl {
namespace {

// The sensor's active calibration in plumbd's database (read-only); none when unreadable.
plumb::daemon::ActiveCalibration stored_calibration(const std::string& db_path,
                                                    const std::string& sensor_id,
                                                    std::string& note) {
  plumb::daemon::ActiveCalibration none;
  auto reader = plumb::storage::Reader::open(db_path);
  if (!reader) {
    note = fmt::format("database {} not readable: {}", db_path, reader.error().message);
    return none;
  }
  auto id = reader->active_calibration(sensor_id);
  if (!id) {
    note = fmt::format("database {}: {}", db_path, id.error().message);
    return none;
  }
  if (*id == 0) return none;
  auto all = reader->calibrations(sensor_id);
  if (!all) {
    note = fmt::format("database {}: {}", db_path, all.error().message);
    return none;
  }
  for (const auto& c : *all) {
    if (c.id != *id) continue;
    if (auto a = plumb::daemon::from_stored(c)) return *a;
    note = fmt::format("calibration {} cannot be used", *id);
  }
  return none;
}

}  // namespace

std::string default_config_path() {
  if (const char* p = std::getenv("PLUMB_CONFIG"); p != nullptr && *p != '\0') return p;
  return "/etc/plumb/plumbd.toml";
}

plumb::Result<ProbeSensor> probe_sensor_from_config(const std::string& config_path,
                                                    const std::string& sensor_id) {
  auto cfg = plumb::config::load_file(config_path);
  if (!cfg) return plumb::fail(plumb::Errc::invalid_argument, cfg.error().message());
  const plumb::config::Sensor* s = nullptr;
  std::string known;
  for (const auto& c : cfg->sensors) {
    if (c.id == sensor_id) s = &c;
    known += (known.empty() ? "" : ", ") + c.id;
  }
  if (s == nullptr) {
    return plumb::fail(plumb::Errc::not_found, fmt::format("{}: no sensor '{}' (configured: {})",
                                                           config_path, sensor_id, known));
  }
  const plumb::config::Bus* b = cfg->find_bus(s->bus);
  ProbeSensor p;
  p.sensor = s->driver;
  p.can = plumb::config::is_can_protocol(b->protocol);
  if (p.can) {
    p.can_bus = b->can;
    p.can_bus.configure_tpdo = false;  // a probe reads; it never rewrites the node's set-up
  } else {
    p.bus = b->options;
  }
  auto cal = stored_calibration(cfg->storage.path, s->id, p.calibration_note);
  p.calibration_id = cal.id;
  auto plan = plumb::model::ApplyPlan::make(plumb::daemon::sensor_setup(*cfg, *s, cal));
  if (!plan) {
    return plumb::fail(plumb::Errc::invalid_argument,
                       fmt::format("sensor {}: {}", s->id, plan.error().message));
  }
  p.plan = *plan;
  auto axis = [](const plumb::config::AxisSource& a) {
    return fmt::format("{}dev_{}", a.negate ? "-" : "+", a.from_device_y ? "y" : "x");
  };
  const auto& ser = b->options.serial;
  p.describe = fmt::format(
      "sensor {} ({}) on bus {} ({}), x = {}, y = {}, yaw {} deg, calibration {}{}", s->id,
      s->driver.driver, b->name,
      p.can ? b->can.interface : fmt::format("{}, {} {}{}{}", ser.device, ser.baud, ser.data_bits, ser.parity, ser.stop_bits),
      axis(s->x), axis(s->y), s->nominal_yaw_deg,
      cal.id == 0 ? std::string("none") : std::to_string(cal.id),
      p.calibration_note.empty() ? "" : " (" + p.calibration_note + ")");
  return p;
}

}  // namespace plumbctl
