// What the learn/ tests share: a tiny hover configuration every algorithm trains in seconds, and a bitwise
// snapshot of a trainer's agent.
#pragma once

#include <string>
#include <vector>

#include <torch/torch.h>

#include "learn/trainer.h"

namespace gradnav::learn::test {

// Small networks, a short horizon and 8 hover envs; append keys (max_epochs, save_interval, ppo: ...) as needed.
inline const char* const kTinyHoverYaml = R"(
task: hover
hover: {num_envs: 8, episode_length: 24, seed: 5}
seed: 11
actor: {units: [32, 32], lr: 1.0e-3}
num_threads: 1
critic: {units: [32, 32], lr: 1.0e-3, iterations: 2, num_batch: 2}
horizon: 16
cenet: {history: 3, latent: 4, encoder_units: [32], decoder_units: [16]}
lpf: 0.5
)";

// Every parameter and running statistic of the agent, copied.
inline std::vector<torch::Tensor> agent_state(const Trainer& t) {
  std::vector<torch::Tensor> out;
  for (const auto& [key, m] : t.agent().modules()) {
    for (const auto& p : m->parameters()) out.push_back(p.detach().clone());
    for (const auto& b : m->buffers()) out.push_back(b.detach().clone());
  }
  return out;
}

inline bool bitwise_equal(const std::vector<torch::Tensor>& a, const std::vector<torch::Tensor>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (!torch::equal(a[i], b[i])) return false;
  return true;
}

}  // namespace gradnav::learn::test
