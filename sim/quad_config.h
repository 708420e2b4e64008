// Configuration of the quadrotor model (paper Sec. III-A.1; DESIGN §4): nominal physical constants (reference §2.2),
// the action mapping, per-substep actuator noise, and the domain-randomization ranges (the paper's
// domain-randomization table). Plain numbers, no LibTorch: read from YAML, validated, then turned into per-env
// tensors by sim/quad_dynamics.h.
//
// YAML (every key optional; unknown keys rejected):
//   dynamics:
//     mass: 1.1                      # kg
//     max_thrust: 26.0               # N, collective (T = c * max_thrust)
//     inertia: [0.01, 0.012, 0.025]  # kg m^2, diagonal, body axes
//     rate_kp_over_inertia: [100, 100, 100]     # s^-1: K_p = this * I_ref (reference K_p/I = 100 s^-1)
//     rate_kd_over_inertia: [0.1, 0.0833, 0.08] # dimensionless: K_d = this * I_ref
//     drag_coefficient: 0.5          # C_d; F_drag = -1/2 C_d A rho |v| v
//     drag_area: 0.1                 # m^2
//     air_density: 1.225             # kg/m^3
//     body_rate_delay: 0.8           # beta in x_t = beta u_t + (1 - beta) x_{t-1} (1 = no delay)
//     thrust_delay: 0.7              # the same for the normalized thrust ("motor delay")
//     thrust_noise_std: 0.01         # per-substep Gaussian noise on c (normalized)
//     body_rate_noise_std: 0.01      # per-substep Gaussian noise on omega_d (rad/s)
//     max_body_rate: [0.5, 0.5, 0.5] # rad/s: omega_d = a[0:3] * max_body_rate   (reference §3)
//     thrust_range: [0.0, 1.0]       # c = lo + (a[3] + 1) / 2 * (hi - lo)      (paper: c in [0, 1])
//   domain_randomization:
//     enabled: true
//     mass: [1.0, 1.5]   max_thrust: [22, 30]   inertia_xy: [0.075, 0.125]   inertia_z: [0.15, 0.25]
//     thrust_delay: [0.5, 0.8]   body_rate_delay: [0.5, 0.8]   drag_coefficient: [0.4, 0.6]
//
// Gains and randomized inertia: K_p and K_d are set from a reference inertia I_ref, the nominal inertia without
// randomization and the centre of the inertia ranges with it. So the rate loop keeps K_p/I = 100 s^-1 at the
// centre and spans 80-133 s^-1 over the paper's ranges (the explicit substep stays stable up to 400 s^-1),
// instead of collapsing to 10 s^-1 if the reference's K_p met the paper's ten times larger inertia.
#pragma once

#include <Eigen/Core>

#include "core/yaml_reader.h"

namespace gradnav::sim {

struct Range {
  double lo = 0.0, hi = 0.0;
  double mid() const { return 0.5 * (lo + hi); }
};

struct QuadConfig {
  double mass = 1.1;
  double max_thrust = 26.0;
  Eigen::Vector3d inertia{0.01, 0.012, 0.025};
  Eigen::Vector3d rate_kp_over_inertia{100.0, 100.0, 100.0};
  Eigen::Vector3d rate_kd_over_inertia{0.1, 0.001 / 0.012, 0.08};
  double drag_coefficient = 0.5;
  double drag_area = 0.1;
  double air_density = 1.225;
  double body_rate_delay = 0.8;
  double thrust_delay = 0.7;
  double thrust_noise_std = 0.01;
  double body_rate_noise_std = 0.01;
  Eigen::Vector3d max_body_rate{0.5, 0.5, 0.5};
  Range thrust_range{0.0, 1.0};

  // Normalized hover thrust m g / T_max of the nominal vehicle.
  double hover_thrust() const;
  // Reads the `dynamics` mapping; errors name the file and key.
  static QuadConfig from_yaml(const yaml::Reader& node);
};

struct DomainRandomizationConfig {
  bool enabled = true;
  Range mass{1.0, 1.5};
  Range max_thrust{22.0, 30.0};
  Range inertia_xy{0.075, 0.125};
  Range inertia_z{0.15, 0.25};
  Range thrust_delay{0.5, 0.8};
  Range body_rate_delay{0.5, 0.8};
  Range drag_coefficient{0.4, 0.6};

  static DomainRandomizationConfig from_yaml(const yaml::Reader& node);
};

}  // namespace gradnav::sim
