// SPDX-License-Identifier: Apache-2.0
// The Modbus RTU bus over libmodbus 3.1.6: register-map reads of several slaves on one port.
#include <fmt/format.h>
#include <modbus/modbus.h>
#include <poll.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>

#include "bus_common.hpp"
#include "factories.hpp"
#include "modbus_rtu_io.hpp"
#include "plumb/drivers/modbus_codec.hpp"
#include "plumb/drivers/paced_bus.hpp"
#include "plumb/drivers/presets.hpp"
#include "plumb/drivers/serial_port.hpp"

namespace plumb::drivers {

using detail::map_errno;
using detail::read_reply;
using detail::ReplyRead;

namespace {

struct ModbusCtxDeleter {
  void operator()(modbus_t* ctx) const noexcept {
    modbus_close(ctx);
    modbus_free(ctx);
  }
};
using ModbusCtx = std::unique_ptr<modbus_t, ModbusCtxDeleter>;

struct ModbusSensor {
  SensorOptions options;
  ModbusSensorConfig config;
  std::vector<modbus::ReadBlock> reads;
  bool failing = false;
  // The mode/unit registers (RegisterMap::checks) were read and right since the port opened
  // and since the last failed poll; false makes the next poll check them first.
  bool setup_checked = false;
  std::string who;  // "id (slave N)" for messages
};

// libmodbus 3.1.6 has no user data pointer: the custom-RTS callback finds the bus's hook
// through this table, keyed by context.
std::mutex g_rts_mu;
std::map<modbus_t*, const std::function<void(bool)>*> g_rts_hooks;

void custom_rts(modbus_t* ctx, int on) {
  const std::function<void(bool)>* hook = nullptr;
  {
    std::lock_guard lock(g_rts_mu);
    auto it = g_rts_hooks.find(ctx);
    if (it != g_rts_hooks.end()) hook = it->second;
  }
  if (hook != nullptr && *hook) (*hook)(on != 0);
}

class ModbusBus final : public Bus, public PacedBus {
 public:
  explicit ModbusBus(BusOptions o) : opt_(std::move(o)) {}
  ~ModbusBus() override { close(); }

  std::string_view protocol() const noexcept override { return kProtocolModbus; }

  DriverResult<std::size_t> add_sensor(const SensorOptions& o) override {
    auto c = resolve_modbus_sensor(o);
    if (!c) return unexpected(c.error());
    sensors_.push_back({o, *c, modbus::plan_reads(c->map), false, false,
                        fmt::format("{} (slave {})", o.id, c->address)});
    return sensors_.size() - 1;
  }
  std::size_t sensor_count() const noexcept override { return sensors_.size(); }
  const SensorOptions& sensor(std::size_t i) const override { return sensors_.at(i).options; }

  DriverStatus open() override {
    if (ctx_) return {};
    const auto& s = opt_.serial;
    if (auto c = check_serial(s); !c) return c;
    if (opt_.lock) {
      auto l = lock_port(s.device);
      if (!l) return unexpected(l.error());
      lock_ = std::move(*l);
    }
    ModbusCtx ctx(modbus_new_rtu(s.device.c_str(), s.baud, s.parity, s.data_bits, s.stop_bits));
    if (!ctx) {
      lock_.reset();
      return driver_fail(
          DriverErrc::invalid_config,
          fmt::format("{}: libmodbus refused the settings: {}", s.device, modbus_strerror(errno)));
    }
    if (modbus_connect(ctx.get()) != 0) {
      const int e = errno;
      lock_.reset();
      // modbus_connect leaves the context unconnected; the deleter's modbus_close is harmless.
      return driver_fail(e == EBUSY ? DriverErrc::port_busy : DriverErrc::port_unavailable,
                         fmt::format("{}: {}", s.device, modbus_strerror(e)));
    }
    if (opt_.rs485_mode && modbus_rtu_set_serial_mode(ctx.get(), MODBUS_RTU_RS485) != 0) {
      // docs/devices.md §1: the kernel RS-485 ioctl fails with ENOTTY on a pty or a plain UART.
      spdlog::warn("{}: kernel RS-485 mode unavailable ({}); continuing in RS-232 mode", s.device,
                   modbus_strerror(errno));
    }
    set_exclusive(modbus_get_socket(ctx.get()), true);
    if (opt_.direction) {
      {
        std::lock_guard lock(g_rts_mu);
        g_rts_hooks[ctx.get()] = &opt_.direction;
      }
      // MODBUS_RTU_RTS_UP: "on" while sending (modbus-rtu.h); libmodbus calls custom_rts.
      if (modbus_rtu_set_custom_rts(ctx.get(), custom_rts) != 0 ||
          modbus_rtu_set_rts(ctx.get(), MODBUS_RTU_RTS_UP) != 0)
        spdlog::warn("{}: libmodbus refused the custom RTS hook: {}", s.device,
                     modbus_strerror(errno));
    }
    // libmodbus only sends (modbus_send_raw_request); plumb reads and times the replies itself
    // (read_reply), so libmodbus's response and byte timeouts are not used.
    modbus_set_error_recovery(ctx.get(), MODBUS_ERROR_RECOVERY_NONE);
    ctx_ = std::move(ctx);
    line_clean_ = false;
    // A (re)connected port may lead to other devices, or to the same ones set up anew.
    for (auto& sensor : sensors_) sensor.setup_checked = false;
    return {};
  }

