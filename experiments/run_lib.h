// The training and evaluation steps that `gradnav train` / `gradnav eval` (cli_learn.cpp) and the paper-experiment
// programs (exp_*.cpp) share - one copy of each: the training loop with its progress line, metrics CSV and
// checkpoints; the paper's evaluation protocol (Sec. IV-B: eval.num_envs drones from random starts and dynamics,
// deterministic policy, one episode each, success k/n); the evaluation report (eval.md, eval.csv) and figures
// (top view coloured by speed, first-person strip, reward curve).
//
// Run folder of a training (train_run): config.yaml, metrics.csv (kMetricsCsvHeader, one row per epoch),
// checkpoints/{init,best,last,final,epoch_<N>}.pt, policy.pt (TorchScript, task nav); with validation on,
// validation.csv and checkpoints/best_val.pt.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "learn/shac.h"
#include "learn/train_config.h"
#include "learn/train_env.h"
#include "sim/nav_env.h"

namespace gradnav::cli {

// ------------------------------------------------------------------------------------------------ training

extern const char* const kMetricsCsvHeader;
// One metrics.csv row (no newline), the columns of kMetricsCsvHeader.
std::string metrics_csv_row(const learn::EpochStats& s);

struct TrainOptions {
  std::string resume;            // checkpoint to continue from ("" = a fresh run)
  std::string label;             // shown before the progress bar ("[3/10] w/o CENet, long_traj_mid")
  bool quiet = false;            // no progress output at all
  bool save_best = true;         // checkpoints/best.pt whenever the 100-episode mean return improves
  bool save_every_epoch = true;  // checkpoints/last.pt every epoch, epoch_<N>.pt every save_interval
  bool export_policy = true;     // <out>/policy.pt at the end (task nav)
};

struct TrainSummary {
  int epochs_run = 0;              // in this call
  double best_mean_return = 0.0;   // highest 100-episode mean training return seen (the paper's "training reward");
                                   // NaN when no episode finished
  double final_mean_return = 0.0;  // at the last epoch (NaN when no episode finished)
  double final_success_rate = 0.0;
  double seconds = 0.0;            // wall time of the epochs, their checkpoints included
  learn::StageSeconds stages;      // summed over the epochs
  double checkpoint_seconds = 0.0;  // writing checkpoints (in `seconds`)
  std::string best_checkpoint;     // "" when none was written
  // Validation (TrainConfig validation.interval > 0): checkpoints/best_val.pt, the policy with the most successes
  // on the validation starts (then the higher mean return), "" when none; its epoch and result.
  std::string best_val_checkpoint;
  int best_val_epoch = -1, best_val_successes = 0, best_val_drones = 0;
  double validation_seconds = 0.0;  // wall time of the validations (not in `seconds`)
  std::string final_checkpoint;
  std::string metrics_csv;
};

// Where the training time went (a Markdown table: stage, seconds, share of training + validation).
std::string stage_breakdown(const TrainSummary& summary);

// Runs epochs until trainer.epoch() == until_epoch: appends a row per epoch to <out_dir>/metrics.csv (which must
// exist with its header), saves checkpoints under <out_dir>/checkpoints as the options say, shows the progress
// line (a bar on a terminal, a line every 10 epochs otherwise). best.pt is written when the trainer's
// 100-episode mean return beats what it was at the start of this call; with validation on (TrainConfig
// validation.interval), best_val.pt whenever the validation result beats the best in validation.csv (a resumed
// run keeps the rows up to its epoch). Writes no final.pt (train_run does).
TrainSummary train_epochs(learn::ShacTrainer& trainer, int until_epoch, const std::string& out_dir,
                          const TrainOptions& options);

// Everything `gradnav train` does: <out_dir>/config.yaml (= config_text), metrics.csv, checkpoints
// (init.pt at epoch 0, ..., final.pt), policy.pt; cfg.max_epochs epochs in all (a resumed run continues).
TrainSummary train_run(const learn::TrainConfig& cfg, const std::string& config_text, const std::string& out_dir,
                       const TrainOptions& options);

// ------------------------------------------------------------------------------------------------ evaluation

struct EvalOptions {
  std::string scene;          // "" = the config's env.scene
  int num_envs = 0;           // 0 = eval.num_envs (10)
  int64_t seed = -1;          // -1 = eval.seed (starts and dynamics; not the training seed)
  int episode_length = 0;     // 0 = the config's env.episode_length
  bool frames = true;         // keep first-person frames of drone 0 (every 4th step, while it flies)
  bool latent = false;        // record the CENet mean z_t of every drone at every step (DroneTrace::z)
};

struct DroneTrace {
  std::vector<Eigen::Vector3f> p_W;        // at the start and after every step of its episode
  std::vector<float> speed;                // |v_W| (m/s) at each p_W (0 at the start)
  std::vector<std::vector<float>> z;       // EvalOptions::latent: z_t [latent] seen at p_W[t], t < steps
  std::vector<double> closest_approach;    // per reward waypoint (NavEnv::waypoints()): min |p_W - w| (m)
  sim::EpisodeSummary summary;
  bool done = false;
};

struct EvalResult {
  std::string scene;        // the scene's name
  std::uint64_t seed = 0;
  int n = 0, k = 0;         // drones, successes
  double reward_mean = 0.0, reward_std = 0.0;  // episode returns (population std)
  std::vector<DroneTrace> traces;
  std::vector<cv::Mat> frames;  // BGR first-person frames of drone 0
};

// The navigation env of the evaluation protocol for `cfg` (eval.num_envs, eval.seed and the options' overrides).
sim::NavEnvConfig eval_env_config(const learn::TrainConfig& cfg, const EvalOptions& options);

// Flies the trainer's deterministic policy (with its low-pass filter) for one episode per drone of `env`, which
// may be any navigation scene with the trainer's observation sizes. The env is reset first.
EvalResult evaluate(learn::ShacTrainer& trainer, sim::NavEnv& env, const EvalOptions& options);

// A policy loaded from a checkpoint for evaluation: the config stored in it (or `config_path`), an eval env of
// that config and the options, and the trainer holding the weights.
struct LoadedPolicy {
  learn::TrainConfig cfg;
  std::unique_ptr<learn::NavEnvAdapter> env;
  std::unique_ptr<learn::ShacTrainer> trainer;
  sim::NavEnv& nav() { return *env->nav(); }
};
// Throws gradnav::Error for a missing or foreign checkpoint or a non-nav config.
LoadedPolicy load_policy(const std::string& checkpoint, const std::string& config_path, const EvalOptions& options);

// eval.md (success k/n, reward mean ± std, one row per drone: end reason, waypoints, clearance, closest approach
// to each waypoint), eval.csv and trajectories.csv (env, step, x, y, z, speed: every drone's path); with
// `figures` also top_view.png, first_person.png and, when metrics_csv exists, reward_curve.png. `what` names the policy in the title (e.g. the checkpoint path).
void write_eval_report(const std::string& out_dir, const EvalResult& result, const sim::NavEnv& env,
                       const std::string& what, const std::string& metrics_csv, bool figures);
// One line: "success 3/10, reward 4594.1 ± 1081.6".
std::string eval_summary_line(const EvalResult& result);

// ------------------------------------------------------------------------------------------------ figures

// Top view of a scene: obstacle points between knee and head height, the reference trajectory, waypoint circles
// of the success radius, each drone's path coloured by speed (JET, 0 .. the fastest), ● success / ✕ failure at
// its end, a colour bar. `title` "" = "<scene>: top view, speed-coloured, success k/n".
void top_view(const std::string& path, const sim::NavEnv& env, const std::vector<DroneTrace>& traces,
              const std::string& title = "");
cv::Mat top_view_image(const sim::NavEnv& env, const std::vector<DroneTrace>& traces, const std::string& title = "");
// Up to 8 frames of a first-person sequence, upscaled x4, 4 per row.
void frame_strip(const std::string& path, const std::vector<cv::Mat>& frames);
// Mean return and success rate per epoch from a metrics CSV (nothing written when it has < 2 rows).
void reward_curve(const std::string& metrics_csv, const std::string& path);
// Mean training return per epoch of several runs on one plot (label, metrics CSV), with a legend; runs without
// rows are left out; nothing is written when none has 2 rows.
void reward_curves(const std::string& path, const std::string& title,
                   const std::vector<std::pair<std::string, std::string>>& label_csv);
// Images stacked vertically (left-aligned on white, widths may differ), each resized by `scale`; writes nothing
// for none.
void write_stacked(const std::string& path, const std::vector<cv::Mat>& images, double scale = 1.0);

}  // namespace gradnav::cli
