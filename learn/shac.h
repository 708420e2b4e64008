// GRaD-Nav training (paper Sec. II-A.2, III-B/C; reference §11): SHAC-style short-horizon differentiable RL.
// Each epoch:
//   1. rollout of `horizon` steps from the previous epoch's end states (the graph is cut at the start); per step
//      e_t = visual(rgb_t) (frozen, no grad), z_t ~ CENet(H_t) (H_t = the last `history` [o, e], newest last, no
//      grad), a_t = tanh(mu + sigma eps) of the actor on normalized [o_t, z_t, e_t], low-pass filtered, env.step.
//   2. actor loss (paper eq. 2): -1/(N T) sum over envs of the discounted reward sums of each sub-episode plus
//      gamma^k V_target(s_end, z_end) at the horizon end or a time-out (0 at early terminations), backpropagated
//      through the simulator; grad-norm clipped; skipped (and counted) when the loss or the gradient is NaN/Inf
//      or the norm exceeds 1e6.
//   3. critic: TD(lambda) targets from the target critic's values; `iterations` passes over `num_batch`
//      consecutive minibatches (MSE, clipped); then target <- alpha target + (1 - alpha) critic.
//   4. CENet: `iterations` AdamW steps on MSE(decoder(z_t), o_{t+1}) + beta KL over the epoch's (H_t, o_{t+1})
//      pairs of envs that did not end at t.
// Learning rates follow the schedule (cosine by default) per epoch; AdamW with the config's betas.
// Observation statistics: normalization uses a snapshot taken at epoch start; the live statistics are updated
// with every step's raw inputs (reference §4.6).
// Determinism: given the config (seeds) and thread count, the same sequence of updates. Checkpoints hold every
// network, optimizer, statistic and RNG state, the rollout carry-over and (where the env supports it) the env
// state, so `load` + `train_epoch` continues exactly as the uninterrupted run would.
#pragma once

#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "learn/networks.h"
#include "learn/train_config.h"
#include "learn/train_env.h"

namespace gradnav::learn {

// Where an epoch's wall time goes, seconds. The env stages are sim/step_timer.h's; the rest are the trainer's own.
// BPTT and PPO fill the env stages only.
struct StageSeconds {
  double render = 0, dynamics = 0, collision = 0, env_other = 0;  // inside env.step (and reset)
  double encoder = 0;         // visual encoder forward on each step's images
  double policy = 0;          // the rest of the rollout: actor and CENet forward, target values, bookkeeping
  double actor_backward = 0;  // backward through the T simulator steps, clipping, optimizer step
  double critic = 0;          // TD(lambda) targets and the critic minibatch updates
  double cenet = 0;           // the CENet update
  double sum() const {
    return render + dynamics + collision + env_other + encoder + policy + actor_backward + critic + cenet;
  }
  StageSeconds& operator+=(const StageSeconds& o);
};

// Measures the env stages of a stretch of training from the env's own step timings (nothing for an env
// without them).
class EnvStageClock {
 public:
  explicit EnvStageClock(TrainEnv& env);
  void add_to(StageSeconds* out) const;  // the env stages since construction
  double env_seconds() const;             // their sum

 private:
  TrainEnv& env_;
  double render_, dynamics_, collision_, other_;
};

struct EpochStats {
  int epoch = 0;                 // 1-based after the epoch
  double actor_loss = 0, critic_loss = 0, cenet_loss = 0, cenet_recon = 0, cenet_kl = 0;
  double grad_norm = 0;          // actor, before clipping
  bool skipped = false;          // actor update skipped by the NaN/Inf guard
  int skipped_total = 0;
  double mean_return = 0;        // over the last 100 finished episodes (NaN before the first)
  double mean_length = 0;
  double success_rate = 0;
  int episodes = 0;              // finished so far
  double lr = 0;                 // actor lr this epoch
  double seconds = 0;            // wall time of the epoch
  StageSeconds stages;           // where it went
  double fps = 0;                // env steps (N x T) per second
  double mean_step_reward = 0;   // this epoch's rollout
  // Numerical faults of this epoch's rollout. A diverged env -- its state became NaN/Inf or faster than the env's
  // termination.max_speed (sim::Termination::kNonFinite, kSpeed) -- is terminated and reset by the env and counted
  // here; a NaN/Inf reward (replaced by 0 by NavEnv, or reaching the actor loss, which the guard then skips) is
  // counted per env step. The totals run since the start of training (checkpointed).
  int diverged = 0;              // = diverged_nonfinite + diverged_speed
  int diverged_nonfinite = 0, diverged_speed = 0;
  int diverged_total = 0;
  int nonfinite_rewards = 0;
  int nonfinite_rewards_total = 0;
};

// Tallies the numerical faults of a rollout step by step (EpochStats::diverged, nonfinite_rewards); shared by the
// SHAC, BPTT and PPO trainers.
struct FaultCounter {
  int nonfinite_state = 0, speed = 0, nonfinite_rewards = 0;
  // `reward`: the step's reward as the trainer uses it (NaN/Inf there is counted besides what the env reported).
  void add(const sim::StepResult& step, const torch::Tensor& reward);
  int diverged() const { return nonfinite_state + speed; }
  // Fills the epoch fields of `st` and adds to the running totals.
  void report(EpochStats* st, int* diverged_total, int* nonfinite_rewards_total) const;
};

// The policy side of a checkpoint: what acting needs.
struct Policy {
  Actor actor{nullptr};
  CENet cenet{nullptr};
  VisualEncoder visual{nullptr};
  RunningMeanStd obs_rms{nullptr};  // actor input [o, z, e]
  bool use_rms = true;
  bool use_cenet = true;            // false: z = 0
  PolicyInputs inputs;              // what the policy sees of an observation
  int history = 5, latent = 16;
};

class ShacTrainer {
 public:
  ShacTrainer(const TrainConfig& config, TrainEnv& env);
  ~ShacTrainer();

