// What the paper-experiment programs (exp_*.cpp, `gradnav experiment <name>`) share: composing a run's config from
// a base YAML and overrides (the config written beside the results is exactly what was trained), the budgets'
// common flags, results tables (Markdown + CSV), a one-line overall progress, and checkpoint arguments.
#pragma once

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "learn/train_config.h"

namespace gradnav::cli {

// A run's configuration: the YAML text (base with the overrides merged in) and its parse.
struct RunConfig {
  std::string text;
  learn::TrainConfig cfg;
};

// Deep-merges each override (a YAML mapping, e.g. "{cenet: {enabled: false}}") into the base file's YAML, in
// order, and parses the result with the base file's folder anchoring relative paths; unknown keys are rejected
// as in any config. Errors name `what` and the override.
RunConfig compose_config(const std::string& base_path, const std::vector<std::string>& overrides,
                         const std::string& what);

// The options every experiment program has. `budget` tiny | small | paper; `config` "" = the budget's base
// (experiments/configs/default.yaml for tiny/small, paper.yaml for paper); `out` "" = results/<name>/<budget>.
struct ExperimentArgs {
  std::string budget = "small";
  std::string config;
  std::string out;
  bool quiet = false;  // no per-epoch progress lines
};
void add_experiment_options(CLI::App* cmd, ExperimentArgs& args, const std::string& budget_help);
std::string base_config_path(const ExperimentArgs& args);  // throws gradnav::Error when the file is missing
std::string output_dir(const ExperimentArgs& args, const std::string& name);

// The overrides that make a budget `tiny` (seconds: the CI smoke test): 2 epochs of horizon 8 with 4 envs,
// 40-step episodes, 2 evaluation drones, networks of the default size.
extern const char* const kTinyOverrides;

// A results table: written as table.md (with a heading and notes around it) and table.csv.
struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::string markdown() const;
  std::string csv() const;  // cells with a comma, quote or newline are quoted
};

// "3/10", "4594.1 ± 1081.6", "%.1f" helpers ("--" for non-finite).
std::string fmt_fixed(double v, int decimals = 1);
std::string fmt_pm(double mean, double sd, int decimals = 1);

// A checkpoint argument "PATH[@SCENE]" (latent-pca, trajectories): the scene "" = the one it was trained on.
struct CheckpointArg {
  std::string path, scene;
};
CheckpointArg parse_checkpoint_arg(const std::string& arg);

// Trains the policy latent-pca / trajectories use when no --checkpoint is given: the base config on `scene`,
// `small_epochs` epochs for the small budget (tiny: kTinyOverrides; paper: the base's max_epochs) into `run_dir`.
// Returns its best checkpoint (final.pt when no episode finished).
std::string train_default_policy(const ExperimentArgs& args, const std::string& scene, int small_epochs,
                                 const std::string& run_dir, const std::string& what);

// Prints "[=====>    ] <done>/<total> <what> | elapsed | ETA" on its own line (overall progress of a program).
void print_overall(int done, int total, const std::string& what, double elapsed_s);

}  // namespace gradnav::cli
