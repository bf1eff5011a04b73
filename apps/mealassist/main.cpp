// mealassist: the meal-support robot's command. `mealassist help` lists the subcommands.
#include <cstring>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "mealassist/common/error.hpp"

namespace {

struct Command {
  const char* name;
  int (*run)(const mealassist::app::Argv&);
  const char* summary;
};

const Command kCommands[] = {
    {"run", mealassist::app::cmd_run,
     "run [--config FILE] [--scene SCRIPT | --left SRC --right SRC] [--servo PORT|sim] [--fast]: feed"},
    {"replay", mealassist::app::cmd_replay,
     "replay DIR [--report FILE] [--out DIR] [--no-video]: the feeding loop again on a recording"},
    {"detect", mealassist::app::cmd_detect,
     "detect IMAGE...|--sample [--out DIR] [--json] [--preset thesis|default]: face, nostrils, mouth"},
    {"evaluate", mealassist::app::cmd_evaluate,
     "evaluate --dataset DIR [--preset thesis|default] [--report DIR]: accuracy on labelled faces"},
    {"train", mealassist::app::cmd_train,
     "train --dataset DIR --negatives PATH --out FILE: the default preset's face alignment model"},
    {"calibrate", mealassist::app::cmd_calibrate,
     "calibrate --left GLOB --right GLOB --board 9x6 --square 25 -o calib.yaml: stereo calibration"},
    {"measure", mealassist::app::cmd_measure,
     "measure grid|pairs ...: the thesis's 3D accuracy experiment, or spacing on real pairs"},
    {"servo", mealassist::app::cmd_servo,
     "servo --port DEV|sim --protocol ics|rcb4 ping|move|home|free|read [--dry-run]: servo link"},
};

void usage(std::ostream& os) {
  os << "usage: mealassist COMMAND [ARGS...]\n\ncommands:\n";
  for (const auto& c : kCommands) os << "  " << c.summary << "\n";
  os << "\n`mealassist COMMAND --help` shows a command's options.\n";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || !std::strcmp(argv[1], "help") || !std::strcmp(argv[1], "--help") ||
      !std::strcmp(argv[1], "-h")) {
    usage(argc < 2 ? std::cerr : std::cout);
    return argc < 2 ? 2 : 0;
  }
  const std::string name = argv[1];
  const std::vector<std::string> args(argv + 2, argv + argc);
  for (const auto& c : kCommands) {
    if (name != c.name) continue;
    try {
      return c.run(args);
    } catch (const mealassist::UsageError& e) {
      std::cerr << "mealassist " << name << ": " << e.what() << "\n(see `mealassist " << name
                << " --help`)\n";
      return 2;
    } catch (const std::exception& e) {
      std::cerr << "mealassist " << name << ": " << e.what() << "\n";
      return 1;
    }
  }
  std::cerr << "mealassist: unknown command '" << name << "'\n";
  usage(std::cerr);
  return 2;
}
