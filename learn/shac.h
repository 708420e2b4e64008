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
// The Trainer contract (learn/trainer.h) covers checkpoints, set_env (curriculum) and determinism.
#pragma once

#include <memory>

#include "learn/trainer.h"

namespace gradnav::learn {

class ShacTrainer : public TrainerBase {
 public:
  ShacTrainer(const TrainConfig& config, TrainEnv& env);
  ~ShacTrainer() override;

  EpochStats train_epoch() override;
  const char* algorithm() const override { return "shac"; }

 private:
  // The critic's `iterations` passes over its minibatches of (X, Y); the mean loss of the last pass (this rank's).
  double update_critic(const torch::Tensor& X, const torch::Tensor& Y);

  int64_t critic_in_;
  Critic critic_{nullptr}, target_critic_{nullptr};
  RunningMeanStd rms_critic_{nullptr};
  std::unique_ptr<torch::optim::AdamW> critic_opt_;
};

}  // namespace gradnav::learn
