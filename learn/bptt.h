// BPTT baseline (paper Sec. IV-A, reference §15): critic-free differentiable RL through the whole episode.
// Same environment interface (learn/train_env.h), networks (learn/networks.h) and rollout as the SHAC trainer
// (learn/shac.h) - visual features e_t frozen, z_t ~ CENet(H_t) without gradient, a_t = tanh(mu + sigma eps), low-pass
// filter - but no critic: each epoch rolls out `horizon` steps (= the episode length, 600 in the paper's BPTT
// column; a config may use a short episode) from the previous epoch's end states and minimizes
//   L = -1/(N T) sum over envs of the discounted reward sums of each sub-episode (cut at done, no bootstrap),
// backpropagated through the simulator; grad-norm clipped; skipped when the loss/gradient is NaN/Inf or > 1e6.
// CENet gets the same update as in SHAC. Learning rate schedule, optimizer, observation statistics as SHAC.
// TrainConfig keys used: seed, num_threads, max_epochs, horizon, gamma, lpf, obs_rms, actor.*, cenet.*, visual.*,
// optim.*; critic.* is ignored. Paper column: 32 envs, horizon 600, actor lr 1e-4, CENet lr 5e-4, gamma 0.99.
#pragma once

#include <deque>
#include <memory>

#include "learn/shac.h"

namespace gradnav::learn {

class BpttTrainer {
 public:
  BpttTrainer(const TrainConfig& config, TrainEnv& env);
  ~BpttTrainer();

  // One actor update from one `horizon`-step rollout. critic_loss is 0; stats as ShacTrainer.
  EpochStats train_epoch();
  int epoch() const { return epoch_; }
  int64_t samples_per_epoch() const { return int64_t(cfg_.horizon) * env_.num_envs(); }
  const TrainConfig& config() const { return cfg_; }
  Policy policy() const;
  // Deterministic action; history [N, H, D] updated in place (same contract as ShacTrainer::act_eval).
  torch::Tensor act_eval(const sim::Observation& obs, torch::Tensor& history);
  torch::Tensor new_history(int64_t n) const;

 private:
  torch::Tensor step_features(const sim::Observation& o, torch::Tensor* e_out);

  TrainConfig cfg_;
  TrainEnv& env_;
  PolicyInputs in_;
  int64_t obs_dim_, actor_in_, step_dim_;
  Actor actor_{nullptr};
  CENet cenet_{nullptr};
  VisualEncoder visual_{nullptr};
  RunningMeanStd rms_actor_{nullptr};
  std::unique_ptr<torch::optim::AdamW> actor_opt_, cenet_opt_;
  at::Generator gen_;
  torch::Tensor hist_, e_cur_, lpf_prev_, fresh_;
  sim::Observation cur_;
  bool started_ = false;
  int epoch_ = 0, skipped_ = 0, episodes_ = 0;
  int diverged_total_ = 0, nonfinite_rewards_total_ = 0;
  std::deque<double> ep_returns_, ep_lengths_, ep_success_;
};

}  // namespace gradnav::learn
