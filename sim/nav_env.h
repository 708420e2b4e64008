// The visual navigation environment (paper Sec. III-A/III-C, DESIGN §4): N quadrotors (sim/quad_dynamics.h) in a
// Gaussian-splat scene, with first-person RGB and depth rendered from detached poses, the paper's rewards
// computed per environment, early terminations, success bookkeeping, and automatic per-env reset.
//
// Contract (all tensors on the CPU, [N, ...], dtype float32 unless the config says float64; images float32):
//   action a_t    [N, 4] in [-1, 1] (clamped): body-rate command omega_d = a[0:3] * max_body_rate (rad/s, FLU body
//                 axes: roll, pitch, yaw rate) and normalized thrust c = lo + (a[3] + 1)/2 (hi - lo), both then
//                 delayed (first order, per-env factors). See sim/quad_config.h for the ranges.
//   obs o_t       [N, 16] = [h, q_WB (w x y z, w >= 0), v_W, u_t, u_{t-1}]; h = z_W (m), v_W world velocity (m/s),
//                 u = applied (delayed) command (omega_d rad/s x3, c). Uniform noise on h, q, v (observation_noise).
//   privileged s_t [N, 46] = [o_t without noise, p_W, d_t, w_next - p_W]; d_t = depth (m, clamped to depth_max,
//                 empty pixels = depth_max) average-pooled to a 4 x 6 grid (rows top to bottom, columns left to
//                 right), row-major; w_next = the waypoint the reward pulls to (world frame, m), so that the critic
//                 can tell a drone that reached a waypoint from one that missed it at the same spot.
//   rgb           [N, H, W, 3] in [0, 1]; depth [N, H, W] metres along the optical axis. No gradient: rendered
//                 from detached poses T_WC = T_WB T_BC (core/conventions.h).
//   reward r_t    [N], the sum of the weighted terms of reward_term_names() (paper reward table, per env; a
//                 NaN or Inf sum is replaced by 0 and counted in StepResult::nonfinite_rewards):
//                 survival (not early-terminated), |v|^2, pose min(|q - q0|, |q + q0|) (q0 = level at the start
//                 yaw), (h - h_target)^2, action |omega_d|^2 + (c - c_hover)^2, action rate |u_t - u_{t-1}|^2,
//                 smoothness |u_t - 2u_{t-1} + u_{t-2}|^2, yaw alignment <v_xy/|v_xy|, heading_xy>,
//                 waypoint exp(-|p - w_next|) (w_next: per-env next waypoint, in order; it advances when reached
//                 within success.waypoint_radius or, with rewards.waypoint_advance: passed, passed, i.e. beyond the
//                 plane through it normal to the leg),
//                 obstacle min(d_obst, 0.5 m) (d_obst: nearest obstacle point in the 120 deg cone around x_B;
//                 0.5 m when none is that close), out of map x_ob^2 + y_ob^2 (distances outside the scene's
//                 x/y bounds), ref tracking |v/|v| - v_des/|v_des|| with v_des = v_ref + k (p_ref - p) at the
//                 nearest sample of the reference trajectory (0 where |v_des| ~ 0). The reward is
//                 differentiable w.r.t. the state and actions through the dynamics (not through images).
//   terminated    [N] bool: early termination this step (above the ceiling, below the floor, faster than
//                 max_speed, more than out_of_map beyond the x/y bounds, closer than drone_radius to an obstacle
//                 point, non-finite state). SHAC bootstraps 0 there.
//   truncated     [N] bool: time-out after episode_length steps (or, with success.end_on_goal, all waypoints
//                 reached). SHAC bootstraps V(final) there.
//   final         the observation of the state that ended the episode (before the automatic reset) where
//                 terminated | truncated; equal to `next` elsewhere.
// Success (paper Sec. IV-B), judged when an episode ends: no early termination, every waypoint reached within
// waypoint_radius in order, and clearance (nearest obstacle point, any direction) >= min_clearance throughout.
// Autograd: the state keeps its history across steps until detach() (call it at every horizon start); a reset
// env starts from a fresh, history-free state.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <ATen/core/Tensor.h>
#include <Eigen/Core>

#include "planning/trajectory.h"
#include "render/gaussian_cloud.h"
#include "render/rasterizer.h"
#include "render/scene.h"
#include "sim/nav_env_config.h"
#include "sim/obstacle_index.h"
#include "sim/quad_dynamics.h"
#include "sim/step_timer.h"

