#include <iostream>

#include "commands.hpp"

namespace mealassist::app {

int cmd_calibrate(const Argv&) {
  std::cerr << "mealassist calibrate: not built yet\n";
  return 1;
}

}  // namespace mealassist::app
