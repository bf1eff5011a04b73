// Helpers shared by IcsBus and Rcb4Bus (private).
#pragma once

#include <string>
#include <vector>

#include "mealassist/servo/servo_bus.hpp"

namespace mealassist::servo::detail {

inline std::string ids_text(const std::vector<ServoTarget>& targets) {
  std::string s;
  for (const auto& t : targets) {
    if (!s.empty()) s += ',';
    s += std::to_string(t.id);
  }
  return s;
}

/// A result for a command refused before sending, logged with attempt 0.
inline BusResult refuse(const CommandLogger& logger, const std::string& port, Protocol protocol,
                        BusOp op, std::vector<ServoTarget> targets, Fault fault, std::string why) {
  if (logger) {
    CommandRecord rec;
    rec.time = std::chrono::steady_clock::now();
    rec.port = port;
    rec.protocol = protocol;
    rec.op = op;
    rec.targets = std::move(targets);
    rec.fault = fault;
    rec.detail = why;
    logger(rec);
  }
  BusResult r;
  r.fault = fault;
  r.detail = std::move(why);
  return r;
}

}  // namespace mealassist::servo::detail
