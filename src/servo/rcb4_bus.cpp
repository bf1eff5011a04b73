#include <algorithm>
#include <stdexcept>

#include "bus_common.hpp"
#include "mealassist/servo/rcb4.hpp"
#include "mealassist/servo/servo_bus.hpp"

namespace mealassist::servo {
namespace {

std::uint8_t cmd_byte(rcb4::Cmd c) { return static_cast<std::uint8_t>(c); }

Decoded<int> ack_of(const Bytes& reply, rcb4::Cmd c) {
  auto d = rcb4::decode_ack(reply, cmd_byte(c));
  if (!d.ok()) return Decoded<int>::bad(d.fault, d.detail);
  return Decoded<int>::good(0);
}

}  // namespace

Rcb4Bus::Rcb4Bus(SerialPort& port, BusConfig config)
    : ServoBus(std::move(config), Protocol::kRcb4), port_(port) {}

int Rcb4Bus::ics_no(int id) const { return rcb4::ics_number(id, config_.rcb4_sio); }

BusResult Rcb4Bus::transact(BusOp op, std::vector<ServoTarget> targets, const Bytes& tx,
                            const std::function<Decoded<int>(const Bytes&)>& decode,
                            Carries carries) {
  using clock = std::chrono::steady_clock;
  const std::string who =
      "RCB-4 on " + port_.name() +
      (targets.empty() ? std::string() : " (servo " + detail::ids_text(targets) + ")");
  BusResult result;
  std::string why;
  for (int attempt = 1; attempt <= config_.retries + 1; ++attempt) {
    port_.flush_input();
    const auto sent_at = std::chrono::steady_clock::now();
    port_.write(tx);
    const auto deadline = clock::now() + config_.reply_timeout;
    Bytes rx = port_.read(1, config_.reply_timeout);
    Fault fault = Fault::kNone;
    std::optional<int> value;
    if (rx.empty()) {
      fault = Fault::kTimeout;
      why = "the board did not answer within " +
            std::to_string(config_.reply_timeout.count() / 1000) +
            " ms: is it powered, on this port, at " + std::to_string(config_.baud) + " baud?";
    } else if (rx[0] < 3 || rx[0] > rcb4::kMaxPacket) {
      fault = Fault::kBadLength;
      why = "reply starts with size byte " + to_hex({rx[0]}) +
            ", not a packet (garbage on the line?)";
    } else {
      const auto left =
          std::max(std::chrono::duration_cast<std::chrono::microseconds>(deadline - clock::now()),
                   std::chrono::microseconds(1));
      Bytes rest = port_.read(rx[0] - 1u, left);
      rx.insert(rx.end(), rest.begin(), rest.end());
      if (rx.size() < rx[0]) {
        fault = Fault::kShortReply;
        why = "reply cut short after " + std::to_string(rx.size()) + " of " +
              std::to_string(rx[0]) + " bytes [" + to_hex(rx) + "]";
      } else {
        auto d = decode(rx);
        fault = d.fault;
        why = d.detail;
        value = d.value;
      }
    }
    detail::record_attempt(result, logger_, port_.name(), Protocol::kRcb4, op, targets, attempt, tx,
                           rx, fault, why, sent_at);
    if (fault == Fault::kNone) {
      if (carries == Carries::kPosition) result.position_counts = value;
      if (carries == Carries::kValue) result.value = value;
      return result;
    }
  }
  if (result.fault == Fault::kNak && !targets.empty()) {
    why += " (is servo ";
    why += detail::ids_text(targets);
    why += config_.rcb4_sio == 1 ? " connected to SIO1-4" : " connected to SIO5-8";
    why += " and powered?)";
  }
  result.detail = who + ": " + std::string(to_string(result.fault)) + " after " +
                  std::to_string(result.attempts) + " attempt(s): " + why;
  return result;
}

BusResult Rcb4Bus::read_position(int id) {
  if (id < 0 || id > rcb4::kMaxId)
    return detail::refuse(
        logger_, port_.name(), Protocol::kRcb4, BusOp::kRead, {{id, 0}}, Fault::kInvalidArgument,
        "RCB-4 servo ID " + std::to_string(id) + " is outside 0.." + std::to_string(rcb4::kMaxId));
  const Bytes tx =
      rcb4::encode_read_ram(rcb4::servo_ram_address(ics_no(id), rcb4::kOffsetCurrentPos), 2);
  return transact(BusOp::kRead, {{id, 0}}, tx, rcb4::decode_position_reply, Carries::kPosition);
}

BusResult Rcb4Bus::ping(int id) {
  if (id < 0 || id > rcb4::kMaxId)
    return detail::refuse(
        logger_, port_.name(), Protocol::kRcb4, BusOp::kPing, {{id, 0}}, Fault::kInvalidArgument,
        "RCB-4 servo ID " + std::to_string(id) + " is outside 0.." + std::to_string(rcb4::kMaxId));
  auto a = transact(
      BusOp::kPing, {}, rcb4::encode_ack_check(),
      [](const Bytes& b) { return ack_of(b, rcb4::Cmd::kAckCheck); }, Carries::kNothing);
  if (!a.ok()) return a;
  auto r = read_position(id);
  r.attempts += a.attempts;
  r.attempt_faults.insert(r.attempt_faults.begin(), a.attempt_faults.begin(),
                          a.attempt_faults.end());
  return r;
}

BusResult Rcb4Bus::move(int id, int counts) {
  std::string why;
  if (Fault f = check_target(config_, id, counts, &why); f != Fault::kNone)
    return detail::refuse(logger_, port_.name(), Protocol::kRcb4, BusOp::kMove, {{id, counts}}, f,
                          why);
  const Bytes tx = rcb4::encode_single_servo(ics_no(id), config_.rcb4_speed_frames, counts);
  auto r = transact(
      BusOp::kMove, {{id, counts}}, tx,
      [](const Bytes& b) { return ack_of(b, rcb4::Cmd::kSingleServo); }, Carries::kNothing);
  return r;
}

std::vector<BusResult> Rcb4Bus::move_many(std::span<const ServoTarget> targets) {
  std::vector<ServoTarget> all(targets.begin(), targets.end());
  if (all.empty()) return {};
  std::vector<rcb4::ServoValue> values;
  std::string why;
  Fault refused = Fault::kNone;
  for (const auto& t : all) {
    if (Fault f = check_target(config_, t.id, t.counts, &why); f != Fault::kNone) {
      refused = f;
      break;
    }
    values.push_back({ics_no(t.id), t.counts, 0});
  }
  if (refused == Fault::kNone) {
    std::vector<int> nos;
    for (const auto& v : values) nos.push_back(v.ics_no);
    std::sort(nos.begin(), nos.end());
    if (std::adjacent_find(nos.begin(), nos.end()) != nos.end()) {
      refused = Fault::kInvalidArgument;
      why = "a servo is named twice in one move";
    }
  }
  if (refused != Fault::kNone) {
    auto r = detail::refuse(logger_, port_.name(), Protocol::kRcb4, BusOp::kMove, all, refused,
                            why + " (whole move refused)");
    return std::vector<BusResult>(all.size(), r);
  }
  if (all.size() == 1) return {move(all[0].id, all[0].counts)};
  const Bytes tx = rcb4::encode_multi_servo(values, config_.rcb4_speed_frames);
  auto r = transact(
      BusOp::kMove, all, tx, [](const Bytes& b) { return ack_of(b, rcb4::Cmd::kMultiServo); },
      Carries::kNothing);
  return std::vector<BusResult>(all.size(), r);
}

BusResult Rcb4Bus::free(int id) {
  if (id < 0 || id > rcb4::kMaxId)
    return detail::refuse(
        logger_, port_.name(), Protocol::kRcb4, BusOp::kFree, {{id, 0}}, Fault::kInvalidArgument,
        "RCB-4 servo ID " + std::to_string(id) + " is outside 0.." + std::to_string(rcb4::kMaxId));
  auto r = transact(
      BusOp::kFree, {{id, 0}}, rcb4::encode_single_servo(ics_no(id), 1, rcb4::kFreeValue),
      [](const Bytes& b) { return ack_of(b, rcb4::Cmd::kSingleServo); }, Carries::kNothing);
  return r;
}

BusResult Rcb4Bus::hold(int id) {
  if (id < 0 || id > rcb4::kMaxId)
    return detail::refuse(
        logger_, port_.name(), Protocol::kRcb4, BusOp::kHold, {{id, 0}}, Fault::kInvalidArgument,
        "RCB-4 servo ID " + std::to_string(id) + " is outside 0.." + std::to_string(rcb4::kMaxId));
  // Hold where the servo is: refuse if that is outside the safe range (the servo stays as it was).
  auto at = read_position(id);
  if (!at.ok()) return at;
  std::string why;
  if (Fault f = check_target(config_, id, *at.position_counts, &why); f != Fault::kNone)
    return detail::refuse(logger_, port_.name(), Protocol::kRcb4, BusOp::kHold,
                          {{id, *at.position_counts}}, f,
                          "cannot hold servo " + std::to_string(id) + " where it is: " + why);
  auto r = transact(
      BusOp::kHold, {{id, 0}}, rcb4::encode_single_servo(ics_no(id), 1, rcb4::kHoldValue),
      [](const Bytes& b) { return ack_of(b, rcb4::Cmd::kSingleServo); }, Carries::kNothing);
  r.position_counts = at.position_counts;
  r.attempts += at.attempts;
  r.attempt_faults.insert(r.attempt_faults.begin(), at.attempt_faults.begin(),
                          at.attempt_faults.end());
  return r;
}

BusResult Rcb4Bus::set_speed(int id, int speed) {
  if (id < 0 || id > 17 || speed < 1 || speed > 127)
    return detail::refuse(logger_, port_.name(), Protocol::kRcb4, BusOp::kSetSpeed, {{id, speed}},
                          Fault::kInvalidArgument,
                          "RCB-4 speed " + std::to_string(speed) + " for servo " +
                              std::to_string(id) + ": speed must be 1..127 and the ID 0..17");
  auto r = transact(
      BusOp::kSetSpeed, {{id, speed}}, rcb4::encode_servo_param(2, {{ics_no(id), speed, 0}}),
      [](const Bytes& b) { return ack_of(b, rcb4::Cmd::kServoParam); }, Carries::kNothing);
  return r;
}

Decoded<std::string> Rcb4Bus::version() {
  std::string text;
  auto r = transact(
      BusOp::kPing, {}, rcb4::encode_version(),
      [&text](const Bytes& b) {
        auto d = rcb4::decode_version_reply(b);
        if (!d.ok()) return Decoded<int>::bad(d.fault, d.detail);
        text = *d.value;
        return Decoded<int>::good(0);
      },
      Carries::kNothing);
  if (!r.ok()) return Decoded<std::string>::bad(r.fault, r.detail);
  return Decoded<std::string>::good(text);
}

std::vector<Bytes> Rcb4Bus::plan(BusOp op, std::span<const ServoTarget> targets) const {
  for (const auto& t : targets)
    if (t.id < 0 || t.id > 17)
      throw std::invalid_argument("RCB-4 servo ID " + std::to_string(t.id) + " is outside 0.." +
                                  std::to_string(rcb4::kMaxId));
  std::vector<Bytes> frames;
  switch (op) {
    case BusOp::kMove: {
      std::vector<rcb4::ServoValue> values;
      for (const auto& t : targets) {
        std::string why;
        if (check_target(config_, t.id, t.counts, &why) != Fault::kNone)
          throw std::invalid_argument(why);
        values.push_back({ics_no(t.id), t.counts, 0});
      }
      if (values.size() == 1)
        frames.push_back(rcb4::encode_single_servo(values[0].ics_no, config_.rcb4_speed_frames,
                                                   values[0].value));
      else if (!values.empty())
        frames.push_back(rcb4::encode_multi_servo(values, config_.rcb4_speed_frames));
      break;
    }
    case BusOp::kFree:
      for (const auto& t : targets)
        frames.push_back(rcb4::encode_single_servo(ics_no(t.id), 1, rcb4::kFreeValue));
      break;
    case BusOp::kHold:
    case BusOp::kRead:
      for (const auto& t : targets)
        frames.push_back(rcb4::encode_read_ram(
            rcb4::servo_ram_address(ics_no(t.id), rcb4::kOffsetCurrentPos), 2));
      break;
    case BusOp::kPing:
      for (const auto& t : targets) {
        frames.push_back(rcb4::encode_ack_check());
        frames.push_back(rcb4::encode_read_ram(
            rcb4::servo_ram_address(ics_no(t.id), rcb4::kOffsetCurrentPos), 2));
      }
      break;
    case BusOp::kSetSpeed:
      for (const auto& t : targets)
        frames.push_back(rcb4::encode_servo_param(2, {{ics_no(t.id), t.counts, 0}}));
      break;
    case BusOp::kReadId:
    case BusOp::kWriteId:
      throw std::invalid_argument("the RCB-4 has no ID command");
  }
  return frames;
}

}  // namespace mealassist::servo
