// SPDX-License-Identifier: Apache-2.0
// The Bewis / RION BCD bus over raw termios: read-XY transactions only (docs/devices.md §2).
//
// Nothing here sends the zero, address or baud commands: a daemon must never re-zero a
// sensor on its own; those frames are built by bcd_codec.hpp for an explicit technician
// command only.
#include <fmt/format.h>

#include <algorithm>

#include "bus_common.hpp"
#include "factories.hpp"
#include "plumb/drivers/paced_bus.hpp"
#include "plumb/drivers/presets.hpp"
#include "plumb/drivers/serial_port.hpp"

namespace plumb::drivers {
namespace {

struct BcdSensor {
  SensorOptions options;
  BcdSensorConfig config;
  std::vector<std::uint8_t> request;
  std::size_t reply_bytes = 0;
  bool failing = false;
  std::string who;  // "id (slave N)" for messages
};

class BcdBus final : public Bus, public PacedBus {
 public:
  explicit BcdBus(BusOptions o) : opt_(std::move(o)) {}
  ~BcdBus() override { close(); }

  std::string_view protocol() const noexcept override { return kProtocolBcd; }

  DriverResult<std::size_t> add_sensor(const SensorOptions& o) override {
    auto c = resolve_bcd_sensor(o);
    if (!c) return unexpected(c.error());
    BcdSensor s{o, *c,    bcd::build_read_xy(c->framing, c->address),
                0, false, fmt::format("{} (address {})", o.id, c->address)};
    s.reply_bytes = 1 + 1 + c->framing.address_width + 1 + bcd::layout_bytes(c->layout) + 1;
    sensors_.push_back(std::move(s));
    return sensors_.size() - 1;
  }
  std::size_t sensor_count() const noexcept override { return sensors_.size(); }
  const SensorOptions& sensor(std::size_t i) const override { return sensors_.at(i).options; }

  DriverStatus open() override {
    if (port_.valid()) return {};
    auto p = SerialPort::open(opt_.serial, opt_.lock);
    if (!p) return unexpected(p.error());
    port_ = std::move(*p);
    return {};
  }
  void close() noexcept override { port_.close(); }
  bool is_open() const noexcept override { return port_.valid(); }
  // PacedBus: the poller waits for the pause (docs/devices.md "Between transactions").
  MonoTime ready_at() const noexcept override { return next_request_; }

  DriverResult<RawReading> poll(std::size_t index, MonoTime deadline) override {
    return detail::poll_sensor(sensors_, index, [&](BcdSensor& s) {
      auto r = poll_once(s, deadline);
      line_clean_ = r.has_value();
      if (!r && port_.valid() &&
          detail::recover_line(r.error().code, port_.fd(), opt_.serial, deadline))
        close();
      return r;
    });
  }

 private:
  DriverResult<RawReading> poll_once(BcdSensor& sensor, MonoTime deadline) {
    if (!port_.valid()) {
      if (auto o = open(); !o) return unexpected(o.error());
    }
    detail::sleep_until_mono(std::min(next_request_, deadline));
    const std::string& who = sensor.who;  // built once in add_sensor
    // Stale input (a late or cut-off reply, noise) is discarded before the request, unless
    // the last transaction ended with a complete, good reply: then nothing is pending, and
    // a healthy poll saves the tcflush system call (issue 12 "CPU").
    if (!line_clean_) port_.flush_input();
    line_clean_ = false;
    if (opt_.direction) opt_.direction(true);
    auto w = port_.write_all(sensor.request, deadline);
    if (opt_.direction) {
      port_.drain_output();  // the last stop bit has left the UART
      opt_.direction(false);
    }
    if (!w) {
      DriverError e = w.error();
      e.message = fmt::format("{}: {}", who, e.message);
      return unexpected(std::move(e));
    }
    // Wait for the first byte up to the response timeout, then each further byte up to the
    // byte timeout, never past the caller's deadline (the same rule as libmodbus).
    std::uint8_t buf[64];
    std::size_t have = 0;
    const std::size_t want = sensor.reply_bytes;
    MonoTime until = std::min(deadline, mono_now() + Millis(opt_.response_timeout_ms));
    while (have < want) {
      auto n = port_.read_some(std::span(buf + have, sizeof buf - have), until);
      if (!n) {
        DriverError e = n.error();
        e.message = fmt::format("{}: {}", who, e.message);
        next_request_ = mono_now() + Millis(opt_.inter_request_pause_ms);
        return unexpected(std::move(e));
      }
      if (*n == 0) break;  // timed out
      if (have == 0 && buf[0] != sensor.config.framing.header) {
        have += *n;
        break;  // not a frame start: garbage
      }
      have += *n;
      if (auto len = bcd::announced_length(std::span(buf, have)); len && *len != want) {
        break;  // a frame of another length: decode reports it
      }
      until = std::min(deadline, mono_now() + Millis(opt_.byte_timeout_ms));
    }
    const Timestamp t = now();
    next_request_ = mono_time(t.mono_ns) + Millis(opt_.inter_request_pause_ms);
    if (have == 0) return driver_fail(DriverErrc::timeout, fmt::format("{}: no reply", who));
    if (have < want && buf[0] == sensor.config.framing.header) {
      auto len = bcd::announced_length(std::span(buf, have));
      if (!len || *len == want)
        return driver_fail(DriverErrc::framing,
                           fmt::format("{}: truncated reply, {} of {} bytes", who, have, want));
    }
    auto v = bcd::decode_read_xy_reply(sensor.config.framing, sensor.config.layout,
                                       sensor.config.address, std::span(buf, have));
    if (!v) {
      DriverError e = v.error();
      e.message = fmt::format("{}: {}", who, e.message);
      return unexpected(std::move(e));
    }
    for (double a : {v->x_deg, v->y_deg}) {
      if (a < sensor.config.min_deg || a > sensor.config.max_deg)
        return driver_fail(DriverErrc::out_of_range,
                           fmt::format("{}: angle {} deg outside [{}, {}] deg", who, a,
                                       sensor.config.min_deg, sensor.config.max_deg));
    }
    RawReading r;
    r.sensor_id = sensor.options.id;
    r.time = t;
    r.x_deg = v->x_deg;
    r.y_deg = v->y_deg;
    r.temperature_c = v->temperature_c;
    if (t.utc_unsynced) r.quality |= kQualityClockUnsynced;
    return r;
  }

  BusOptions opt_;
  std::vector<BcdSensor> sensors_;
  SerialPort port_;
  MonoTime next_request_{};
  bool line_clean_ = false;  // the last poll ended with a complete, good reply
};

}  // namespace

std::unique_ptr<Bus> detail::make_bcd_bus(const BusOptions& options) {
  return std::make_unique<BcdBus>(options);
}

}  // namespace plumb::drivers
