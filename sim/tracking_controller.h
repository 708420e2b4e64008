// A scripted reference-tracking controller for the navigation environment: geometric position control on the
// reference trajectory (desired acceleration -> thrust direction and collective) plus attitude-error body rates,
// mapped to actions in [-1, 1]^4. It shows the task is flyable within the action limits, drives the benchmark
// along the course like a trained policy would, and can serve as a baseline or a warm-start teacher.
// It reads the true (privileged) state and parameters; a policy sees only o_t and images.
#pragma once

#include <ATen/core/Tensor.h>

#include "sim/nav_env.h"

namespace gradnav::sim {

struct TrackingGains {
  double position = 1.5;     // 1/s^2, on p_ref - p
  double velocity = 2.2;     // 1/s, on v_ref - v
  double attitude = 5.0;     // 1/s, body rate per rad of thrust-axis error
  double yaw = 1.5;          // 1/s, yaw rate per rad of heading error
  double max_tilt = 0.45;    // rad, limit of the commanded thrust-axis tilt
  int lookahead = 3;         // samples (of kPolicyDt) ahead of the nearest reference sample
};

// Actions [N, 4] (env dtype, no gradient) for the env's current state.
at::Tensor tracking_action(NavEnv& env, const TrackingGains& gains = {});

}  // namespace gradnav::sim
