// Quadrotor fixtures the sim tests share: a noise-free configuration and randomized drones.
#pragma once

#include <cstdint>
#include <random>

#include "sim/quad_dynamics.h"

namespace gradnav::test {

// No thrust or body-rate noise: a run is a function of its initial state, parameters and actions.
inline sim::QuadConfig quiet_config() {
  sim::QuadConfig c;
  c.thrust_noise_std = 0.0;
  c.body_rate_noise_std = 0.0;
  return c;
}

// The parameters of `n` drones of `dyn` drawn from the default domain randomization with `seed`.
inline sim::QuadParams randomized_params(const sim::QuadDynamics& dyn, int64_t n, uint64_t seed,
                                         at::ScalarType dtype) {
  std::mt19937_64 rng(seed);
  return sim::make_params(dyn.config(), sim::DomainRandomizationConfig{}, n, &rng, dtype);
}

}  // namespace gradnav::test
