// SPDX-License-Identifier: Apache-2.0
// The CANopen CiA 410 bus: SDO set-up, NMT start, SYNC or event timer, TPDO1, heartbeat, EMCY.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <optional>
#include <vector>

#include "factories.hpp"
#include "plumb/drivers/can_bus.hpp"
#include "plumb/drivers/can_cia410.hpp"
#include "plumb/time.hpp"
#include "recovery.hpp"

namespace plumb::drivers {

namespace {

using namespace canopen;

struct Node {
  SensorOptions options;
  std::uint8_t id = 0;
  std::uint16_t resolution_mdeg = 0;
  bool set_up = false;
  std::optional<CanFrame> latest;  // newest TPDO1 not yet returned
  Timestamp latest_time;
  MonoTime last_heartbeat{};
  std::optional<NmtState> state;
  std::optional<Emergency> emcy;      // an EMCY not yet reported
  std::optional<CanFrame> sdo_frame;  // an SDO reply not yet looked at
  bool failing = false;
  // After NMT start, heartbeats already queued still say pre-operational: ignore those until
  // the node reports operational or the grace time ends.
  MonoTime start_grace_until{};
};
// CiA 301 leaves the reaction time to NMT start to the device; half a second is generous.
constexpr Millis kStartGrace{500};

class CanopenBus final : public Bus {
 public:
  CanopenBus(CanBusOptions o, CanChannel ch) : opt_(std::move(o)), channel_(std::move(ch)) {}

  std::string_view protocol() const noexcept override { return kProtocolCanopen; }

  DriverResult<std::size_t> add_sensor(const SensorOptions& o) override {
    if (o.driver != kDriverCia410)
      return driver_fail(DriverErrc::invalid_config,
                         fmt::format("sensor {}: driver '{}' on a CANopen bus; valid: {}", o.id,
                                     o.driver, kDriverCia410));
    if (o.address < 1 || o.address > kMaxNode)
      return driver_fail(
          DriverErrc::invalid_config,
          fmt::format("sensor {}: node id {} not in 1..127 (CiA 301)", o.id, o.address));
    if (!o.options.empty())
      return driver_fail(DriverErrc::invalid_config,
                         fmt::format("sensor {}: cia410 takes no options", o.id));
    for (const auto& n : nodes_)
      if (n.id == o.address)
        return driver_fail(DriverErrc::invalid_config,
                           fmt::format("sensor {}: node {} used twice", o.id, o.address));
    Node n;
    n.options = o;
    n.id = static_cast<std::uint8_t>(o.address);
    nodes_.push_back(std::move(n));
    channel_.set_filters(filters());
    return nodes_.size() - 1;
  }
  std::size_t sensor_count() const noexcept override { return nodes_.size(); }
  const SensorOptions& sensor(std::size_t i) const override { return nodes_.at(i).options; }

  DriverStatus open() override {
    if (channel_.valid()) return {};
    if (opt_.interface.empty())
      return driver_fail(DriverErrc::invalid_config, "CANopen bus: no interface");
    auto ch = CanChannel::open(opt_.interface, filters());
    if (!ch) return unexpected(ch.error());
    channel_ = std::move(*ch);
    for (auto& n : nodes_) n.set_up = false;
    return {};
  }
  void close() noexcept override { channel_.close(); }
  bool is_open() const noexcept override { return channel_.valid(); }

  DriverResult<RawReading> poll(std::size_t index, MonoTime deadline) override {
    return detail::poll_sensor(nodes_, index, [&](Node& n) { return poll_once(n, deadline); });
  }

 private:
  std::vector<CanFilter> filters() const {
    std::vector<CanFilter> f;
    for (const auto& n : nodes_)
      for (std::uint32_t fn : {kCobTpdo1, kCobHeartbeat, kCobEmcy, kCobSdoTx})
        f.push_back({fn + n.id, kCanStdIdMask, false});
    return f;
  }

  Node* find(std::uint8_t id) {
    for (auto& n : nodes_)
      if (n.id == id) return &n;
    return nullptr;
  }

