// The training loop every trainer runs under (learn/trainer.h): the progress line, the metrics CSV, checkpoints,
// validation with the evaluation protocol (learn/evaluate.h) and model selection; `gradnav train`, the experiment
// programs and the tests call it.
//
// Run folder of a training (train_run): config.yaml, metrics.csv (kMetricsCsvHeader, one row per epoch),
// checkpoints/{init,best,last,final,epoch_<N>}.pt, policy.pt (TorchScript, task nav); with validation on,
// validation.csv, checkpoints/best_val.pt and policy_best_val.pt.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "learn/trainer.h"

namespace gradnav::learn {

// "3m07s", "1h02m"; "--" when unknown (progress lines).
std::string fmt_duration(double seconds);

extern const char* const kMetricsCsvHeader;
// One metrics.csv row (no newline), the columns of kMetricsCsvHeader.
std::string metrics_csv_row(const EpochStats& s);
// A metrics.csv row as train_run and the experiment programs read it back (the columns of kMetricsCsvHeader they
// use; NaN where the file says nan).
struct MetricsRow {
  int epoch = 0, episodes = 0;
  double mean_return = 0, success_rate = 0, mean_step_reward = 0, seconds = 0;
};
// Every row of a metrics CSV; throws gradnav::Error naming the file when it cannot be read or a row is short.
std::vector<MetricsRow> read_metrics_csv(const std::string& path);

struct TrainOptions {
  std::string resume;            // checkpoint to continue from ("" = a fresh run)
  std::string label;             // shown before the progress bar ("[3/10] w/o CENet, long_traj_mid")
  bool quiet = false;            // no progress output at all
  bool save_best = true;         // checkpoints/best.pt whenever the 100-episode mean return improves
  bool save_every_epoch = true;  // checkpoints/last.pt every epoch, epoch_<N>.pt every save_interval
  bool export_policy = true;     // <out>/policy.pt at the end (task nav)
  // train_run in a folder that already holds a run: of the same config text, a finished run (summary.yaml) is
  // not trained again (its summary is read back), an unfinished one resumes from checkpoints/last.pt, so a
  // killed experiment rerun with the same command ends with the same results; a run of another config is
  // refused (gradnav::Error naming the folder and the first differing line). Ignored when `resume` is set.
  bool continue_run = false;
  // The trainer of the run, built on the run's env (null: SHAC, learn/shac.h); `gradnav experiment algorithms`
  // passes BPTT's and PPO's.
  std::function<std::unique_ptr<Trainer>(const TrainConfig&, TrainEnv&)> make_trainer;
  // A data-parallel run (learn/distributed.h): this process's group; null = a single process. Every rank runs
  // train_run with the same arguments; rank 0 alone writes the run folder and shows progress.
  std::shared_ptr<dist::Group> group;
};

struct TrainSummary {
  int epochs_run = 0;              // in this call
  double best_mean_return = 0.0;   // highest 100-episode mean training return seen (the paper's "training reward");
                                   // NaN when no episode finished
  double final_mean_return = 0.0;  // at the last epoch (NaN when no episode finished)
  double final_success_rate = 0.0;
  double seconds = 0.0;            // wall time of the epochs, their checkpoints included
  StageSeconds stages;      // summed over the epochs
  double checkpoint_seconds = 0.0;  // writing checkpoints (in `seconds`)
  std::string best_checkpoint;     // "" when none was written
  // Validation (TrainConfig validation.interval > 0): checkpoints/best_val.pt, the policy with the most successes
  // on the validation starts (then the higher mean return), "" when none; its epoch and result.
  std::string best_val_checkpoint;
  int best_val_epoch = -1, best_val_successes = 0, best_val_drones = 0;
  double validation_seconds = 0.0;  // wall time of the validations (not in `seconds`)
  std::string final_checkpoint;
  std::string metrics_csv;
  // train_run: the training seconds of every epoch in metrics.csv (earlier, interrupted calls included).
  double total_seconds = 0.0;
};

// Where the training time went (a Markdown table: stage, seconds, share of training + validation).
std::string stage_breakdown(const TrainSummary& summary);

// Runs epochs until trainer.epoch() == until_epoch (collective in a data-parallel run: every rank calls it, with the
// trainer's group set; only rank 0 writes files and progress): appends a row per epoch to <out_dir>/metrics.csv (which must
// exist with its header), saves checkpoints under <out_dir>/checkpoints as the options say, shows the progress
// line (a bar on a terminal, a line every 10 epochs otherwise). best.pt is written when the trainer's
// 100-episode mean return beats what it was at the start of this call; with validation on (TrainConfig
// validation.interval), best_val.pt whenever the validation result beats the best in validation.csv (a resumed
// run keeps the rows up to its epoch). Writes no final.pt (train_run does).
TrainSummary train_epochs(Trainer& trainer, int until_epoch, const std::string& out_dir,
                          const TrainOptions& options);

// Everything `gradnav train` does: <out_dir>/config.yaml (= config_text), metrics.csv, checkpoints
// (init.pt at epoch 0, ..., final.pt), policy.pt; cfg.max_epochs epochs in all (a resumed run continues); last,
// summary.yaml (the returned summary; the run is finished when it exists).
TrainSummary train_run(const TrainConfig& cfg, const std::string& config_text, const std::string& out_dir,
                       const TrainOptions& options);

}  // namespace gradnav::learn
