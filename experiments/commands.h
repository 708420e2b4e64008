// Subcommands of the `gradnav` program. Each command family lives in its own cli_*.cpp and registers itself
// here; main() calls them in order. A registered callback throws gradnav::Error for bad input, which main()
// prints as one line "gradnav: <message>" with exit status 2.
#pragma once

#include <CLI/CLI.hpp>

namespace gradnav::cli {

void register_scene_commands(CLI::App& app);   // scene make | info | validate
void register_render_commands(CLI::App& app);  // render
void register_plan_commands(CLI::App& app);    // plan
void register_learn_commands(CLI::App& app);   // train | eval
void register_experiment_commands(CLI::App& app);  // experiment algorithms | ablation | curriculum | ...

// The paper-experiment programs, one per exp_<name>.cpp, each adding `<name>` to the `experiment` command.
void register_exp_ablation(CLI::App& experiment);
void register_exp_curriculum(CLI::App& experiment);
void register_exp_latent_pca(CLI::App& experiment);
void register_exp_trajectories(CLI::App& experiment);

}  // namespace gradnav::cli
