// PPO baseline (paper Sec. IV-A; Schulman et al. 2017), written from the algorithm - not from the authors' code,
// whose PPO does not run and computes wrong log-probabilities (reference §15). The simulator's gradients are off:
// rollouts run under torch::NoGradGuard, so only the likelihood-ratio (score-function) gradient is used.
// Each iteration:
//   1. rollout of `horizon` steps of N envs (continuing from the previous iteration), storing the normalized actor
//      input x = [o, z, e] (z = CENet sample of the history, e = frozen visual features, as SHAC), the pre-squash
//      Gaussian sample u, log pi_old(u), V(s), rewards and done flags. The env receives a = LPF(tanh(u)).
//   2. GAE(gamma, lambda): delta_t = r_t + gamma V(s_{t+1}) (1 - done_t) - V(s_t), A_t = delta_t + gamma lambda
//      (1 - done_t) A_{t+1}. A time-out (truncation) bootstraps: r_t += gamma V(final pre-reset state); a
//      termination does not. Returns R_t = A_t + V(s_t).
//   3. `epochs` passes over `minibatches` shuffled minibatches: advantages normalized per minibatch;
//      L = -mean(min(rho A, clip(rho, 1 - eps, 1 + eps) A)) + value_coef mean((V - R)^2) - entropy_coef H;
//      actor and critic have their own AdamW (actor.lr, critic.lr) and grad-norm clip (optim.grad_norm).
//   4. CENet: the SHAC update on the iteration's (H_t, o_{t+1}) pairs.
// Log-probabilities of the tanh-squashed Gaussian: a = tanh(u), u ~ N(mu(x), sigma). The buffer keeps u, so
// log pi(a) = log N(u; mu, sigma) - sum log(1 - tanh(u)^2); the Jacobian term does not depend on the parameters and
// cancels in the ratio rho = pi_new(a) / pi_old(a) = N(u; mu_new, sigma_new) / N(u; mu_old, sigma_old), which is
// what is computed (exactly, with no atanh of a clipped action). The entropy bonus uses the Gaussian entropy of u
// (closed form; the squashed entropy has none) - the usual choice. The low-pass filter is part of the environment
// from PPO's point of view (it sees the pre-filter action).
// PPO hyper-parameters come from the `ppo:` section of the config YAML (PpoConfig::parse); everything else is a
// TrainConfig (learn/train_config.h). Paper column: 128 envs, horizon 32, eps 0.1, GAE lambda 0.95, entropy 1e-3,
// actor/critic lr 1e-4, CENet lr 5e-4.
#pragma once

#include <memory>
#include <string>

#include "learn/trainer.h"

namespace gradnav::learn {

struct PpoConfig {
  TrainConfig train;  // horizon = rollout length per iteration, max_epochs = iterations, lambda = GAE lambda
  double clip = 0.1;
  double entropy_coef = 1e-3;
  double value_coef = 0.5;
  int epochs = 5;
  int minibatches = 4;
  double reward_scale = 1.0;  // rewards are multiplied by this before GAE (value-target scale)

  // The config YAML: every TrainConfig key plus an optional section
  //   ppo: {clip: 0.1, entropy_coef: 1e-3, value_coef: 0.5, epochs: 5, minibatches: 4, reward_scale: 1.0}
  static PpoConfig from_yaml(const yaml::Reader& root);
  static PpoConfig load(const std::string& path);
  static PpoConfig parse(const std::string& text, const std::string& file);
};

struct PpoStats {
  EpochStats base;  // actor_loss = surrogate loss, critic_loss = value loss (last epoch means)
  double entropy = 0, approx_kl = 0, clip_fraction = 0;
};

// The Trainer contract (learn/trainer.h): checkpoints, set_env, determinism as SHAC. visual.train_projection is
// refused (gradnav::Error): the surrogate's gradient does not reach the encoder through the stored inputs.
class PpoTrainer : public TrainerBase {
 public:
  PpoTrainer(const PpoConfig& config, TrainEnv& env);
  ~PpoTrainer() override;

  PpoStats train_iteration();
  EpochStats train_epoch() override { return train_iteration().base; }
  const char* algorithm() const override { return "ppo"; }
  const PpoConfig& ppo_config() const { return ppo_; }

  // Log-density of pre-squash samples u [B, 4] under the current policy for normalized inputs x [B, in] (the ratio's
  // numerator). Exposed for tests.
  torch::Tensor log_prob(const torch::Tensor& x, const torch::Tensor& u);

 private:
  PpoConfig ppo_;
  int64_t critic_in_;
  Critic critic_{nullptr};
  RunningMeanStd rms_critic_{nullptr};
  std::unique_ptr<torch::optim::AdamW> critic_opt_;
};

}  // namespace gradnav::learn
