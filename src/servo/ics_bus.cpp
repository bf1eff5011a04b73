#include <algorithm>
#include <stdexcept>

#include "bus_common.hpp"
#include "mealassist/servo/ics.hpp"
#include "mealassist/servo/servo_bus.hpp"

namespace mealassist::servo {

namespace {
constexpr std::chrono::microseconds kRetryQuiet{3000};  // ~30 bytes at 115200 baud
}  // namespace
namespace {
constexpr std::chrono::microseconds kIdCommandTimeout{600000};  // ID replies take ~500 ms
constexpr const char* kNoReadOnlyRead =
    "an ICS 3.5 servo has no read-only position read (A0|id 05 is ICS 3.6): it reports its "
    "position only in "
    "reply to a position or free command. Nothing was sent that could move it; use `free` (torque "
    "off) "
    "or `hold` (free, then hold there) to learn where it is";
}  // namespace

namespace {

// Who a command addresses, for messages: the ID commands talk to the one servo on the bus,
// whose ID is not known (read) or is being changed (write).
std::string who_text(BusOp op, const std::vector<ServoTarget>& targets) {
  if (op == BusOp::kReadId)
    return "the ICS servo (the only one on the bus; its ID is what is being read)";
  if (op == BusOp::kWriteId && !targets.empty())
    return "the ICS servo (the only one on the bus) being given ID " +
           std::to_string(targets.front().id);
  if (targets.empty()) return "ICS servo (no ID)";
  return "ICS servo " + detail::ids_text(targets);
}

}  // namespace

IcsBus::IcsBus(SerialPort& port, BusConfig config)
    : ServoBus(std::move(config), Protocol::kIcs), port_(port) {}

BusResult IcsBus::transact(BusOp op, std::vector<ServoTarget> targets, const Bytes& tx,
                           std::size_t reply_len,
                           const std::function<Decoded<int>(const Bytes&)>& decode,
                           Carries carries) {
  const std::string who = who_text(op, targets) + " on " + port_.name();
  const auto timeout = (op == BusOp::kReadId || op == BusOp::kWriteId)
                           ? std::max(config_.reply_timeout, kIdCommandTimeout)
                           : config_.reply_timeout;
  BusResult result;
  std::string why;
  for (int attempt = 1; attempt <= config_.retries + 1; ++attempt) {
    port_.flush_input();
    // Before a retry, let the line go quiet: the earlier attempt's echo and reply may still be
    // arriving, and the retry's echo (the same bytes) would otherwise resynchronise on them.
    if (attempt > 1)
      for (int k = 0; k < 16 && !port_.read(64, kRetryQuiet).empty(); ++k) {
      }
    const auto sent_at = std::chrono::steady_clock::now();
    port_.write(tx);
    const auto start = std::chrono::steady_clock::now();
    Bytes rx = port_.read(tx.size() + reply_len, timeout);
    // Stale bytes (a late reply to an earlier attempt) may precede the echo: resynchronise
    // on the echo, then read what is still missing.
    if (rx.size() >= tx.size() && !std::equal(tx.begin(), tx.end(), rx.begin())) {
      auto it = std::search(rx.begin(), rx.end(), tx.begin(), tx.end());
      if (it != rx.end()) {
        const auto skip = static_cast<std::size_t>(it - rx.begin());
        const auto left = timeout - std::chrono::duration_cast<std::chrono::microseconds>(
                                        std::chrono::steady_clock::now() - start);
        Bytes more = port_.read(skip, std::max(left, std::chrono::microseconds(1)));
        rx.insert(rx.end(), more.begin(), more.end());
        rx.erase(rx.begin(), rx.begin() + static_cast<std::ptrdiff_t>(skip));
      }
    }
    Fault fault = Fault::kNone;
    std::optional<int> value;
    if (rx.empty()) {
      fault = Fault::kTimeout;
      why = "no echo and no reply: is the USB-ICS adapter connected, powered and in ICS mode?";
    } else if (rx.size() < tx.size()) {
      fault =
          std::equal(rx.begin(), rx.end(), tx.begin()) ? Fault::kShortReply : Fault::kEchoMismatch;
      why = "only " + std::to_string(rx.size()) + " of the " + std::to_string(tx.size()) +
            " echo bytes came back [" + to_hex(rx) + "]";
    } else if (!std::equal(tx.begin(), tx.end(), rx.begin())) {
      fault = Fault::kEchoMismatch;
      why = "the adapter echoed [" +
            to_hex(Bytes(rx.begin(), rx.begin() + static_cast<std::ptrdiff_t>(tx.size()))) +
            "] for [" + to_hex(tx) + "] (line noise or another device on the bus)";
    } else if (rx.size() == tx.size()) {
      fault = Fault::kTimeout;
      why = "the servo did not answer (echo only) within " +
            std::to_string(timeout.count() / 1000) + " ms: wrong ID, baud rate, or no power?";
    } else if (rx.size() < tx.size() + reply_len) {
      fault = Fault::kShortReply;
      why = "reply cut short after " + std::to_string(rx.size() - tx.size()) + " of " +
            std::to_string(reply_len) + " bytes [" + to_hex(rx) + "]";
    } else {
      auto d = decode(Bytes(rx.begin() + static_cast<std::ptrdiff_t>(tx.size()), rx.end()));
      fault = d.fault;
      why = d.detail;
      value = d.value;
    }
    detail::record_attempt(result, logger_, port_.name(), Protocol::kIcs, op, targets, attempt, tx,
                           rx, fault, why, sent_at);
    if (fault == Fault::kNone) {
      if (carries == Carries::kPosition) result.position_counts = value;
      if (carries == Carries::kValue) result.value = value;
      return result;
    }
  }
  result.detail = who + ": " + std::string(to_string(result.fault)) + " after " +
                  std::to_string(result.attempts) + " attempt(s): " + why;
  return result;
}

BusResult IcsBus::ping(int id) {
  if (id < 0 || id > ics::kMaxId)
    return detail::refuse(logger_, port_.name(), Protocol::kIcs, BusOp::kPing, {{id, 0}},
                          Fault::kInvalidArgument,
                          "ICS servo ID " + std::to_string(id) + " is outside 0..31");
  auto r = transact(
      BusOp::kPing, {{id, 0}}, ics::encode_read(id, ics::Sub::kStretch), 3,
      [id](const Bytes& b) { return ics::decode_read_reply(b, id, ics::Sub::kStretch); },
      Carries::kValue);
  return r;
}

BusResult IcsBus::move(int id, int counts) {
  std::string why;
  if (Fault f = check_target(config_, id, counts, &why); f != Fault::kNone)
    return detail::refuse(logger_, port_.name(), Protocol::kIcs, BusOp::kMove, {{id, counts}}, f,
                          why);
  last_command_[id] = counts;
  const int baud = config_.baud;
  return transact(
      BusOp::kMove, {{id, counts}}, ics::encode_position(id, counts), 3,
      [id, baud](const Bytes& b) { return ics::decode_position_reply(b, id, baud); },
      Carries::kPosition);
}

std::vector<BusResult> IcsBus::move_many(std::span<const ServoTarget> targets) {
  std::vector<BusResult> out;
  for (const auto& t : targets) {
    std::string why;
    if (Fault f = check_target(config_, t.id, t.counts, &why); f != Fault::kNone) {
      // Refuse the whole set: a partial pose is not a safe pose.
      for (const auto& u : targets)
        out.push_back(detail::refuse(logger_, port_.name(), Protocol::kIcs, BusOp::kMove, {u}, f,
                                     why + " (whole move refused)"));
      return out;
    }
  }
  for (const auto& t : targets) out.push_back(move(t.id, t.counts));
  return out;
}

BusResult IcsBus::free(int id) {
  if (id < 0 || id > ics::kMaxId)
    return detail::refuse(logger_, port_.name(), Protocol::kIcs, BusOp::kFree, {{id, 0}},
                          Fault::kInvalidArgument,
                          "ICS servo ID " + std::to_string(id) + " is outside 0..31");
  last_command_[id] = ics::kFreeCounts;
  const int baud = config_.baud;
  return transact(
      BusOp::kFree, {{id, 0}}, ics::encode_free(id), 3,
      [id, baud](const Bytes& b) { return ics::decode_position_reply(b, id, baud); },
      Carries::kPosition);
}

BusResult IcsBus::read_position(int id) {
  if (id < 0 || id > ics::kMaxId)
    return detail::refuse(logger_, port_.name(), Protocol::kIcs, BusOp::kRead, {{id, 0}},
                          Fault::kInvalidArgument,
                          "ICS servo ID " + std::to_string(id) + " is outside 0..31");
  const auto last = last_command_.find(id);
  const bool last_was_free = last != last_command_.end() && last->second == ics::kFreeCounts;
  if (!no_position_read_.contains(id)) {
    // Read-only ICS 3.6 position read: changes nothing on the servo.
    auto r = transact(
        BusOp::kRead, {{id, 0}}, ics::encode_read(id, ics::Sub::kPosition), 4,
        [id](const Bytes& b) { return ics::decode_position_read_reply(b, id); },
        Carries::kPosition);
    if (r.fault != Fault::kTimeout) return r;
    // Echo only, every attempt: an ICS 3.5 servo (or a silent one). Not probed again.
    no_position_read_.insert(id);
    if (!last_was_free) {
      r.fault = Fault::kUnsupported;
      r.attempt_faults.back() = Fault::kUnsupported;
      r.detail += ". " + std::string(kNoReadOnlyRead);
      return r;
    }
  }
  if (last_was_free) {
    // Re-sending free changes nothing on a free servo (and only ever takes torque off).
    const int baud = config_.baud;
    return transact(
        BusOp::kRead, {{id, ics::kFreeCounts}}, ics::encode_free(id), 3,
        [id, baud](const Bytes& b) { return ics::decode_position_reply(b, id, baud); },
        Carries::kPosition);
  }
  return detail::refuse(
      logger_, port_.name(), Protocol::kIcs, BusOp::kRead, {{id, 0}}, Fault::kUnsupported,
      "ICS servo " + std::to_string(id) + " on " + port_.name() + ": " + kNoReadOnlyRead);
}

BusResult IcsBus::read_position_resending_move(int id) {
  auto r = read_position(id);
  if (r.fault != Fault::kUnsupported) return r;
  const auto last = last_command_.find(id);
  if (last == last_command_.end())
    return detail::refuse(logger_, port_.name(), Protocol::kIcs, BusOp::kRead, {{id, 0}},
                          Fault::kUnsupported,
                          "ICS servo " + std::to_string(id) + " on " + port_.name() +
                              ": no read-only position read and no move sent yet to re-send");
  const int counts = last->second;
  std::string why;
  if (Fault f = check_target(config_, id, counts, &why); f != Fault::kNone)
    return detail::refuse(logger_, port_.name(), Protocol::kIcs, BusOp::kRead, {{id, counts}}, f,
                          why);
  const int baud = config_.baud;
  return transact(
      BusOp::kRead, {{id, counts}}, ics::encode_position(id, counts), 3,
      [id, baud](const Bytes& b) { return ics::decode_position_reply(b, id, baud); },
      Carries::kPosition);
}

BusResult IcsBus::hold(int id) {
  auto r = read_position(id);
  if (r.fault == Fault::kUnsupported) {
    // ICS 3.5 servo under torque: capture with free, then command the captured position
    // (ICS35-SW p.13, KondoIcs PseudoCaptureAndHold). Never re-sends an old target.
    auto f = free(id);
    f.attempts += r.attempts;
    f.attempt_faults.insert(f.attempt_faults.begin(), r.attempt_faults.begin(),
                            r.attempt_faults.end());
    r = std::move(f);
  }
  if (!r.ok()) return r;
  const int at = *r.position_counts;
  std::string why;
  if (Fault f = check_target(config_, id, at, &why); f != Fault::kNone)
    return detail::refuse(logger_, port_.name(), Protocol::kIcs, BusOp::kHold, {{id, at}}, f,
                          "cannot hold servo " + std::to_string(id) + " where it is: " + why);
  auto h = move(id, at);
  h.attempts += r.attempts;
  h.attempt_faults.insert(h.attempt_faults.begin(), r.attempt_faults.begin(),
                          r.attempt_faults.end());
  return h;
}

BusResult IcsBus::set_speed(int id, int speed) {
  if (id < 0 || id > ics::kMaxId || speed < 1 || speed > 127)
    return detail::refuse(logger_, port_.name(), Protocol::kIcs, BusOp::kSetSpeed, {{id, speed}},
                          Fault::kInvalidArgument,
                          "ICS speed " + std::to_string(speed) + " for servo " +
                              std::to_string(id) + ": speed must be 1..127 and the ID 0..31");
  auto r = transact(
      BusOp::kSetSpeed, {{id, speed}}, ics::encode_write(id, ics::Sub::kSpeed, speed), 3,
      [id, speed](const Bytes& b) {
        return ics::decode_write_reply(b, id, ics::Sub::kSpeed, speed);
      },
      Carries::kValue);
  return r;
}

BusResult IcsBus::read_id() {
  return transact(BusOp::kReadId, {}, ics::encode_read_id(), 1, ics::decode_id_reply,
                  Carries::kValue);
}

BusResult IcsBus::write_id(int new_id) {
  if (new_id < 0 || new_id > ics::kMaxId)
    return detail::refuse(logger_, port_.name(), Protocol::kIcs, BusOp::kWriteId, {{new_id, 0}},
                          Fault::kInvalidArgument,
                          "ICS servo ID " + std::to_string(new_id) + " is outside 0..31");
  return transact(
      BusOp::kWriteId, {{new_id, 0}}, ics::encode_write_id(new_id), 1,
      [new_id](const Bytes& b) {
        auto d = ics::decode_id_reply(b);
        if (d.ok() && *d.value != new_id)
          return Decoded<int>::bad(Fault::kWrongId, "servo confirmed ID " +
                                                        std::to_string(*d.value) + ", expected " +
                                                        std::to_string(new_id));
        return d;
      },
      Carries::kValue);
}

BusResult IcsBus::read_parameter(int id, std::uint8_t sub) {
  if (id < 0 || id > ics::kMaxId || sub < 1 || sub > 4)
    return detail::refuse(logger_, port_.name(), Protocol::kIcs, BusOp::kRead, {{id, 0}},
                          Fault::kInvalidArgument,
                          "ICS parameter read: the ID must be 0..31 and the sub-command 1..4 "
                          "(stretch, speed, current, temperature)");
  const auto s = static_cast<ics::Sub>(sub);
  return transact(
      BusOp::kRead, {{id, 0}}, ics::encode_read(id, s), 3,
      [id, s](const Bytes& b) { return ics::decode_read_reply(b, id, s); }, Carries::kValue);
}

Decoded<std::array<std::uint8_t, 64>> IcsBus::read_eeprom(int id) {
  using D = Decoded<std::array<std::uint8_t, 64>>;
  if (id < 0 || id > ics::kMaxId)
    return D::bad(Fault::kInvalidArgument, "ICS servo ID must be 0..31");
  std::array<std::uint8_t, 64> image{};
  auto r = transact(
      BusOp::kRead, {{id, 0}}, ics::encode_read(id, ics::Sub::kEeprom), 66,
      [id, &image](const Bytes& b) {
        auto d = ics::decode_eeprom_reply(b, id);
        if (!d.ok()) return Decoded<int>::bad(d.fault, d.detail);
        auto parsed = ics::parse_eeprom(*d.value);
        if (!parsed.ok()) return Decoded<int>::bad(parsed.fault, parsed.detail);
        image = *d.value;
        return Decoded<int>::good(0);
      },
      Carries::kNothing);
  if (!r.ok()) return D::bad(r.fault, r.detail);
  return D::good(image);
}

std::vector<Bytes> IcsBus::plan(BusOp op, std::span<const ServoTarget> targets) const {
  std::vector<Bytes> frames;
  for (const auto& t : targets) {
    if (t.id < 0 || t.id > ics::kMaxId)
      throw std::invalid_argument("ICS servo ID " + std::to_string(t.id) + " is outside 0..31");
    switch (op) {
      case BusOp::kMove: {
        std::string why;
        if (check_target(config_, t.id, t.counts, &why) != Fault::kNone)
          throw std::invalid_argument(why);
        frames.push_back(ics::encode_position(t.id, t.counts));
        break;
      }
      case BusOp::kFree:
        frames.push_back(ics::encode_free(t.id));
        break;
      case BusOp::kPing:
        frames.push_back(ics::encode_read(t.id, ics::Sub::kStretch));
        break;
      case BusOp::kRead:
      case BusOp::kHold: {  // hold: the read comes first; what follows depends on the reply
        auto it = last_command_.find(t.id);
        const bool free_known = it != last_command_.end() && it->second == ics::kFreeCounts;
        if (no_position_read_.contains(t.id) && free_known)
          frames.push_back(ics::encode_free(t.id));
        else
          frames.push_back(ics::encode_read(t.id, ics::Sub::kPosition));
        break;
      }
      case BusOp::kSetSpeed:
        frames.push_back(ics::encode_write(t.id, ics::Sub::kSpeed, t.counts));
        break;
      case BusOp::kReadId:
        frames.push_back(ics::encode_read_id());
        break;
      case BusOp::kWriteId:
        frames.push_back(ics::encode_write_id(t.id));
        break;
    }
  }
  return frames;
}

}  // namespace mealassist::servo
