// The programs under `gradnav experiment`, one per paper experiment, each in its own exp_*.cpp (or
// cli_experiment.cpp). register_experiment_commands (commands.h) adds them all to the `experiment` command.
#pragma once

#include <CLI/CLI.hpp>

namespace gradnav::cli {

void register_sim_timing(CLI::App& experiment);   // exp_sim_timing.cpp: the paper's simulation-time table
void register_ablation(CLI::App& experiment);     // exp_ablation.cpp: the ablation table
void register_curriculum(CLI::App& experiment);   // exp_curriculum.cpp: curriculum + generalization table
void register_latent_pca(CLI::App& experiment);   // exp_latent_pca.cpp: the CENet latent PCA figure
void register_trajectories(CLI::App& experiment); // exp_trajectories.cpp: the trajectory figures

}  // namespace gradnav::cli
