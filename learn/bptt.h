// BPTT baseline (paper Sec. IV-A, reference §15): critic-free differentiable RL through the whole episode.
// Same environment interface (learn/train_env.h), networks (learn/networks.h) and rollout as the SHAC trainer
// (learn/shac.h) - visual features e_t frozen, z_t ~ CENet(H_t) without gradient, a_t = tanh(mu + sigma eps), low-pass
// filter - but no critic: each epoch rolls out `horizon` steps (= the episode length, 600 in the paper's BPTT
// column; a config may use a short episode) from the previous epoch's end states and minimizes
//   L = -1/(N T) sum over envs of the discounted reward sums of each sub-episode (cut at done, no bootstrap),
// backpropagated through the simulator; grad-norm clipped; skipped when the loss/gradient is NaN/Inf or > 1e6.
// CENet gets the same update as in SHAC. Learning rate schedule, optimizer, observation statistics, checkpoints and
// set_env as SHAC (the Trainer contract, learn/trainer.h); visual.train_projection trains the encoder projection
// with the actor, as in SHAC.
// TrainConfig keys used: seed, num_threads, max_epochs, horizon, gamma, lpf, obs_rms, actor.*, cenet.*, visual.*,
// optim.*; critic.* is ignored. Paper column: 32 envs, horizon 600, actor lr 1e-4, CENet lr 5e-4, gamma 0.99.
#pragma once

#include "learn/trainer.h"

namespace gradnav::learn {

class BpttTrainer : public TrainerBase {
 public:
  BpttTrainer(const TrainConfig& config, TrainEnv& env);

  // One actor update from one `horizon`-step rollout. critic_loss is 0.
  EpochStats train_epoch() override;
  const char* algorithm() const override { return "bptt"; }
};

}  // namespace gradnav::learn
