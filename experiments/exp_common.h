// What the paper-experiment programs (exp_*.cpp, `gradnav experiment <name>`) share: composing a run's config from
// a base YAML and overrides (the config written beside the results is exactly what was trained), the budgets'
// common flags, results tables (Markdown + CSV), a one-line overall progress, and checkpoint arguments.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "learn/train_config.h"
#include "learn/train_loop.h"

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
// The same merge over a YAML text (base_path names it in errors); the merged text, unparsed (a PPO config's
// `ppo:` section is PpoConfig's to read).
std::string compose_text(const std::string& base_text, const std::string& base_path,
                         const std::vector<std::string>& overrides, const std::string& what);

// The options every experiment program has. `budget` tiny | small | paper; `config` "" = the budget's base
// (experiments/configs/default.yaml for tiny/small, paper.yaml for paper); `out` "" = results/<name>/<budget>.
struct ExperimentArgs {
  std::string budget = "small";
  std::string config;
  std::string out;
  bool quiet = false;  // no per-epoch progress lines
  std::string name;        // the program's name (add_experiment)
  double started_s = 0;    // steady-clock seconds when its command line was parsed (add_experiment)
  double elapsed_s() const;  // since started_s: the program's total time
  // Sweeps over several jobs (docs/distributed.md, scripts/slurm/experiment.sbatch): `--shard I/N` trains the
  // trainings numbered I, I + N, I + 2N, ... (0-based, in the program's order) and writes no table; `--collect`
  // trains nothing and builds the tables from the run folders the shards finished. Neither: the whole sweep.
  int shard_index = 0, shard_count = 1;
  bool collect = false;
};
void add_experiment_options(CLI::App* cmd, ExperimentArgs& args, const std::string& budget_help);
void add_shard_options(CLI::App* cmd, ExperimentArgs& args);  // --shard I/N and --collect alone
// A program's name (`gradnav experiment <name>`), its one-line description and the help of its --budget.
struct ExperimentInfo {
  std::string name, description, budget_help;
};
// `parent <name>` with the options above; sets args.name and starts its clock when the command line is parsed.
CLI::App* add_experiment(CLI::App& parent, ExperimentArgs& args, const ExperimentInfo& info);
std::string base_config_path(const ExperimentArgs& args);  // throws gradnav::Error when the file is missing
// Whether training number `index` is this job's to train (never under --collect).
bool in_shard(const ExperimentArgs& args, std::size_t index);
bool shard_only(const ExperimentArgs& args);  // --shard I/N with N > 1: train this share, then stop (no table)
// train_run of training `index` (continue_run: a finished run is read back, an interrupted one resumes) when it is
// this job's; under --collect the summary of its finished run folder (gradnav::Error naming the folder when it
// has no summary.yaml). Returns false when the caller has nothing to
// evaluate: another shard's training, or this shard's (it evaluates nothing: --collect does).
bool train_or_collect(const ExperimentArgs& args, std::size_t index, const learn::TrainConfig& cfg,
                      const std::string& text, const std::string& run, const learn::TrainOptions& options,
                      learn::TrainSummary* summary);
std::string output_dir(const ExperimentArgs& args, const std::string& name);
std::string output_dir(const ExperimentArgs& args);  // of args.name

// A row of a program's table of runs: the key --only names, its label in tables and figures, and the config
// overrides (a YAML mapping) that make the run.
struct ConfigVariant {
  const char* key;
  const char* label;
  const char* overrides;
};

// `--only`: "Comma-separated subset of <keys>" (keys as the help lists them).
void add_only_option(CLI::App* cmd, std::string& only, const std::string& keys);
bool in_list(const std::string& list, const std::string& key);  // `list` (comma-separated) names `key`
[[noreturn]] void fail_only(const std::string& only, const std::string& keys);  // "--only '..': expected .."
// The rows of `table` that `only` names ("" = all), in table order; fail_only when it names none.
template <class Row, std::size_t N>
std::vector<const Row*> select_only(const std::string& only, const Row (&table)[N], const std::string& keys) {
  std::vector<const Row*> rows;
  for (const Row& r : table)
    if (only.empty() || in_list(only, r.key)) rows.push_back(&r);
  if (rows.empty()) fail_only(only, keys);
  return rows;
}

// "a, b,,c" -> {a, b, c}: comma-separated names, spaces dropped, empty items skipped.
std::vector<std::string> split_list(const std::string& s);
// "1000,2000,3000" -> the seeds; throws gradnav::Error naming `option` for an item that is not a whole number in
// [0, 2^31 - 1] or a seed listed twice.
std::vector<std::uint64_t> parse_seeds(const std::string& option, const std::string& list);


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
std::vector<CheckpointArg> parse_checkpoint_args(const std::vector<std::string>& args);  // each, in order

// Trains the policy latent-pca / trajectories use when no --checkpoint is given: the base config on `scene`,
// `small_epochs` epochs for the small budget (tiny: kTinyOverrides; paper: the base's max_epochs) into `run_dir`.
// Returns its best checkpoint (final.pt when no episode finished).
// It is training number `index` of the program (--shard); "" when it is another shard's or this shard's.
std::string train_default_policy(const ExperimentArgs& args, const std::string& scene, int small_epochs,
                                 const std::string& run_dir, const std::string& what, std::size_t index = 0);

double steady_seconds();  // a steady clock in seconds: differences of two readings are durations

// The results page of a program that compares with the paper: `intro`, `results`, "\n<paper_heading>:\n\n" and
// the paper's table, then "\n<notes>".
std::string paper_comparison(const std::string& intro, const Table& results, const std::string& paper_heading,
                             const Table& paper, const std::string& notes);

// A program that studies trained policies (latent-pca, trajectories): its name and texts, and the option
// `scene_flag` ("--scene" or "--scenes", default `scene`) saying where to train when no --checkpoint is given.
struct PolicyStudy {
  ExperimentInfo info;
  std::string checkpoint_help, scene_flag, scene, scene_help, drones_help;
};
struct PolicyArgs {
  ExperimentArgs common;
  std::vector<std::string> checkpoints;  // --checkpoint PATH[@SCENE], repeatable
  std::string scene;                     // the scene option's value
  int drones = 0;                        // --drones; 0 = the program's default
};
// `parent <name>` with the experiment options, then --checkpoint, the scene option and --drones; its callback
// creates the results folder and calls `run` with it and the --checkpoint arguments parsed.
using PolicyRun = std::function<void(const PolicyArgs&, const std::string& out, std::vector<CheckpointArg> cks)>;
void add_policy_study(CLI::App& parent, const PolicyStudy& study, PolicyRun run);

// Prints "[=====>    ] <done>/<total> <what> | elapsed | ETA" on its own line (overall progress of a program).
void print_overall(int done, int total, const std::string& what, double elapsed_s);

// Writes the program's results, <out>/table.md (`md`) and table.csv (`csv`), then prints `shown` and
// "wrote <out>/{table.md,table.csv,<others>}".
void write_results(const std::string& out, const std::string& md, const Table& csv, const std::string& shown,
                   const std::string& others);

}  // namespace gradnav::cli
