#include <iostream>

#include "commands.hpp"

namespace mealassist::app {

int cmd_servo(const Argv&) {
  std::cerr << "mealassist servo: not built yet\n";
  return 1;
}

}  // namespace mealassist::app
