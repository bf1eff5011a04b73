#include <iostream>

#include "commands.hpp"

namespace mealassist::app {

int cmd_evaluate(const Argv&) {
  std::cerr << "mealassist evaluate: not built yet\n";
  return 1;
}

}  // namespace mealassist::app