  void dispatch(const CanFrame& f) {
    if (f.extended || f.rtr) return;
    const auto c = split_cob_id(f.id);
    Node* n = find(c.node);
    if (n == nullptr) return;
    if (c.function == kCobTpdo1) {
      // Kept raw: it is decoded with the resolution when polled (a replay may deliver it
      // before the set-up has read 0x6000).
      n->latest = f;
      n->latest_time = now();
    } else if (c.function == kCobHeartbeat) {
      auto st = decode_heartbeat(f, n->id);
      if (!st) return;
      n->last_heartbeat = mono_now();
      if (*st == NmtState::boot_up && n->set_up) {
        spdlog::warn("{}: node {} booted again; repeating its set-up", n->options.id, n->id);
        n->set_up = false;
      }
      if (*st != NmtState::operational && mono_now() < n->start_grace_until) return;
      n->start_grace_until = MonoTime{};
      n->state = *st;
    } else if (c.function == kCobEmcy) {
      auto e = decode_emcy(f, n->id);
      if (!e) return;
      if (e->code == 0) {
        spdlog::info("{}: node {} EMCY error reset", n->options.id, n->id);
        n->emcy.reset();
      } else {
        spdlog::warn("{}: node {} EMCY 0x{:04X} register 0x{:02X}", n->options.id, n->id, e->code,
                     e->error_register);
        n->emcy = *e;
      }
    } else if (c.function == kCobSdoTx) {
      n->sdo_frame = f;
    }
  }

  // Reads and dispatches frames until `done()` or the deadline (MonoTime{}: only what is
  // queued).
  template <class Done>
  DriverStatus pump(MonoTime deadline, Done done) {
    for (;;) {
      if (done()) return {};
      auto f = channel_.read(deadline);
      if (!f) {
        if (f.error().code == DriverErrc::port_unavailable) close();
        return unexpected(f.error());
      }
      if (!*f) return {};  // deadline
      dispatch(**f);
    }
  }

  DriverResult<SdoReply> sdo(Node& n, const CanFrame& request, std::uint16_t index,
                             std::uint8_t sub, MonoTime deadline) {
    const MonoTime until = std::min(deadline, mono_now() + Millis(opt_.sdo_timeout_ms));
    // A reply already queued is used if it names this object (a stale one is skipped below).
    if (auto w = channel_.write(request, until); !w) return unexpected(w.error());
    for (;;) {
      if (auto p = pump(until, [&] { return n.sdo_frame.has_value(); }); !p)
        return unexpected(p.error());
      if (!n.sdo_frame)
        return driver_fail(DriverErrc::timeout,
                           fmt::format("{}: no SDO reply from node {} for 0x{:04X}:{}",
                                       n.options.id, n.id, index, sub));
      auto r = decode_sdo_reply(*n.sdo_frame, n.id, index, sub);
      n.sdo_frame.reset();
      if (!r && r.error().code == DriverErrc::framing) continue;  // a stale reply: keep waiting
      if (!r) return r;
      if (r->kind == SdoReply::Kind::abort)
        return driver_fail(DriverErrc::io_error,
                           fmt::format("{}: node {} aborted SDO 0x{:04X}:{}: {}", n.options.id,
                                       n.id, index, sub, describe_abort(r->abort_code)));
      return r;
    }
  }

