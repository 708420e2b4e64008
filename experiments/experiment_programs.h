// The programs under `gradnav experiment`, one per paper experiment, each in its own exp_*.cpp (or
// cli_experiment.cpp). register_experiment_commands (commands.h) adds them all to the `experiment` command.
#pragma once

#include <CLI/CLI.hpp>

namespace gradnav::cli {

void register_sim_timing(CLI::App& experiment);  // exp_sim_timing.cpp: the paper's simulation-time table

}  // namespace gradnav::cli