  void close() noexcept override {
    if (ctx_) {
      set_exclusive(modbus_get_socket(ctx_.get()), false);
      std::lock_guard lock(g_rts_mu);
      g_rts_hooks.erase(ctx_.get());
    }
    ctx_.reset();
    lock_.reset();
  }
  bool is_open() const noexcept override { return static_cast<bool>(ctx_); }
  // PacedBus: the poller waits for the pause (docs/devices.md "Between transactions").
  MonoTime ready_at() const noexcept override { return next_request_; }

  DriverResult<RawReading> poll(std::size_t index, MonoTime deadline) override {
    return detail::poll_sensor(sensors_, index,
                               [&](ModbusSensor& s) { return poll_once(s, deadline); });
  }

 private:
  DriverResult<RawReading> poll_once(ModbusSensor& sensor, MonoTime deadline) {
    if (!ctx_) {
      if (auto o = open(); !o) return unexpected(o.error());
    }
    if (!sensor.setup_checked || sensor.failing) {
      // At start, after a reconnect and after a failure (the device may have been power
      // cycled or swapped): its mode and unit registers first (docs/devices.md).
      if (auto c = check_setup(sensor, deadline); !c) return unexpected(std::move(c).error());
    }
    detail::sleep_until_mono(std::min(next_request_, deadline));
    const std::string& who = sensor.who;  // built once in add_sensor
    std::vector<std::uint16_t> all;
    std::uint16_t block_start = 0;
    RawReading reading;
    for (std::size_t b = 0; b < sensor.reads.size(); ++b) {
      const auto& blk = sensor.reads[b];
      if (deadline <= mono_now())
        return driver_fail(DriverErrc::timeout, fmt::format("{}: deadline passed", who));
      auto regs_or = transact(sensor, blk, deadline);
      next_request_ = mono_now() + Millis(opt_.inter_request_pause_ms);
      if (!regs_or) {
        recover(regs_or.error().code, deadline);
        return unexpected(std::move(regs_or).error());
      }
      const std::vector<std::uint16_t>& got = *regs_or;
      const std::uint16_t* regs = got.data();
      if (b == 0) {
        reading.time = now();  // time of the (first) reply
        block_start = blk.start;
        all.assign(regs, regs + blk.count);
      } else {
        // A second block (temperature far from the axes): stitch as a sparse copy.
        const std::size_t offset = blk.start >= block_start ? blk.start - block_start : 0;
        if (all.size() < offset + blk.count) all.resize(offset + blk.count, 0);
        std::copy(regs, regs + blk.count, all.begin() + static_cast<long>(offset));
      }
    }
    auto axes = modbus::decode_axes(sensor.config.map, block_start, all);
    if (!axes) {
      DriverError err = axes.error();
      err.message = fmt::format("{}: {}", who, err.message);
      return unexpected(std::move(err));
    }
    reading.sensor_id = sensor.options.id;
    reading.x_deg = axes->x_deg;
    reading.y_deg = axes->y_deg;
    reading.temperature_c = axes->temperature_c;
    if (reading.time.utc_unsynced) reading.quality |= kQualityClockUnsynced;
    return reading;
  }

  // Reads the sensor's checked registers (RegisterMap::checks) in one transaction and
  // compares them: device_setup when the device is in another mode or unit, so that its
  // registers are never read as the map's counts.
  DriverStatus check_setup(ModbusSensor& sensor, MonoTime deadline) {
    const auto blk = modbus::plan_checks(sensor.config.map);
    if (!blk) {
      sensor.setup_checked = true;
      return {};
    }
    detail::sleep_until_mono(std::min(next_request_, deadline));
    auto regs = transact(sensor, *blk, deadline);
    next_request_ = mono_now() + Millis(opt_.inter_request_pause_ms);
    if (!regs) {
      recover(regs.error().code, deadline);
      return unexpected(std::move(regs).error());
    }
    if (auto v = modbus::verify_checks(sensor.config.map, blk->start, *regs); !v) {
      DriverError err = std::move(v).error();
      err.message = fmt::format("{}: {}", sensor.who, err.message);
      return unexpected(std::move(err));
    }
    sensor.setup_checked = true;
    return {};
  }

