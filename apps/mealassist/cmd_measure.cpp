#include <iostream>

#include "commands.hpp"

namespace mealassist::app {

int cmd_measure(const Argv&) {
  std::cerr << "mealassist measure: not built yet\n";
  return 1;
}

}  // namespace mealassist::app
