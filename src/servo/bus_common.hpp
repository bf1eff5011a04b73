// Helpers shared by IcsBus and Rcb4Bus (private).
#pragma once

#include <chrono>
#include <string>
#include <utility>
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

/// Books one sent attempt into `result` (attempt count, per-attempt fault, outcome so far) and
/// passes it to the logger with its round trip measured from `sent_at`.
inline void record_attempt(BusResult& result, const CommandLogger& logger, const std::string& port,
                           Protocol protocol, BusOp op, const std::vector<ServoTarget>& targets,
                           int attempt, const Bytes& tx, const Bytes& rx, Fault fault,
                           const std::string& why, std::chrono::steady_clock::time_point sent_at) {
  result.attempts = attempt;
  result.attempt_faults.push_back(fault);
  result.fault = fault;
  if (!logger) return;
  CommandRecord rec;
  rec.time = std::chrono::steady_clock::now();
  rec.port = port;
  rec.protocol = protocol;
  rec.op = op;
  rec.targets = targets;
  rec.attempt = attempt;
  rec.tx = tx;
  rec.rx = rx;
  rec.fault = fault;
  rec.detail = why;
  rec.round_trip = std::chrono::duration_cast<std::chrono::microseconds>(rec.time - sent_at);
  logger(rec);
}

}  // namespace mealassist::servo::detail