  EpochStats train_epoch();
  int epoch() const { return epoch_; }
  // Continues training on another environment (the paper's curriculum, Sec. III-C.5): the next epoch restarts the
  // rollouts from env.reset(); networks, optimizers, normalizers and the epoch count are kept; the learning-rate
  // schedule restarts at its initial value and runs over `schedule_epochs` epochs from here (0 = max_epochs);
  // the episode statistics (the 100-episode window of mean_return, best_mean_return) start afresh. The env must
  // have the same observation sizes (gradnav::Error otherwise) and outlive its use; num_envs may differ.
  void set_env(TrainEnv& env, int schedule_epochs = 0);
  TrainEnv& env() { return *env_; }
  const TrainConfig& config() const { return cfg_; }
  Policy policy() const;
  double best_mean_return() const { return best_return_; }
  // After load(): whether the checkpoint's env state was restored (false: none saved, or saved by an env of
  // another shape; the envs then start afresh).
  bool env_state_restored() const { return env_restored_; }

  // Deterministic action for an observation batch (raw, as the env returns it: the config's PolicyInputs are
  // applied here), updating the given history [N, H, D] in place (evaluation: zero the rows of envs that start
  // a new episode). Returns [N, 4] in [-1, 1].
  torch::Tensor act_eval(const sim::Observation& obs, torch::Tensor& history);
  torch::Tensor new_history(int64_t n) const;
  // The policy as one TorchScript module (learn/networks.h export_policy has the contract).
  void export_policy(const std::string& path);

  // Atomic write (temp file + rename). `config_text` (the YAML the run was made from) is stored too.
  void save(const std::string& path) const;
  void load(const std::string& path);
  void set_config_text(const std::string& text) { config_text_ = text; }
  // The YAML text stored in a checkpoint file.
  static std::string read_config_text(const std::string& path);

 private:
  torch::Tensor step_features(const sim::Observation& o, torch::Tensor* e_out);  // [o, e] and e
  void apply_lr();
  void load_impl(const std::string& path);

  TrainConfig cfg_;
  TrainEnv* env_;
  PolicyInputs in_;
  int schedule_start_ = 0, schedule_length_ = 0;  // lr schedule: epochs since its (re)start, its length (0 = max)
  int64_t obs_dim_, priv_dim_, actor_in_, critic_in_, step_dim_;
  Actor actor_{nullptr};
  Critic critic_{nullptr}, target_critic_{nullptr};
  CENet cenet_{nullptr};
  VisualEncoder visual_{nullptr};
  RunningMeanStd rms_actor_{nullptr}, rms_critic_{nullptr};
  std::vector<torch::Tensor> actor_params_;  // actor + (visual.train_projection) the encoder projection
  std::unique_ptr<torch::optim::AdamW> actor_opt_, critic_opt_, cenet_opt_;
  at::Generator gen_;
  // Rollout carry-over between epochs.
  torch::Tensor hist_, e_cur_, lpf_prev_, fresh_;
  sim::Observation cur_;
  bool started_ = false;
  int epoch_ = 0;
  int skipped_ = 0;
  int episodes_ = 0;
  int diverged_total_ = 0, nonfinite_rewards_total_ = 0;
  bool env_restored_ = false;
  double best_return_ = -1e300;
  std::deque<double> ep_returns_, ep_lengths_, ep_success_;
  std::string config_text_;
};

}  // namespace gradnav::learn
