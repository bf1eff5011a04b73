// The mealassist subcommands. Each takes the arguments after its name and returns the exit
// code: 0 success, 1 a failure the user should look at (message on stderr), 2 bad usage.
#pragma once

#include <string>
#include <vector>

namespace mealassist::app {

using Argv = std::vector<std::string>;

/// The actions of `mealassist servo`, as its help, its errors and `mealassist help` list them.
inline constexpr const char* kServoActions = "ping, move, home, free, hold, read, id, set-id";

int cmd_run(const Argv& args);        // cmd_run.cpp       (app: the feeding loop)
int cmd_replay(const Argv& args);     // cmd_replay.cpp    (app: the loop on a recording)
int cmd_detect(const Argv& args);     // cmd_detect.cpp    (vision)
int cmd_evaluate(const Argv& args);   // cmd_evaluate.cpp  (eval)
int cmd_calibrate(const Argv& args);  // cmd_calibrate.cpp (stereo)
int cmd_measure(const Argv& args);    // cmd_measure.cpp   (stereo)
int cmd_servo(const Argv& args);      // cmd_servo.cpp     (servo)
int cmd_train(const Argv& args);      // cmd_train.cpp     (eval: the default preset's alignment)

}  // namespace mealassist::app