namespace gradnav::sim {

inline constexpr int64_t kActionDim = 4;
inline constexpr int64_t kObsDim = 16;
inline constexpr int64_t kDepthPriorDim = 24;  // 4 rows x 6 columns
inline constexpr int64_t kDepthPriorRows = 4, kDepthPriorCols = 6;
inline constexpr int64_t kPrivilegedDim = kObsDim + 3 + kDepthPriorDim + 3;  // 46

// Column offsets in o_t and s_t.
namespace obs_layout {
inline constexpr int64_t kHeight = 0, kQuat = 1, kVelocity = 5, kCommand = 8, kPrevCommand = 12;
inline constexpr int64_t kPrivPosition = 16, kPrivDepth = 19, kPrivToWaypoint = 43;
}  // namespace obs_layout

enum class Termination : int {
  kNone = 0,
  kTimeLimit,    // truncated
  kGoalReached,  // truncated (success.end_on_goal)
  kCeiling,
  kFloor,
  kSpeed,
  kOutOfMap,
  kCollision,
  kNonFinite,
};
const char* termination_name(Termination t);
inline bool is_early_termination(Termination t) { return t != Termination::kNone && int(t) >= int(Termination::kCeiling); }

struct Observation {
  at::Tensor obs;         // [N, 16]
  at::Tensor privileged;  // [N, 46]
  at::Tensor rgb;         // [N, H, W, 3], undefined when RGB rendering is off
  at::Tensor depth;       // [N, H, W], undefined when rendering is off
};

struct EpisodeSummary {
  int env = 0;
  int length = 0;               // steps
  double episode_return = 0.0;  // undiscounted sum of rewards
  bool success = false;
  Termination reason = Termination::kNone;
  int waypoints_reached = 0;
  int num_waypoints = 0;
  double min_clearance = 0.0;   // m
};

struct StepResult {
  Observation next;          // after the automatic reset of finished envs
  at::Tensor reward;         // [N]
  at::Tensor terminated;     // [N] bool
  at::Tensor truncated;      // [N] bool
  Observation final;         // pre-reset observation where done, = next elsewhere
  at::Tensor reward_terms;   // [N, reward_term_names().size()], weighted, detached
  std::vector<EpisodeSummary> finished;  // episodes that ended this step
  // Envs whose reward came out NaN or Inf this step (before the env replaced it by 0 in `reward`): counted so
  // that the sanitizing cannot hide a fault (learn/shac.h reports it). A diverged env's step counts here too.
  int64_t nonfinite_rewards = 0;
};

// A scene as NavEnv loads it: config.scene resolved (a named scene is synthesized on first use), its YAML read,
// the splat read and transformed into W.
struct LoadedScene {
  SceneSpec spec;
  GaussianCloud cloud_W;
};
LoadedScene load_scene(const NavEnvConfig& config);

struct RewardInputs;  // sim/reward_terms.h

class NavEnv {
 public:
  // load_scene(config), then builds the obstacle index and the reference trajectory, resets all envs.
  explicit NavEnv(const NavEnvConfig& config);
  // The same with a scene already in memory (cloud in W); `reference` overrides config.reference.
  NavEnv(const NavEnvConfig& config, const SceneSpec& spec, const GaussianCloud& cloud_W,
         std::optional<planning::ReferenceTrajectory> reference = std::nullopt);
  ~NavEnv();
  NavEnv(const NavEnv&) = delete;
  NavEnv& operator=(const NavEnv&) = delete;

  // Resets every env (new random starts and dynamics) and returns the first observation.
  Observation reset();
  StepResult step(const at::Tensor& action);
  // Cuts the autograd history of the state (the start of a new SHAC horizon).
  void detach();
  const Observation& observation() const { return obs_; }

  // Replaces the dynamic state (e.g. to place drones in tests or evaluation) and re-observes; the episode
  // bookkeeping continues.
  const Observation& set_state(const QuadState& state);

