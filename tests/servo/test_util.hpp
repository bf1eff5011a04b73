// Helpers for the servo tests.
#pragma once

#include <stdexcept>
#include <string>

#include "mealassist/servo/protocol.hpp"

namespace mealassist::servo::test {

/// "81 3A 4C" -> bytes; a typo in a test vector throws.
inline Bytes H(const std::string& hex) {
  auto b = from_hex(hex);
  if (!b) throw std::invalid_argument("bad hex in test: " + hex);
  return *b;
}

}  // namespace mealassist::servo::test