  // One read: the request through libmodbus (so its custom-RTS DE/RE hook frames it), the
  // reply through read_reply, bounded by the deadline as a whole, decoded by the codec.
  DriverResult<std::vector<std::uint16_t>> transact(const ModbusSensor& sensor,
                                                    const modbus::ReadBlock& blk,
                                                    MonoTime deadline) {
    const std::string& who = sensor.who;
    const int fd = modbus_get_socket(ctx_.get());
    if (dirty_) {
      // The tail of a cut-off reply may still be arriving: the frame is over only when no
      // byte has come for a byte timeout (the gap this bus allows inside a frame).
      detail::drain_until_quiet(fd, Millis(opt_.byte_timeout_ms), deadline);
      dirty_ = mono_now() >= deadline;  // stopped by the deadline: maybe not quiet yet
    }
    if (mono_now() >= deadline)
      return driver_fail(DriverErrc::timeout, fmt::format("{}: deadline passed", who));
    const auto address = static_cast<std::uint8_t>(sensor.config.address);
    const std::uint8_t function = sensor.config.map.function;
    // PDU of MB App Protocol §6.3/§6.4 after the slave address; libmodbus adds the CRC.
    const std::uint8_t raw[6] = {address,
                                 function,
                                 static_cast<std::uint8_t>(blk.start >> 8),
                                 static_cast<std::uint8_t>(blk.start & 0xFF),
                                 static_cast<std::uint8_t>(blk.count >> 8),
                                 static_cast<std::uint8_t>(blk.count & 0xFF)};
    // Stale input (a late or cut-off reply, noise) is discarded before the request, unless
    // the last transaction ended with a complete, good reply: then nothing is pending, and
    // a healthy poll saves the tcflush system call (issue 12 "CPU").
    if (!line_clean_) modbus_flush(ctx_.get());
    line_clean_ = false;
    if (modbus_send_raw_request(ctx_.get(), raw, sizeof raw) < 0)
      return unexpected(map_errno(errno, who));
    const MonoTime sent = mono_now();
    ReplyRead r = read_reply(fd, function, blk.count, Millis(opt_.response_timeout_ms),
                             Millis(opt_.byte_timeout_ms), deadline);
    if (r.error != 0) return unexpected(map_errno(r.error, who));
    if (!r.complete) {
      if (!r.frame.empty()) dirty_ = true;
      const auto waited_ms = std::chrono::duration<double, std::milli>(mono_now() - sent).count();
      if (r.frame.empty())
        return driver_fail(DriverErrc::timeout,
                           fmt::format("{}: no reply within {:.0f} ms{}", who, waited_ms,
                                       r.deadline_hit ? " (transaction deadline)" : ""));
      return driver_fail(
          DriverErrc::timeout,
          fmt::format("{}: incomplete reply, {} bytes in {:.0f} ms{}", who, r.frame.size(),
                      waited_ms, r.deadline_hit ? " (transaction deadline)" : ""));
    }
    auto regs = modbus::decode_read_response(r.frame, address, function, blk.count);
    if (!regs) {
      DriverError e = regs.error();
      e.message = fmt::format("{}: {}", who, e.message);
      return unexpected(std::move(e));
    }
    line_clean_ = true;
    return regs;
  }

  // After an error: a lost port is closed (reopened by the next poll); after a bad frame the
  // line is drained until quiet so that its tail does not become the next reply.
  void recover(DriverErrc code, MonoTime deadline) {
    if (detail::recover_line(code, modbus_get_socket(ctx_.get()), opt_.serial, deadline)) close();
  }

  BusOptions opt_;
  std::vector<ModbusSensor> sensors_;
  UniqueFd lock_;
  ModbusCtx ctx_;
  MonoTime next_request_{};
  bool dirty_ = false;       // a reply was cut off: its tail may still arrive
  bool line_clean_ = false;  // the last transaction ended with a complete, good reply
};

}  // namespace

std::unique_ptr<Bus> detail::make_modbus_bus(const BusOptions& options) {
  return std::make_unique<ModbusBus>(options);
}

}  // namespace plumb::drivers
