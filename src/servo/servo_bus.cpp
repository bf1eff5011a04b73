#include "mealassist/servo/servo_bus.hpp"

#include <algorithm>
#include <cstdio>
#include <set>
#include <stdexcept>

#include "mealassist/common/error.hpp"
#include "mealassist/servo/ics.hpp"
#include "mealassist/servo/rcb4.hpp"

namespace mealassist::servo {

std::string_view to_string(BusOp op) {
  switch (op) {
    case BusOp::kPing:
      return "ping";
    case BusOp::kMove:
      return "move";
    case BusOp::kFree:
      return "free";
    case BusOp::kHold:
      return "hold";
    case BusOp::kRead:
      return "read";
    case BusOp::kSetSpeed:
      return "set-speed";
    case BusOp::kReadId:
      return "read-id";
    case BusOp::kWriteId:
      return "write-id";
  }
  return "?";
}

std::string describe(const CommandRecord& r) {
  std::string s =
      std::string(to_string(r.protocol)) + " " + r.port + " " + std::string(to_string(r.op));
  for (std::size_t i = 0; i < r.targets.size(); ++i) {
    s += i ? "," : " ";
    s += std::to_string(r.targets[i].id);
    if (r.op == BusOp::kMove || r.op == BusOp::kSetSpeed) {
      s += '=';
      s += std::to_string(r.targets[i].counts);
    }
  }
  if (r.attempt == 0) return s + " refused: " + r.detail;
  // Appended piece by piece: GCC 12 warns falsely (-Wrestrict) on long operator+ chains.
  s += " #";
  s += std::to_string(r.attempt);
  s += " tx [";
  s += to_hex(r.tx);
  s += "] rx [";
  s += to_hex(r.rx);
  s += "] ";
  s += to_string(r.fault);
  char rt[32];
  std::snprintf(rt, sizeof rt, " in %.2f ms", static_cast<double>(r.round_trip.count()) / 1000.0);
  s += rt;
  if (r.fault != Fault::kNone && !r.detail.empty()) s += ": " + r.detail;
  return s;
}

namespace {

// Who offers the rates of supported_bauds(protocol), for a message.
std::string_view baud_owner(Protocol protocol) {
  switch (protocol) {
    case Protocol::kIcs:
      return "ICS 3.5 servos offer";
    case Protocol::kRcb4:
      return "the RCB-4HV's COM port offers";
  }
  return "the link offers";
}

}  // namespace

std::span<const int> supported_bauds(Protocol protocol) {
  switch (protocol) {
    case Protocol::kIcs:
      return ics::kBaudRates;
    case Protocol::kRcb4:
      return rcb4::kBaudRates;
  }
  return {};
}

bool is_supported_baud(Protocol protocol, int baud) {
  switch (protocol) {
    case Protocol::kIcs:
      return ics::is_supported_baud(baud);
    case Protocol::kRcb4:
      return rcb4::is_supported_baud(baud);
  }
  return false;
}

std::string supported_bauds_text(Protocol protocol) {
  const auto rates = supported_bauds(protocol);
  std::string s;
  for (std::size_t i = 0; i < rates.size(); ++i) {
    if (i > 0) s += i + 1 == rates.size() ? " or " : ", ";
    s += std::to_string(rates[i]);
  }
  return s;
}

int max_servo_id(Protocol protocol) {
  switch (protocol) {
    case Protocol::kIcs:
      return ics::kMaxId;
    case Protocol::kRcb4:
      return rcb4::kMaxId;
  }
  return -1;
}

void BusConfig::validate() const {
  if (!is_supported_baud(protocol, baud))
    throw ConfigError("servo baud rate " + std::to_string(baud) + " is not one " +
                      std::string(baud_owner(protocol)) + " (" + supported_bauds_text(protocol) +
                      ")");
  if (safe.min_counts < ics::kMinCounts || safe.max_counts > ics::kMaxCounts ||
      safe.min_counts >= safe.max_counts)
    throw ConfigError("servo safe range " + std::to_string(safe.min_counts) + ".." +
                      std::to_string(safe.max_counts) + " must be an interval inside 3500..11500");
  if (reply_timeout.count() <= 0 || reply_timeout > std::chrono::seconds(10))
    throw ConfigError("servo reply timeout must be between 0 and 10 s");
  if (retries < 0 || retries > 10) throw ConfigError("servo retries must be 0..10");
  if (rcb4_sio != 1 && rcb4_sio != 2) throw ConfigError("RCB-4 SIO line must be 1 or 2");
  if (rcb4_speed_frames < 1 || rcb4_speed_frames > 255)
    throw ConfigError("RCB-4 speed must be 1..255 frames");
  const int max_id = max_servo_id(protocol);
  std::set<int> seen;
  for (int id : ids) {
    if (id < 0 || id > max_id)
      throw ConfigError("servo ID " + std::to_string(id) + " is outside 0.." +
                        std::to_string(max_id) + " for " + std::string(to_string(protocol)));
    if (!seen.insert(id).second)
      throw ConfigError("servo ID " + std::to_string(id) + " listed twice");
  }
}

ServoBus::ServoBus(BusConfig config, Protocol protocol) : config_(std::move(config)) {
  config_.protocol = protocol;
  config_.validate();
}

Fault check_target(const BusConfig& config, int id, int counts, std::string* why) {
  const int max_id = max_servo_id(config.protocol);
  if (id < 0 || id > max_id) {
    if (why) *why = "servo ID " + std::to_string(id) + " is outside 0.." + std::to_string(max_id);
    return Fault::kInvalidArgument;
  }
  if (!config.safe.contains(counts)) {
    if (why)
      *why = "target " + std::to_string(counts) + " counts for servo " + std::to_string(id) +
             " is outside the safe range " + std::to_string(config.safe.min_counts) + ".." +
             std::to_string(config.safe.max_counts) + "; refused, nothing sent";
    return Fault::kOutOfSafeRange;
  }
  return Fault::kNone;
}

std::unique_ptr<ServoBus> make_bus(SerialPort& port, const BusConfig& config) {
  // Every protocol has its case and none a default: a new Protocol fails to compile
  // (-Werror=switch) until it gets a bus here.
  switch (config.protocol) {
    case Protocol::kIcs:
      return std::make_unique<IcsBus>(port, config);
    case Protocol::kRcb4:
      return std::make_unique<Rcb4Bus>(port, config);
  }
  throw ConfigError("servo protocol " + std::to_string(static_cast<int>(config.protocol)) +
                    " has no bus");
}

const BusResult& require(const BusResult& result) {
  if (!result.ok()) throw DeviceError(result.detail);
  return result;
}

}  // namespace mealassist::servo