  DriverStatus set_up(Node& n, MonoTime deadline) {
    auto res = sdo(n, encode_sdo_upload(n.id, kObjResolution, 0), kObjResolution, 0, deadline);
    if (!res) return unexpected(res.error());
    if (res->kind != SdoReply::Kind::upload || res->value == 0 || res->value > 0xFFFF)
      return driver_fail(
          DriverErrc::framing,
          fmt::format("{}: resolution 0x6000 = {} is not a u16 > 0", n.options.id, res->value));
    n.resolution_mdeg = static_cast<std::uint16_t>(res->value);
    if (opt_.configure_tpdo) {
      const bool sync = opt_.trigger == TpdoTrigger::sync;
      const std::uint32_t type = sync ? kTransmissionSync : kTransmissionEventMfr;
      auto t = sdo(n, encode_sdo_download(n.id, kObjTpdo1Comm, kTpdoSubTransmissionType, type, 1),
                   kObjTpdo1Comm, kTpdoSubTransmissionType, deadline);
      if (!t) return unexpected(t.error());
      if (!sync) {
        const auto ms =
            static_cast<std::uint32_t>(std::clamp<std::int64_t>(opt_.event_timer_ms, 1, 0xFFFF));
        auto e = sdo(n, encode_sdo_download(n.id, kObjTpdo1Comm, kTpdoSubEventTimer, ms, 2),
                     kObjTpdo1Comm, kTpdoSubEventTimer, deadline);
        if (!e) return unexpected(e.error());
      }
    }
    if (auto w = channel_.write(encode_nmt(NmtCommand::start, n.id), deadline); !w) return w;
    n.set_up = true;
    n.state.reset();
    n.last_heartbeat = mono_now();  // the timeout runs from the start
    n.start_grace_until = n.last_heartbeat + kStartGrace;
    spdlog::info("{}: node {} started, resolution {} mdeg", n.options.id, n.id, n.resolution_mdeg);
    return {};
  }

  DriverResult<RawReading> poll_once(Node& n, MonoTime deadline) {
    if (!channel_.valid())
      if (auto o = open(); !o) return unexpected(o.error());
    if (auto p = pump(MonoTime{}, [] { return false; }); !p) return unexpected(p.error());
    if (!n.set_up)
      if (auto s = set_up(n, deadline); !s) return unexpected(s.error());
    if (n.emcy) {
      const Emergency e = *n.emcy;
      n.emcy.reset();
      return driver_fail(DriverErrc::io_error,
                         fmt::format("{}: node {} EMCY 0x{:04X}, error register 0x{:02X}",
                                     n.options.id, n.id, e.code, e.error_register));
    }
    if (opt_.heartbeat_timeout_ms > 0) {
      const Nanos age = mono_now() - n.last_heartbeat;
      if (age > Millis(opt_.heartbeat_timeout_ms))
        return driver_fail(
            DriverErrc::timeout,
            fmt::format("{}: node {} heartbeat lost: last one {} ms ago (timeout {} ms)",
                        n.options.id, n.id, std::chrono::duration_cast<Millis>(age).count(),
                        opt_.heartbeat_timeout_ms));
    }
    if (n.state && *n.state != NmtState::operational) {
      const NmtState st = *n.state;
      n.set_up = false;  // start it again on the next poll
      return driver_fail(DriverErrc::io_error, fmt::format("{}: node {} is {}, not operational",
                                                           n.options.id, n.id, to_string(st)));
    }
    if (!n.latest && opt_.trigger == TpdoTrigger::sync)
      if (auto w = channel_.write(encode_sync(), deadline); !w) return unexpected(w.error());
    if (auto p = pump(deadline, [&] { return n.latest.has_value(); }); !p)
      return unexpected(p.error());
    if (!n.latest)
      return driver_fail(
          DriverErrc::timeout,
          fmt::format("{}: no TPDO1 from node {} before the deadline", n.options.id, n.id));
    const CanFrame f = *n.latest;
    n.latest.reset();
    auto s = decode_tpdo1(f, n.id, n.resolution_mdeg);
    if (!s) return unexpected(s.error());
    RawReading r;
    r.sensor_id = n.options.id;
    r.time = n.latest_time;
    if (r.time.utc_unsynced) r.quality |= kQualityClockUnsynced;
    r.x_deg = s->long_deg;
    r.y_deg = s->lateral_deg;
    return r;
  }

  CanBusOptions opt_;
  CanChannel channel_;
  std::vector<Node> nodes_;
};

}  // namespace

std::unique_ptr<Bus> detail::make_canopen_bus(const CanBusOptions& options, CanChannel channel) {
  return std::make_unique<CanopenBus>(options, std::move(channel));
}

}  // namespace plumb::drivers
