#include <iostream>

#include "commands.hpp"

namespace mealassist::app {

int cmd_detect(const Argv&) {
  std::cerr << "mealassist detect: not built yet\n";
  return 1;
}

}  // namespace mealassist::app
