// SPDX-License-Identifier: Apache-2.0
// The J1939 slope-sensor bus (SSI / SSI2 averaged per poll).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <optional>
#include <vector>

#include "factories.hpp"
#include "plumb/drivers/can_bus.hpp"
#include "plumb/drivers/can_j1939.hpp"
#include "plumb/time.hpp"
#include "recovery.hpp"

namespace plumb::drivers {

namespace {

using namespace j1939;

struct Sensor {
  SensorOptions options;
  std::uint8_t source = 0;
  bool ssi2 = false;
  Averager avg;
  Timestamp last_time;
  std::optional<DriverError> last_error;  // a decode error in this window
  bool failing = false;
};

class J1939Bus final : public Bus {
 public:
  J1939Bus(CanBusOptions o, CanChannel ch) : opt_(std::move(o)), channel_(std::move(ch)) {}

  std::string_view protocol() const noexcept override { return kProtocolJ1939; }

  DriverResult<std::size_t> add_sensor(const SensorOptions& o) override {
    if (o.driver != kDriverJ1939Ssi && o.driver != kDriverJ1939Ssi2)
      return driver_fail(DriverErrc::invalid_config,
                         fmt::format("sensor {}: driver '{}' on a J1939 bus; valid: {}, {}", o.id,
                                     o.driver, kDriverJ1939Ssi, kDriverJ1939Ssi2));
    // J1939-81: 254 is the null address, 255 global; a sensor has 0..253.
    if (o.address < 0 || o.address > 253)
      return driver_fail(
          DriverErrc::invalid_config,
          fmt::format("sensor {}: source address {} not in 0..253", o.id, o.address));
    if (!o.options.empty())
      return driver_fail(DriverErrc::invalid_config,
                         fmt::format("sensor {}: {} takes no options", o.id, o.driver));
    Sensor s;
    s.options = o;
    s.source = static_cast<std::uint8_t>(o.address);
    s.ssi2 = o.driver == kDriverJ1939Ssi2;
    for (const auto& t : sensors_)
      if (t.source == s.source && t.ssi2 == s.ssi2)
        return driver_fail(DriverErrc::invalid_config,
                           fmt::format("sensor {}: source address {} used twice", o.id, o.address));
    sensors_.push_back(std::move(s));
    channel_.set_filters(filters());
    return sensors_.size() - 1;
  }
  std::size_t sensor_count() const noexcept override { return sensors_.size(); }
  const SensorOptions& sensor(std::size_t i) const override { return sensors_.at(i).options; }

  DriverStatus open() override {
    if (channel_.valid()) return {};
    if (opt_.interface.empty())
      return driver_fail(DriverErrc::invalid_config, "J1939 bus: no interface");
    auto ch = CanChannel::open(opt_.interface, filters());
    if (!ch) return unexpected(ch.error());
    channel_ = std::move(*ch);
    return {};
  }
  void close() noexcept override { channel_.close(); }
  bool is_open() const noexcept override { return channel_.valid(); }

  DriverResult<RawReading> poll(std::size_t index, MonoTime deadline) override {
    return detail::poll_sensor(sensors_, index, [&](Sensor& s) { return poll_once(s, deadline); });
  }

 private:
  std::vector<CanFilter> filters() const {
    // PGN and source address must match; the priority bits (28-26) are ignored.
    std::vector<CanFilter> f;
    for (const auto& s : sensors_)
      f.push_back({((s.ssi2 ? kPgnSsi2 : kPgnSsi) << 8) | s.source, 0x03FFFFFF, true});
    return f;
  }

  void dispatch(const CanFrame& f) {
    if (!f.extended) return;
    const auto id = parse_id(f.id);
    for (auto& s : sensors_) {
      if (s.source != id.source || id.pgn != (s.ssi2 ? kPgnSsi2 : kPgnSsi)) continue;
      auto d = s.ssi2 ? decode_ssi2(f, s.source) : decode_ssi(f, s.source);
      if (!d) {
        s.last_error = d.error();
        continue;
      }
      s.avg.add(d->pitch_deg, d->roll_deg);
      s.last_time = now();
    }
  }

  DriverResult<RawReading> poll_once(Sensor& s, MonoTime deadline) {
    if (!channel_.valid())
      if (auto o = open(); !o) return unexpected(o.error());
    MonoTime until{};  // first whatever is queued, then wait for one frame
    for (;;) {
      auto f = channel_.read(until);
      if (!f) {
        if (f.error().code == DriverErrc::port_unavailable) close();
        return unexpected(f.error());
      }
      if (*f) {
        dispatch(**f);
        continue;
      }
      if (s.avg.count() > 0 || until == deadline) break;
      until = deadline;
    }
    if (s.avg.count() == 0) {
      if (s.last_error) {
        DriverError e = *s.last_error;
        s.last_error.reset();
        e.message = fmt::format("{}: {}", s.options.id, e.message);
        return unexpected(std::move(e));
      }
      return driver_fail(DriverErrc::timeout,
                         fmt::format("{}: no {} from source address {} before the deadline",
                                     s.options.id, s.ssi2 ? "SSI2" : "SSI", s.source));
    }
    RawReading r;
    r.sensor_id = s.options.id;
    r.time = s.last_time;
    if (r.time.utc_unsynced) r.quality |= kQualityClockUnsynced;
    r.x_deg = s.avg.mean_x();
    r.y_deg = s.avg.mean_y();
    r.x_spread_deg = s.avg.stddev_x();
    r.y_spread_deg = s.avg.stddev_y();
    if (s.avg.count() > 1) r.quality |= kQualityAveraged;
    s.avg.reset();
    s.last_error.reset();
    return r;
  }

  CanBusOptions opt_;
  CanChannel channel_;
  std::vector<Sensor> sensors_;
};

}  // namespace

std::unique_ptr<Bus> detail::make_j1939_bus(const CanBusOptions& options, CanChannel channel) {
  return std::make_unique<J1939Bus>(options, std::move(channel));
}

}  // namespace plumb::drivers
