// mealassist: the meal-support robot's command. `mealassist help` lists the subcommands.
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "mealassist/common/error.hpp"
#include "version.hpp"

namespace {

using mealassist::app::Argv;

struct Command {
  const char* name;
  int (*run)(const Argv&);
  std::string summary;
};

const std::vector<Command>& commands() {
  static const std::vector<Command> kCommands = {
      {"run", mealassist::app::cmd_run,
       "run [--config FILE] [--scene SCRIPT | --left SRC --right SRC] [--servo PORT|sim] "
       "[--fast]: feed"},
      {"replay", mealassist::app::cmd_replay,
       "replay DIR [--report FILE] [--out DIR] [--no-video]: the feeding loop again on a "
       "recording"},
      {"detect", mealassist::app::cmd_detect,
       "detect IMAGE...|--sample [--out DIR] [--json] [--preset thesis|default]: face, "
       "nostrils, mouth"},
      {"evaluate", mealassist::app::cmd_evaluate,
       "evaluate --dataset DIR [--preset thesis|default] [--report DIR]: accuracy on labelled "
       "faces"},
      {"train", mealassist::app::cmd_train,
       "train --dataset DIR --negatives PATH --out FILE: the default preset's face alignment "
       "model"},
      {"calibrate", mealassist::app::cmd_calibrate,
       "calibrate --left GLOB --right GLOB --board 9x6 --square 25 -o calib.yaml: stereo "
       "calibration"},
      {"measure", mealassist::app::cmd_measure,
       "measure grid|pairs ...: the thesis's 3D accuracy experiment, or spacing on real pairs"},
      {"servo", mealassist::app::cmd_servo,
       "servo --port DEV|sim --protocol ics|rcb4 [--dry-run] ACTION: the servo link; ACTION is "
       "one of " +
           std::string(mealassist::app::kServoActions)},
  };
  return kCommands;
}

void usage(std::ostream& os) {
  os << "usage: mealassist COMMAND [ARGS...]\n"
        "       mealassist help [COMMAND] | --help | --version\n\ncommands:\n";
  for (const auto& c : commands()) os << "  " << c.summary << "\n";
  os << "\n`mealassist COMMAND --help` (or -h, or `mealassist help COMMAND`) shows a command's "
        "options.\n";
}

const Command* find(const std::string& name) {
  for (const auto& c : commands())
    if (name == c.name) return &c;
  return nullptr;
}

bool is_help(const std::string& a) { return a == "--help" || a == "-h"; }

void unknown(const std::string& name) {
  std::cerr << "mealassist: unknown command '" << name << "'\n";
  usage(std::cerr);
}

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::string> all(argv + 1, argv + argc);
  if (all.empty()) {
    usage(std::cerr);
    return 2;
  }
  const std::string& name = all[0];
  if (name == "--version") {
    std::cout << "mealassist " << mealassist::app::kVersionText << "\n";
    return 0;
  }
  if (is_help(name) || (name == "help" && all.size() == 1)) {
    usage(std::cout);
    return 0;
  }
  const bool help_of = name == "help";  // `mealassist help COMMAND`
  const std::string command_name = help_of ? all[1] : name;
  const Command* c = find(command_name);
  if (!c) {
    unknown(command_name);
    return 2;
  }
  Argv args(all.begin() + (help_of ? 2 : 1), all.end());
  // -h / --help anywhere among a command's arguments asks for its help: never read as a file
  // name or an option's value (`detect -h` does not look for an image called "-h").
  bool wants_help = help_of;
  for (const auto& a : args) wants_help = wants_help || is_help(a);
  if (wants_help) args = {"--help"};
  try {
    return c->run(args);
  } catch (const mealassist::UsageError& e) {
    std::cerr << "mealassist " << command_name << ": " << e.what() << "\n(see `mealassist "
              << command_name << " --help`)\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "mealassist " << command_name << ": " << e.what() << "\n";
    return 1;
  }
}
