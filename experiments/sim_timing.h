// The simulator's step-time breakdown (the paper's simulation-time table: dynamics, 3DGS rendering, collision
// check), measured on sim::NavEnv. Shared by the `bench_sim` benchmark and `gradnav experiment sim-timing`.
//
// Modes, each `steps` env.step() calls of all envs (forward + backward: `horizons` horizons of `horizon` steps):
//   forward (no autograd)   env.step under NoGradGuard, as in evaluation and PPO-style rollouts
//   forward (autograd)      env.step recording the graph, as in a SHAC rollout
//   forward + backward      a horizon rolled out through a small differentiable policy, then backward of the summed
//                           reward to the policy parameters (SHAC's actor loss)
// and, with `with_no_render`, the same without rendering. Times are wall-clock ms per env.step() of all envs
// (backward: per step of the horizon), taken by the env's own stage timers (sim/step_timer.h).
#pragma once

#include <cstddef>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "sim/nav_env_config.h"

namespace gradnav::experiments {

struct SimTimingOptions {
  sim::NavEnvConfig env;      // scene, num_envs, camera size, threads
  int steps = 64;             // per forward mode
  int horizon = 32;
  int horizons = 2;           // forward + backward
  bool tracking = true;       // policy: reference tracking + 0.1 random residual (else hover + 0.3 residual)
  bool spread = true;         // start the envs spread along the reference (as a batch some way into training)
  bool with_no_render = true; // also the rendering-off rows
  std::function<void(int done, int total)> progress;  // called after each measured step
};

struct SimTimingRow {
  std::string mode;
  bool rendering = true;
  double steps_per_s = 0, ms_per_step = 0, cpu_ms_per_step = 0;
  double dynamics_ms = 0, render_ms = 0, collision_ms = 0, other_ms = 0, backward_ms = 0;  // per env.step()
  double total_ms() const { return dynamics_ms + render_ms + collision_ms + other_ms + backward_ms; }
};

struct SimTimingResult {
  std::string scene;
  int num_envs = 0, width = 0, height = 0, threads = 0, torch_threads = 0;
  std::size_t obstacle_points = 0;
  double build_s = 0;       // env construction: scene load, KD-tree, reference planning
  double grad_norm = 0;     // |dLoss/dW| of the last backward (finite = gradients reached the policy)
  std::string policy;
  std::map<std::string, int> episode_ends;  // by termination reason, all modes
  std::vector<SimTimingRow> rows;
};

SimTimingResult measure_sim_timing(const SimTimingOptions& options);

// The rows as a Markdown table (ms and % of the step per stage).
std::string sim_timing_markdown(const SimTimingResult& result);

}  // namespace gradnav::experiments