  // Checkpointing (learn/train_env.h): everything step() reads -- the dynamic state (delayed commands and
  // omega_dot included), the per-env randomized parameters, the command history u_{t-1}, u_{t-2}, the three RNGs
  // (starts and domain randomization, actuator noise, observation noise), the episode bookkeeping (steps,
  // waypoint progress, reference index, returns, clearances) and the current observation -- as tensors. Loaded
  // into a NavEnv built from the same config, the env continues bit-identically; images are re-rendered from
  // the restored state (the renderer is deterministic) rather than stored.
  std::vector<at::Tensor> save_state() const;
  // Returns false, leaving the env unchanged, when the state was saved by a differently shaped env (another
  // num_envs or dtype, or a scene with other waypoints, reference samples or obstacle points); throws
  // gradnav::Error, leaving the env unchanged, when the tensors are malformed (count, dtype, shape, an index out
  // of range, an unreadable RNG state).
  bool load_state(const std::vector<at::Tensor>& state);

  int num_envs() const { return cfg_.num_envs; }
  const NavEnvConfig& config() const { return cfg_; }
  const SceneSpec& scene() const { return spec_; }
  const PinholeCamera& camera() const { return camera_; }
  const planning::ReferenceTrajectory& reference() const { return reference_; }
  const std::vector<Eigen::Vector3d>& waypoints() const { return waypoints_; }  // reward/success waypoints
  const ObstacleIndex& obstacles() const { return *obstacles_; }
  const QuadState& state() const { return state_; }
  const QuadParams& params() const { return params_; }
  QuadDynamics& dynamics() { return dynamics_; }
  std::vector<int> episode_steps() const { return episode_step_; }
  std::vector<int> waypoints_reached() const { return wp_reached_; }
  std::vector<std::size_t> reference_index() const { return ref_idx_; }  // nearest reference sample per env
  std::vector<float> clearance() const { return clearance_; }  // nearest obstacle point, any direction (m)
  std::vector<float> fov_obstacle_distance() const { return cone_dist_; }  // kNone where none within threshold

  const StepTimings& timings() const { return timings_; }
  void reset_timings() { timings_ = {}; }

  static const std::vector<std::string>& reward_term_names();

 private:
  void init(const GaussianCloud& cloud_W, std::optional<planning::ReferenceTrajectory> reference);
  at::ScalarType dtype() const;
  void reset_rows(const std::vector<int64_t>& rows);
  void query_rows(const std::vector<int64_t>& rows);  // clearance and FOV distance from the detached state
  void render_rows(const std::vector<int64_t>& rows, bool all);
  Observation build_observation() const;
  at::Tensor current_command() const;  // [N, 4]
  std::vector<float> detached_state() const;  // [N, 13]: p, q, v, omega

  // step()'s stages, in order; s is detached_state() after the dynamics.
  void update_progress(const std::vector<float>& s);  // reference index, waypoints, clearance, episode step
  std::vector<Termination> terminations(const std::vector<float>& s) const;  // kNone while the episode goes on
  // The reward's inputs; `rewarded` is each env's next-waypoint index before update_progress.
  RewardInputs reward_inputs(const std::vector<int>& rewarded, const at::Tensor& terminated, const at::Tensor& u,
                             const at::Tensor& u_prev, const at::Tensor& u_prev2) const;
  // Episode summaries, then the automatic reset and re-observation of the finished envs (into result->next).
  void finish_episodes(const std::vector<Termination>& reason, StepResult* result);

  NavEnvConfig cfg_;
  SceneSpec spec_;
  PinholeCamera camera_;
  int threads_ = 1;
  std::unique_ptr<SplatRenderer> renderer_;
  std::unique_ptr<ObstacleIndex> obstacles_;
  planning::ReferenceTrajectory reference_;
  std::vector<Eigen::Vector3d> waypoints_;
  std::vector<Eigen::Vector3d> leg_dirs_;  // unit direction of the leg that ends at each waypoint
  double target_height_ = 0.0;
  QuadDynamics dynamics_;
  QuadParams params_;
  QuadState state_;
  at::Tensor cmd_prev_, cmd_prev2_;  // u_{t-1}, u_{t-2} relative to the current state
  at::Tensor q0_;                    // [1, 4] level attitude at the start yaw
  std::mt19937_64 rng_;
  struct NoiseGen;
  std::unique_ptr<NoiseGen> noise_;
  // Per-env bookkeeping (CPU).
  std::vector<int> episode_step_, wp_next_, wp_reached_;
  std::vector<std::size_t> ref_idx_;
  std::vector<double> episode_return_, min_clearance_;
  std::vector<float> clearance_, cone_dist_;
  std::vector<int> cone_idx_;
  at::Tensor rgb_, depth_, depth_prior_;
  Observation obs_;
  StepTimings timings_;
};

}  // namespace gradnav::sim
