// The navigation environment (sim/nav_env.h): observation layout, resets, per-env rewards and waypoints, the FOV
// obstacle distance, terminations vs time-outs, success, determinism, gradients through step, and YAML config.
#include "tests/sim/torch_catch.h"

#include <ATen/CPUGeneratorImpl.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "core/conventions.h"
#include "core/error.h"
#include "render/scene_synth.h"
#include "tests/sim/nav_test_scene.h"
#include "sim/nav_env.h"
#include "sim/reward_terms.h"
#include "sim/tracking_controller.h"

using namespace gradnav;
using namespace gradnav::sim;
using Eigen::Vector3d;

namespace {

NavEnvConfig small_config(int n) {
  NavEnvConfig c;
  c.num_envs = n;
  c.num_threads = 2;
  c.reference.source = ReferenceConfig::Source::kRoute;
  c.dynamics.thrust_noise_std = 0.0;
  c.dynamics.body_rate_noise_std = 0.0;
  return c;
}

std::unique_ptr<NavEnv> make_env(const NavEnvConfig& c) {
  return std::make_unique<NavEnv>(c, test::coarse_long_traj_mid().spec, test::coarse_long_traj_mid().cloud);
}

// Every env hovering still: zero rates, its own hover thrust.
at::Tensor hover_action(NavEnv& env) {
  const at::Tensor c = env.params().hover_thrust();
  const at::Tensor u = at::cat({at::zeros({env.num_envs(), 3}, c.options()), c}, 1);
  return env.dynamics().action_from_command(u);
}

// The current state with env i moved to p (at rest, level, at the start yaw) and optionally a velocity.
QuadState placed(const NavEnv& env, int i, const Vector3d& p, double yaw = 0.0, const Vector3d& v = Vector3d::Zero()) {
  QuadState s = env.state().detached();
  const auto dt = s.p_W.scalar_type();
  const Eigen::Vector4d q = quat_to_wxyz(quat_from_rpy(0, 0, yaw));
  s.p_W = s.p_W.clone();
  s.v_W = s.v_W.clone();
  s.q_WB = s.q_WB.clone();
  s.omega_B = at::zeros_like(s.omega_B);
  s.p_W[i] = at::tensor({p.x(), p.y(), p.z()}, at::kDouble).to(dt);
  s.v_W[i] = at::tensor({v.x(), v.y(), v.z()}, at::kDouble).to(dt);
  s.q_WB[i] = at::tensor({q[0], q[1], q[2], q[3]}, at::kDouble).to(dt);
  return s;
}

Vector3d row3(const at::Tensor& t, int i) {
  const at::Tensor r = t[i].detach().to(at::kDouble).contiguous();
  return {r[0].item<double>(), r[1].item<double>(), r[2].item<double>()};
}

// A spot 0.35 m in front of the room's end wall (x = 14) with nothing but the wall within 0.6 m.
Vector3d end_wall_spot(const NavEnv& env) {
  const auto& pts = env.obstacles().points();
  for (const auto& w : pts) {
    if (w.x() < 13.99f || w.z() < 1.0f || w.z() > 2.0f) continue;
    const Eigen::Vector3f p = w - Eigen::Vector3f(0.35f, 0, 0);
    bool clear = true;
    for (const auto& x : pts) clear = clear && ((x - p).norm() > 0.6f || x.x() > 13.95f);
    if (clear) return p.cast<double>();
  }
  FAIL("no clear spot in front of the end wall");
  return Vector3d::Zero();
}

int term_index(const std::string& name) {
  const auto& names = NavEnv::reward_term_names();
  return int(std::find(names.begin(), names.end(), name) - names.begin());
}

// An env config from YAML text (as the `env` section of a file called env.yaml).
NavEnvConfig parse_env(const std::string& text) { return NavEnvConfig::from_yaml({YAML::Load(text), "env.yaml", ""}); }

// The error that parsing `text` raises ("" if it parses).
std::string parse_error(const std::string& text) {
  try {
    parse_env(text);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("observations follow the documented layout", "[sim][env]") {
  NavEnvConfig c = small_config(3);
  c.observation_noise = 0.0;
  auto env = make_env(c);
  const Observation& o = env->observation();
  REQUIRE(o.obs.sizes() == at::IntArrayRef({3, kObsDim}));
  REQUIRE(o.privileged.sizes() == at::IntArrayRef({3, kPrivilegedDim}));
  REQUIRE(kPrivilegedDim == 46);
  const int H = env->camera().height, W = env->camera().width;
  CHECK(H == 36);
  CHECK(W == 64);
  REQUIRE(o.rgb.sizes() == at::IntArrayRef({3, H, W, 3}));
  REQUIRE(o.depth.sizes() == at::IntArrayRef({3, H, W}));
  CHECK(!o.rgb.requires_grad());
  CHECK(o.rgb.min().item<float>() >= 0.0f);
  CHECK(o.rgb.max().item<float>() <= 1.0f);
  CHECK(o.depth.min().item<float>() > 0.0f);

  StepResult r = env->step(hover_action(*env));
  const QuadState& s = env->state();
  const at::Tensor ob = r.next.obs, pr = r.next.privileged;
  using namespace obs_layout;
  CHECK(at::allclose(ob.select(1, kHeight), s.p_W.select(1, 2)));
  at::Tensor q = s.q_WB * (1.0 - 2.0 * (s.q_WB.narrow(1, 0, 1) < 0).to(s.q_WB.scalar_type()));
  CHECK(at::allclose(ob.narrow(1, kQuat, 4), q));
  CHECK(at::allclose(ob.narrow(1, kVelocity, 3), s.v_W));
  CHECK(at::allclose(ob.narrow(1, kCommand, 3), s.cmd_rate_B));
  CHECK(at::allclose(ob.narrow(1, kCommand + 3, 1), s.cmd_thrust));
  CHECK(at::allclose(pr.narrow(1, 0, kObsDim), ob));  // no noise configured
  CHECK(at::allclose(pr.narrow(1, kPrivPosition, 3), s.p_W));
  // d_t: the depth image average-pooled to 4 x 6 cells (rows from the top, columns from the left).
  const at::Tensor depth = r.next.depth[1];
  const int r0 = 1 * H / 4, r1 = (2 * H + 3) / 4, c0 = 2 * W / 6, c1 = (3 * W + 5) / 6;  // cell (1, 2)
  const double cell = depth.slice(0, r0, r1).slice(1, c0, c1).mean().item<double>();
  CHECK(pr[1][kPrivDepth + 1 * 6 + 2].item<double>() == Approx(cell).epsilon(1e-5));
  CHECK(pr.narrow(1, kPrivDepth, kDepthPriorDim).max().item<double>() <= c.render.depth_max + 1e-6);
  // The rewarded waypoint relative to the drone: the first waypoint, just after the start.
  const Eigen::Vector3d& w0 = env->waypoints()[0];
  const at::Tensor w0_t = at::tensor({w0.x(), w0.y(), w0.z()}, at::kDouble).to(s.p_W.scalar_type());
  CHECK(at::allclose(pr.narrow(1, kPrivToWaypoint, 3), w0_t.unsqueeze(0) - s.p_W, 1e-5, 1e-6));
  // Previous command after a second step = this step's command.
  StepResult r2 = env->step(hover_action(*env));
  CHECK(at::allclose(r2.next.obs.narrow(1, kPrevCommand, 4), ob.narrow(1, kCommand, 4)));
}

TEST_CASE("observation noise is uniform on h, q, v only and absent from the privileged state", "[sim][env]") {
  NavEnvConfig c = small_config(64);
  c.observation_noise = 0.1;
  c.render.enabled = false;
  auto env = make_env(c);
  const Observation& o = env->observation();
  const at::Tensor diff = o.obs - o.privileged.narrow(1, 0, kObsDim);
  CHECK(diff.narrow(1, 0, 8).abs().max().item<double>() <= 0.05 + 1e-6);
  CHECK(diff.narrow(1, 0, 8).abs().max().item<double>() > 0.03);
  CHECK(diff.narrow(1, 8, 8).abs().max().item<double>() == 0.0);
  // Without rendering, d_t holds depth_max and no images are returned.
  CHECK(!o.rgb.defined());
  CHECK(o.privileged.narrow(1, obs_layout::kPrivDepth, kDepthPriorDim).min().item<double>() == c.render.depth_max);
}

TEST_CASE("resets randomize the start (paper Sec. IV-B) and the dynamics per env", "[sim][env]") {
  NavEnvConfig c = small_config(64);
  c.render.enabled = false;
  auto env = make_env(c);
  const Vector3d start = env->scene().start_W;
  const at::Tensor p = env->state().p_W.to(at::kDouble);
  for (int a = 0; a < 3; ++a) {
    const at::Tensor d = p.select(1, a) - start[a];
    CHECK(d.abs().max().item<double>() <= 0.5);
    CHECK(d.std().item<double>() > 0.2);  // spread over the 1 m cube
  }
  const at::Tensor q = env->state().q_WB.to(at::kDouble).contiguous();
  double max_angle = 0.0;
  for (int i = 0; i < 64; ++i) {
    const Eigen::Quaterniond qi(q[i][0].item<double>(), q[i][1].item<double>(), q[i][2].item<double>(),
                                q[i][3].item<double>());
    const Eigen::Vector3d ypr = qi.toRotationMatrix().eulerAngles(2, 1, 0);
    for (int a = 0; a < 3; ++a) {
      const double ang = std::remainder(ypr[a], M_PI);  // eulerAngles may return the equivalent (+pi) triple
      max_angle = std::max(max_angle, std::abs(ang));
    }
  }
  CHECK(max_angle <= 0.25 + 1e-6);
  CHECK(max_angle > 0.15);
  CHECK(env->params().mass.std().item<double>() > 0.05);
  CHECK(env->state().v_W.abs().max().item<double>() == 0.0);
  // Each vehicle starts at its own hover thrust.
  CHECK(at::allclose(env->state().cmd_thrust, env->params().hover_thrust()));
}

TEST_CASE("hovering survives and earns the survival reward; rewards are per env", "[sim][env]") {
  NavEnvConfig c = small_config(4);
  c.start.position_range = 0.0;
  c.start.attitude_range = 0.0;
  c.observation_noise = 0.0;
  auto env = make_env(c);
  const at::Tensor hover = hover_action(*env);
  StepResult r;
  for (int t = 0; t < 20; ++t) r = env->step(hover);
  CHECK(!r.terminated.any().item<bool>());
  CHECK(!r.truncated.any().item<bool>());
  CHECK((r.reward_terms.select(1, term_index("survival")) == c.rewards.survival).all().item<bool>());
  CHECK(at::allclose(r.reward, r.reward_terms.sum(1)));
  CHECK(r.reward_terms.size(1) == int64_t(NavEnv::reward_term_names().size()));
  // Per env: a different action in env 0 changes env 0's reward only (the reference summed thrust penalties over
  // the batch, reference §19 B5).
  auto env2 = make_env(c);
  at::Tensor other = hover.clone();
  other[0][3] = other[0][3] + 0.5;
  other[0][0] = 0.7;
  StepResult a = make_env(c)->step(hover), b = env2->step(other);
  CHECK(a.reward[0].item<double>() != Approx(b.reward[0].item<double>()));
  CHECK(at::allclose(a.reward.narrow(0, 1, 3), b.reward.narrow(0, 1, 3)));
}

TEST_CASE("the reward table: one row per term gives its name, its weight's YAML key and its breakdown column",
          "[sim][env][rewards]") {
  const std::vector<RewardTerm>& table = reward_terms();
  REQUIRE(table.size() == 12);
  REQUIRE(NavEnv::reward_term_names().size() == table.size());
  for (std::size_t k = 0; k < table.size(); ++k) {
    INFO(table[k].name);
    CHECK(NavEnv::reward_term_names()[k] == table[k].name);
    // `rewards: {<name>: w}` sets this term's weight and no other.
    const NavEnvConfig c = parse_env(std::string("rewards: {") + table[k].name + ": 12.5}");
    const RewardConfig defaults;
    for (const RewardTerm& t : table) CHECK(c.rewards.*t.weight == (&t == &table[k] ? 12.5 : defaults.*t.weight));
  }
}

TEST_CASE("the reward is the sum of its breakdown, and each column is its weight times its term",
          "[sim][env][rewards]") {
  NavEnvConfig c = small_config(4);
  c.observation_noise = 0.0;
  NavEnvConfig doubled = c;
  doubled.rewards.waypoint *= 2.0;
  auto env = make_env(c), env2 = make_env(doubled);
  at::Tensor action = hover_action(*env).clone();
  action.select(1, 0).fill_(0.3);  // a roll command and a thrust step: the action terms are not zero
  action.select(1, 3).add_(0.2);
  for (int t = 0; t < 5; ++t) {
    const StepResult a = env->step(action), b = env2->step(action);
    // Bit for bit: r_t is the columns summed in table order.
    CHECK(at::equal(a.reward, a.reward_terms.sum(1)));
    for (std::size_t k = 0; k < reward_terms().size(); ++k) {
      INFO(reward_terms()[k].name);
      const at::Tensor col = a.reward_terms.select(1, int64_t(k)), col2 = b.reward_terms.select(1, int64_t(k));
      // Only the doubled weight's column changes (the dynamics never see the weights).
      CHECK(at::equal(col2, k == std::size_t(term_index("waypoint")) ? 2.0 * col : col));
    }
  }
}

TEST_CASE("the next waypoint is tracked per env, in order", "[sim][env]") {
  NavEnvConfig c = small_config(2);
  c.render.enabled = false;
  auto env = make_env(c);
  const auto& wps = env->waypoints();
  REQUIRE(wps.size() == 4);  // long_traj_mid: four waypoints, the goal is the last one
  // Env 0 jumps to the second waypoint first: not "reached in order", so nothing counts.
  {
    auto other = make_env(c);
    other->set_state(placed(*other, 0, wps[1]));
    other->step(hover_action(*other));
    CHECK(other->waypoints_reached()[0] == 0);
  }
  env->set_state(placed(*env, 0, wps[0]));
  StepResult r = env->step(hover_action(*env));
  CHECK(env->waypoints_reached()[0] == 1);
  CHECK(env->waypoints_reached()[1] == 0);
  // Next step: the rewarded waypoint is now wps[1], so the waypoint reward falls from ~2 exp(0).
  CHECK(r.reward_terms[0][term_index("waypoint")].item<double>() == Approx(c.rewards.waypoint).epsilon(0.05));
  StepResult r2 = env->step(hover_action(*env));
  const double d1 = (wps[1] - row3(env->state().p_W, 0)).norm();
  CHECK(r2.reward_terms[0][term_index("waypoint")].item<double>() ==
        Approx(c.rewards.waypoint * std::exp(-d1)).epsilon(0.02));
  env->set_state(placed(*env, 0, wps[1]));
  env->step(hover_action(*env));
  CHECK(env->waypoints_reached()[0] == 2);
}

TEST_CASE("waypoint_advance: a cut waypoint stays the rewarded one only under 'reached'", "[sim][env]") {
  // Env 0 flies past the first waypoint 0.6 m to the side, beyond its plane: not reached.
  auto past_first = [](NavEnv& env) {
    const auto& wps = env.waypoints();
    const Vector3d leg = (wps[1] - wps[0]).normalized();
    const Vector3d side = leg.cross(Vector3d::UnitZ()).normalized();
    env.set_state(placed(env, 0, wps[0] + 0.1 * leg + 0.6 * side));
    env.step(hover_action(env));
    return env.step(hover_action(env));
  };
  for (const bool on_pass : {true, false}) {
    INFO("waypoint_advance: " << (on_pass ? "passed" : "reached"));
    NavEnvConfig c = small_config(2);
    c.render.enabled = false;
    c.rewards.waypoint_advance_on_pass = on_pass;
    auto env = make_env(c);
    const StepResult r = past_first(*env);
    CHECK(env->waypoints_reached()[0] == 0);
    const Vector3d p = row3(env->state().p_W, 0);
    const Vector3d w = env->waypoints()[on_pass ? 1 : 0];  // the rewarded waypoint
    CHECK(r.reward_terms[0][term_index("waypoint")].item<double>() ==
          Approx(c.rewards.waypoint * std::exp(-(w - p).norm())).epsilon(0.02));
  }
}

TEST_CASE("target_height: reference measures the height term from the nearest reference sample", "[sim][env]") {
  // Hovering on the reference sample nearest the third waypoint (0.35 m below the start height): the default
  // target (the start height) penalizes it, the reference's own height there does not.
  for (const bool from_reference : {false, true}) {
    INFO("target_height: " << (from_reference ? "reference" : "null"));
    NavEnvConfig c = small_config(2);
    c.render.enabled = false;
    c.rewards.target_height_from_reference = from_reference;
    auto env = make_env(c);
    // Teleported drones keep their reference-tracking window, so walk it there sample by sample.
    const auto& samples = env->reference().samples;
    std::size_t k = 0;
    for (std::size_t j = 0; j < samples.size(); ++j)
      if ((samples[j].p_W - env->waypoints()[2]).norm() < (samples[k].p_W - env->waypoints()[2]).norm()) k = j;
    StepResult r;
    for (std::size_t j = 0; j <= k; j += 20) {
      env->set_state(placed(*env, 0, samples[j].p_W));
      r = env->step(hover_action(*env));
    }
    env->set_state(placed(*env, 0, samples[k].p_W));
    r = env->step(hover_action(*env));
    const Vector3d p = row3(env->state().p_W, 0);
    REQUIRE(std::abs(samples[k].p_W.z() - env->scene().start_W.z()) > 0.25);
    const double z_target =
        from_reference ? samples[env->reference_index()[0]].p_W.z() : env->scene().start_W.z();
    if (from_reference) CHECK((samples[env->reference_index()[0]].p_W - p).norm() < 0.05);
    const double expected = c.rewards.height * std::pow(p.z() - z_target, 2);
    CHECK(r.reward_terms[0][term_index("height")].item<double>() == Approx(expected).margin(2e-3));
    if (from_reference) CHECK(std::abs(expected) < 0.01);
    else CHECK(expected < -0.1);
  }
}

TEST_CASE("the FOV obstacle distance is the nearest obstacle point in the 120 deg cone ahead", "[sim][env]") {
  NavEnvConfig c = small_config(2);
  c.render.enabled = false;
  auto env = make_env(c);
  // Facing the end wall (x = 14 in the synthesized room) from 0.35 m, and facing away from it.
  const Vector3d p = end_wall_spot(*env);
  QuadState s = placed(*env, 0, p, 0.0);
  s = QuadState(s);
  const QuadState s1 = placed(*env, 1, p, M_PI);
  s.p_W[1] = s1.p_W[1];
  s.q_WB[1] = s1.q_WB[1];
  s.v_W[1] = s1.v_W[1];
  env->set_state(s);
  const auto fov = env->fov_obstacle_distance();
  double best = 1e30;
  for (const auto& x : env->obstacles().points()) {
    const Vector3d d = x.cast<double>() - p;
    if (d.norm() < 0.5 && d.x() >= 0.5 * d.norm()) best = std::min(best, d.norm());
  }
  REQUIRE(best < 0.5);
  CHECK(fov[0] == Approx(best).epsilon(1e-4));
  CHECK(fov[1] == ObstacleIndex::kNone);  // nothing within 0.5 m in the cone behind
  // Reward: min(d, 0.5) for env 0 and the full 0.5 for env 1; its gradient pushes env 0 away from the wall.
  const at::Tensor hover = hover_action(*env);
  QuadState g = env->state();
  g.p_W = g.p_W.detach().clone().requires_grad_(true);
  env->set_state(g);
  StepResult r = env->step(hover);
  const int k = term_index("obstacle");
  CHECK(r.reward_terms[0][k].item<double>() < 0.5 * c.rewards.obstacle);
  CHECK(r.reward_terms[0][k].item<double>() == Approx(c.rewards.obstacle * fov[0]).margin(0.02));
  CHECK(r.reward_terms[1][k].item<double>() == Approx(0.5 * c.rewards.obstacle));
  const at::Tensor obstacle_term = at::stack({r.reward}, 0);  // keep the graph alive
  (void)obstacle_term;
}

TEST_CASE("the obstacle reward's gradient points away from the obstacle", "[sim][env]") {
  NavEnvConfig c = small_config(1);
  c.render.enabled = false;
  // Isolate the obstacle term.
  RewardConfig zero;
  for (double* w : {&zero.survival, &zero.linear_velocity, &zero.pose, &zero.height, &zero.action, &zero.action_rate,
                    &zero.smoothness, &zero.yaw_alignment, &zero.waypoint, &zero.out_of_map, &zero.ref_tracking})
    *w = 0.0;
  c.rewards = zero;
  auto env = make_env(c);
  QuadState s = placed(*env, 0, end_wall_spot(*env));
  s.p_W = s.p_W.detach().clone().requires_grad_(true);
  const at::Tensor p0 = s.p_W;
  env->set_state(s);
  StepResult r = env->step(hover_action(*env));
  REQUIRE(r.reward[0].item<double>() < 0.5);
  r.reward.sum().backward();
  REQUIRE(p0.grad().defined());
  CHECK(p0.grad()[0][0].item<double>() < 0.0);  // moving toward -x (away from the wall ahead) increases reward
}

TEST_CASE("early terminations are told apart from time-outs", "[sim][env]") {
  NavEnvConfig c = small_config(6);
  c.render.enabled = false;
  c.start.position_range = 0.0;
  c.start.attitude_range = 0.0;
  auto env = make_env(c);
  const Eigen::AlignedBox3d& B = env->scene().bounds_W;
  QuadState s = env->state().detached();
  auto put = [&](int i, const Vector3d& p, const Vector3d& v = Vector3d::Zero()) {
    const QuadState t = placed(*env, i, p, 0.0, v);
    s.p_W = t.p_W.clone();
    s.v_W = t.v_W.clone();
    s.p_W = s.p_W.clone();
    return t;
  };
  s = put(0, Vector3d(0, 0, 3.2));                     // above the 3 m ceiling
  s = [&] { QuadState t = placed(*env, 1, Vector3d(0, 0, -0.2)); t.p_W[0] = s.p_W[0]; return t; }();
  s.v_W[2] = at::tensor({25.0, 0.0, 0.0}, at::kDouble).to(s.v_W.scalar_type());  // faster than 20 m/s
  s.p_W[3] = at::tensor({B.max().x() + 3.5, 0.0, 1.3}, at::kDouble).to(s.p_W.scalar_type());  // out of map
  // 3 cm from an obstacle point (a wall Gaussian's mean), facing it.
  const auto& pts = env->obstacles().points();
  Eigen::Vector3f wall = pts[0];
  for (const auto& x : pts)
    if (std::abs(x.z() - 1.3f) < 0.2f && x.x() < wall.x()) wall = x;  // a point of the x = -2 wall
  s.p_W[4] = at::tensor({wall.x() + 0.03, double(wall.y()), double(wall.z())}, at::kDouble).to(s.p_W.scalar_type());
  env->set_state(s);
  StepResult r = env->step(hover_action(*env));
  std::vector<Termination> reasons(6, Termination::kNone);
  for (const auto& e : r.finished) reasons[e.env] = e.reason;
  CHECK(reasons[0] == Termination::kCeiling);
  CHECK(reasons[1] == Termination::kFloor);
  CHECK(reasons[2] == Termination::kSpeed);
  CHECK(reasons[3] == Termination::kOutOfMap);
  CHECK(reasons[4] == Termination::kCollision);
  CHECK(reasons[5] == Termination::kNone);
  for (int i = 0; i < 5; ++i) {
    CHECK(r.terminated[i].item<bool>());
    CHECK(!r.truncated[i].item<bool>());
    CHECK(r.reward_terms[i][term_index("survival")].item<double>() == 0.0);
    // Reset to the start; `final` keeps the pre-reset observation.
    CHECK((row3(env->state().p_W, i) - env->scene().start_W).norm() < 0.05);
    const at::Tensor pf = r.final.privileged[i].narrow(0, obs_layout::kPrivPosition, 3);
    const at::Tensor pn = r.next.privileged[i].narrow(0, obs_layout::kPrivPosition, 3);
    CHECK((pf - pn).norm().item<double>() > 0.05);
    CHECK(env->episode_steps()[i] == 0);
  }
  CHECK(!r.terminated[5].item<bool>());
  CHECK(at::equal(r.final.obs[5], r.next.obs[5]));
  for (const auto& e : r.finished) CHECK(!e.success);

  // Time-out: truncated, not terminated, and the episode counter restarts.
  NavEnvConfig ct = c;
  ct.episode_length = 5;
  auto env_t = make_env(ct);
  StepResult rt;
  for (int t = 0; t < 5; ++t) {
    rt = env_t->step(hover_action(*env_t));
    if (t < 4) CHECK(!rt.truncated.any().item<bool>());
  }
  CHECK(rt.truncated.all().item<bool>());
  CHECK(!rt.terminated.any().item<bool>());
  REQUIRE(rt.finished.size() == 6);
  CHECK(rt.finished[0].reason == Termination::kTimeLimit);
  CHECK(rt.finished[0].length == 5);
  CHECK(!rt.finished[0].success);  // no waypoint reached
  CHECK(env_t->episode_steps()[0] == 0);
}

TEST_CASE("success needs every waypoint in order, no crash and enough clearance", "[sim][env]") {
  NavEnvConfig c = small_config(1);
  c.render.enabled = false;
  c.success.end_on_goal = true;
  auto env = make_env(c);
  const auto wps = env->waypoints();
  StepResult r;
  for (std::size_t k = 0; k < wps.size(); ++k) {
    env->set_state(placed(*env, 0, wps[k]));
    r = env->step(hover_action(*env));
    if (k + 1 < wps.size()) CHECK(r.finished.empty());
  }
  REQUIRE(r.finished.size() == 1);
  const EpisodeSummary& e = r.finished[0];
  CHECK(e.reason == Termination::kGoalReached);
  CHECK(r.truncated[0].item<bool>());
  CHECK(!r.terminated[0].item<bool>());
  CHECK(e.waypoints_reached == int(wps.size()));
  CHECK(e.min_clearance >= 0.2);
  CHECK(e.success);
  // The same flight with a stricter clearance requirement fails.
  NavEnvConfig strict = c;
  strict.success.min_clearance = 5.0;
  auto env2 = make_env(strict);
  for (const auto& w : wps) {
    env2->set_state(placed(*env2, 0, w));
    r = env2->step(hover_action(*env2));
  }
  REQUIRE(r.finished.size() == 1);
  CHECK(!r.finished[0].success);
}

TEST_CASE("the same seed gives the same episode; gradients reach the actions", "[sim][env]") {
  NavEnvConfig c = small_config(4);
  c.dynamics = QuadConfig{};  // actuator noise on
  auto a = make_env(c), b = make_env(c);
  at::manual_seed(3);
  std::vector<at::Tensor> actions;
  for (int t = 0; t < 6; ++t) actions.push_back(at::rand({4, 4}) * 0.4 - 0.2);
  at::Tensor first = actions[0].clone().requires_grad_(true);
  at::Tensor total = at::zeros({});
  for (int t = 0; t < 6; ++t) {
    StepResult ra = a->step(t == 0 ? first : actions[t]), rb = b->step(actions[t]);
    CHECK(at::equal(ra.next.obs.detach(), rb.next.obs));
    CHECK(at::equal(ra.reward.detach(), rb.reward));
    CHECK(at::equal(ra.next.rgb, rb.next.rgb));
    total = total + ra.reward.sum();
  }
  total.backward();
  REQUIRE(first.grad().defined());
  CHECK(at::isfinite(first.grad()).all().item<bool>());
  CHECK(first.grad().abs().sum().item<double>() > 0.0);
  // detach() cuts the history: a loss after it does not reach earlier actions.
  a->detach();
  CHECK(!a->state().p_W.requires_grad());
}

namespace {

bool same_tensor(const at::Tensor& a, const at::Tensor& b) {
  if (a.defined() != b.defined()) return false;
  return !a.defined() || (a.sizes() == b.sizes() && a.scalar_type() == b.scalar_type() && at::equal(a, b));
}

bool same_state(const std::vector<at::Tensor>& a, const std::vector<at::Tensor>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k)
    if (!same_tensor(a[k], b[k])) return false;
  return true;
}

// Small images, every RNG in use (starts, domain randomization, actuator and observation noise), short
// episodes and random starting velocities, so resets happen within a few steps.
NavEnvConfig checkpoint_config(int n) {
  NavEnvConfig c = small_config(n);
  c.dynamics = QuadConfig{};
  c.render.width = 32;
  c.render.height = 18;
  c.episode_length = 5;
  c.start.velocity_range = 0.5;
  c.seed = 11;
  return c;
}

std::vector<at::Tensor> random_actions(int steps, int n, uint64_t seed) {
  at::Generator g = at::make_generator<at::CPUGeneratorImpl>(seed);
  std::vector<at::Tensor> out;
  for (int t = 0; t < steps; ++t) out.push_back(at::rand({n, 4}, g) * 1.6 - 0.8);
  return out;
}

}  // namespace

TEST_CASE("save_state / load_state: a restored env continues bit-identically", "[sim][env][checkpoint]") {
  const NavEnvConfig c = checkpoint_config(4);
  auto a = make_env(c);
  const std::vector<at::Tensor> before = random_actions(7, 4, 5), after = random_actions(12, 4, 6);
  for (const at::Tensor& u : before) a->step(u);
  const std::vector<at::Tensor> saved = a->save_state();

  // A fresh env of the same config, moved elsewhere first so that the load has something to overwrite.
  auto b = make_env(c);
  for (int t = 0; t < 3; ++t) b->step(before[t]);
  REQUIRE(b->load_state(saved));
  CHECK(same_state(b->save_state(), saved));
  CHECK(same_tensor(b->observation().obs, a->observation().obs));
  CHECK(same_tensor(b->observation().privileged, a->observation().privileged));
  CHECK(same_tensor(b->observation().rgb, a->observation().rgb));  // re-rendered from the restored state
  CHECK(same_tensor(b->observation().depth, a->observation().depth));

  int resets = 0;
  for (const at::Tensor& u : after) {
    const StepResult ra = a->step(u), rb = b->step(u);
    CHECK(same_tensor(ra.reward.detach(), rb.reward.detach()));
    CHECK(same_tensor(ra.next.obs.detach(), rb.next.obs.detach()));
    CHECK(same_tensor(ra.next.privileged.detach(), rb.next.privileged.detach()));
    CHECK(same_tensor(ra.next.rgb, rb.next.rgb));
    CHECK(same_tensor(ra.terminated, rb.terminated));
    CHECK(same_tensor(ra.truncated, rb.truncated));
    REQUIRE(ra.finished.size() == rb.finished.size());
    for (std::size_t k = 0; k < ra.finished.size(); ++k) {
      CHECK(ra.finished[k].env == rb.finished[k].env);
      CHECK(ra.finished[k].length == rb.finished[k].length);
      CHECK(ra.finished[k].episode_return == rb.finished[k].episode_return);
      CHECK(ra.finished[k].reason == rb.finished[k].reason);
      CHECK(ra.finished[k].min_clearance == rb.finished[k].min_clearance);
    }
    resets += int(ra.finished.size());
  }
  CHECK(resets >= 4);  // the resets (fresh starts and randomized dynamics) were compared too
  CHECK(same_state(a->save_state(), b->save_state()));
  // A state saved before any step restores as well (the trainer's checkpoint before the first epoch).
  auto fresh = make_env(c);
  auto d = make_env(c);
  d->step(before[0]);
  REQUIRE(d->load_state(fresh->save_state()));
  CHECK(same_tensor(d->step(after[0]).reward, fresh->step(after[0]).reward));
}

TEST_CASE("load_state: another env shape is refused with false, malformed state with an Error; the env is kept",
          "[sim][env][checkpoint]") {
  const NavEnvConfig c = checkpoint_config(3);
  auto env = make_env(c);
  for (const at::Tensor& u : random_actions(3, 3, 2)) env->step(u);
  const std::vector<at::Tensor> good = env->save_state();
  auto other = make_env(c);
  other->step(random_actions(1, 3, 9)[0]);
  const std::vector<at::Tensor> kept = other->save_state();

  NavEnvConfig c4 = c;
  c4.num_envs = 4;
  CHECK_FALSE(make_env(c4)->load_state(good));
  NavEnvConfig c64 = c;
  c64.float64 = true;
  CHECK_FALSE(make_env(c64)->load_state(good));

  auto broken = [&](int k, at::Tensor t) {
    std::vector<at::Tensor> s = good;
    s[std::size_t(k)] = t;
    return s;
  };
  std::vector<std::pair<std::string, std::vector<at::Tensor>>> cases;
  cases.emplace_back("no tensors", std::vector<at::Tensor>{});
  cases.emplace_back("a tensor missing", std::vector<at::Tensor>(good.begin(), good.end() - 1));
  cases.emplace_back("format 1 (s_t without w_next)",
                     broken(0, at::tensor({int64_t(1), int64_t(3), int64_t(0), good[0][3].item<int64_t>(),
                                           good[0][4].item<int64_t>(), good[0][5].item<int64_t>()})));
  cases.emplace_back("header of floats", broken(0, good[0].to(at::kFloat)));
  cases.emplace_back("state as float64", broken(1, good[1].to(at::kDouble)));
  cases.emplace_back("state with 20 columns", broken(1, good[1].narrow(1, 0, 20).clone()));
  cases.emplace_back("undefined parameters", broken(2, at::Tensor()));
  cases.emplace_back("garbage start RNG", broken(5, at::full({40}, 65, at::kByte)));
  cases.emplace_back("truncated actuator RNG", broken(6, good[6].narrow(0, 0, 100).clone()));
  cases.emplace_back("observation RNG as int", broken(7, good[7].to(at::kInt)));
  at::Tensor counters = good[8].clone();
  counters[1][3] = int64_t(1) << 40;  // reference index far past the trajectory
  cases.emplace_back("reference index out of range", broken(8, counters));
  counters = good[8].clone();
  counters[0][1] = int64_t(99);  // next waypoint past the last
  cases.emplace_back("waypoint index out of range", broken(8, counters));
  counters = good[8].clone();
  counters[2][0] = int64_t(-1);
  cases.emplace_back("negative step count", broken(8, counters));
  cases.emplace_back("observation [3, 15]", broken(11, good[11].narrow(1, 0, 15).clone()));
  for (const auto& [name, state] : cases) {
    INFO(name);
    CHECK_THROWS_AS(other->load_state(state), gradnav::Error);
    CHECK(same_state(other->save_state(), kept));
  }
  CHECK_THROWS_WITH(other->load_state(broken(1, good[1].to(at::kDouble))),
                    Catch::Contains("env state: the dynamic state is Double [3, 23], expected Float [3, 23]"));
  CHECK(other->load_state(good));
  CHECK(same_state(other->save_state(), good));
}

TEST_CASE("a NaN reward is replaced by 0 and counted", "[sim][env]") {
  NavEnvConfig c = small_config(3);
  c.render.enabled = false;
  auto env = make_env(c);
  QuadState s = env->state().detached();
  s.p_W = s.p_W.clone();
  s.p_W[1][0] = std::numeric_limits<double>::quiet_NaN();
  env->set_state(s);
  const StepResult r = env->step(hover_action(*env));
  CHECK(r.nonfinite_rewards == 1);
  CHECK(at::isfinite(r.reward).all().item<bool>());
  CHECK(r.reward[1].item<double>() == 0.0);
  REQUIRE(r.finished.size() == 1);
  CHECK(r.finished[0].reason == Termination::kNonFinite);
  CHECK(env->step(hover_action(*env)).nonfinite_rewards == 0);  // reset: finite again
}

TEST_CASE("env config YAML: defaults, overrides, and rejected keys", "[sim][env][config]") {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / "gradnav_test_sim_config";
  fs::create_directories(dir);
  const std::string path = (dir / "env.yaml").string();
  {
    std::ofstream f(path);
    f << "scene: my_scene.yaml\nnum_envs: 8\ndtype: float64\nreference: {csv: traj.csv}\n"
         "dynamics: {mass: 1.2, thrust_range: [0.0, 0.9]}\n"
         "domain_randomization: {enabled: false}\nrewards: {waypoint: 3.0, fov_deg: 90}\n"
         "termination: {drone_radius: 0.12}\n";
  }
  const NavEnvConfig c = NavEnvConfig::load(path);
  CHECK(c.num_envs == 8);
  CHECK(c.float64);
  CHECK(c.scene == (dir / "my_scene.yaml").string());
  CHECK(c.reference.source == ReferenceConfig::Source::kCsv);
  CHECK(c.reference.csv == (dir / "traj.csv").string());
  CHECK(c.dynamics.mass == 1.2);
  CHECK(c.dynamics.thrust_range.hi == 0.9);
  CHECK(!c.domain_randomization.enabled);
  CHECK(c.rewards.waypoint == 3.0);
  CHECK(c.rewards.survival == 8.0);
  CHECK(c.rewards.fov_deg == 90.0);
  CHECK(c.termination.drone_radius == 0.12);
  CHECK(!c.rewards.target_height_from_reference);
  {
    std::ofstream f(path);
    f << "rewards: {target_height: reference, waypoint_advance: reached}\n";
  }
  const NavEnvConfig h = NavEnvConfig::load(path);
  CHECK(h.rewards.target_height_from_reference);
  CHECK(!h.rewards.has_target_height);
  CHECK(!h.rewards.waypoint_advance_on_pass);

  auto fails_with = [&](const std::string& yaml, const std::string& needle) {
    {
      std::ofstream f(path);
      f << yaml;
    }
    try {
      NavEnvConfig::load(path);
      FAIL("accepted: " << yaml);
    } catch (const Error& e) {
      INFO(e.what());
      CHECK(std::string(e.what()).find(needle) != std::string::npos);
      CHECK(std::string(e.what()).find("env.yaml") != std::string::npos);
    }
  };
  fails_with("num_envs: 8\nrewardz: {}\n", "rewardz");
  fails_with("rewards: {waypont: 1.0}\n", "rewards.waypont");
  fails_with("dynamics: {mass: -1}\n", "dynamics.mass");
  fails_with("dtype: float16\n", "dtype");
  fails_with("domain_randomization: {mass: [1.5, 1.0]}\n", "domain_randomization.mass");
  fails_with("dynamics: {thrust_range: [0, 0.3]}\n", "cannot lift");
  fails_with("reference: {source: csv}\n", "csv");
  fails_with("rewards: {target_height: refrence}\n", "null or reference");
  fails_with("rewards: {waypoint_advance: always}\n", "passed or reached");
  fs::remove_all(dir);
}

TEST_CASE("reference.plan: the env plans its reference with options from its config", "[sim][env][config]") {
  // Defaults: the planner's own, with the env's obstacle filter (the same values), so nothing changes unless asked.
  const planning::PlanOptions d = reference_plan_options(NavEnvConfig{}), p;
  CHECK((d.drone_radius == p.drone_radius && d.margin == p.margin && d.v_max == p.v_max && d.a_max == p.a_max));
  CHECK((d.search.planner == p.search.planner && d.search.seed == p.search.seed));
  CHECK(d.field.resolution == p.field.resolution);
  CHECK((d.obstacles.min_opacity == p.obstacles.min_opacity && d.obstacles.max_scale == p.obstacles.max_scale));

  const NavEnvConfig c = parse_env(
      "reference:\n"
      "  plan: {v_max: 1.5, margin: 0.1, planner: bitstar, iterations: 500, pass_gate_centre: false,\n"
      "         resolution: 0.05, k_sigma: 2.5}\n"
      "obstacles: {min_opacity: 0.3}\n");
  const planning::PlanOptions o = reference_plan_options(c);
  CHECK(o.v_max == 1.5);
  CHECK(o.margin == 0.1);
  CHECK(o.search.planner == planning::PlannerKind::kBITstar);
  CHECK(o.search.iterations_per_leg == 500);
  CHECK(!o.pass_gate_centre);
  CHECK(o.field.resolution == 0.05);
  CHECK(o.obstacles.k_sigma == 2.5);
  CHECK(o.a_max == p.a_max);
  // The plan avoids what the env collides with: the env's `obstacles` filter, not a second one.
  CHECK(o.obstacles.min_opacity == 0.3);

  // experiments/ caches planned references by this key: any plan option or filter change must change it.
  CHECK(reference_plan_key(NavEnvConfig{}) == reference_plan_key(parse_env("reference: {plan: {v_max: 2.0}}")));
  CHECK(reference_plan_key(c) != reference_plan_key(NavEnvConfig{}));
  CHECK(reference_plan_key(parse_env("reference: {plan: {seed: 2}}")) != reference_plan_key(NavEnvConfig{}));
  CHECK(reference_plan_key(parse_env("obstacles: {max_scale: 1.0}")) != reference_plan_key(NavEnvConfig{}));

  // Bad values and unknown keys are refused with the file and the key.
  for (const auto& [yaml, needle] :
       {std::pair{"reference: {plan: {v_max: -1}}", "env.yaml: key 'reference.plan.v_max'"},
        {"reference: {plan: {vmax: 1.0}}", "unknown key 'reference.plan.vmax'"},
        {"reference: {plan: {planner: astar}}", "key 'reference.plan.planner': unknown planner 'astar'"},
        {"reference: {plan: {max_attempts: 2.5}}", "key 'reference.plan.max_attempts'"},
        {"reference: {plan: {pass_gate_centre: maybe}}", "key 'reference.plan.pass_gate_centre'"},
        {"obstacles: {min_scale: 3.0}", "min_scale must lie below max_scale"}}) {
    const std::string e = parse_error(yaml);
    INFO(yaml << " -> " << e);
    CHECK(e.find(needle) != std::string::npos);
  }
}

TEST_CASE("sim/nav_env_default.yaml lists exactly the built-in defaults", "[sim][env][config]") {
  const NavEnvConfig f = NavEnvConfig::load(std::string(GRADNAV_TEST_DATA_DIR) + "/../../sim/nav_env_default.yaml");
  const NavEnvConfig d;
  CHECK(f.scene == d.scene);
  CHECK(f.scene_cache_dir == d.scene_cache_dir);
  CHECK(f.num_envs == d.num_envs);
  CHECK(f.episode_length == d.episode_length);
  CHECK(f.seed == d.seed);
  CHECK(f.float64 == d.float64);
  CHECK(f.num_threads == d.num_threads);
  CHECK(f.render.enabled == d.render.enabled);
  CHECK(f.render.rgb == d.render.rgb);
  CHECK(f.render.width == d.render.width);
  CHECK(f.render.depth_max == d.render.depth_max);
  CHECK(f.reference.source == d.reference.source);
  CHECK(f.reference.csv == d.reference.csv);
  CHECK(f.reference.speed == d.reference.speed);
  CHECK(f.reference.position_gain == d.reference.position_gain);
  CHECK(f.start.position_range == d.start.position_range);
  CHECK(f.start.attitude_range == d.start.attitude_range);
  CHECK(f.start.velocity_range == d.start.velocity_range);
  CHECK(f.start.body_rate_range == d.start.body_rate_range);
  CHECK(f.observation_noise == d.observation_noise);
  const QuadConfig& a = f.dynamics;
  const QuadConfig& b = d.dynamics;
  CHECK(a.mass == b.mass);
  CHECK(a.max_thrust == b.max_thrust);
  CHECK(a.inertia == b.inertia);
  CHECK(a.rate_kp_over_inertia == b.rate_kp_over_inertia);
  CHECK(a.rate_kd_over_inertia.isApprox(b.rate_kd_over_inertia, 1e-15));
  CHECK(a.drag_coefficient == b.drag_coefficient);
  CHECK(a.drag_area == b.drag_area);
  CHECK(a.air_density == b.air_density);
  CHECK(a.body_rate_delay == b.body_rate_delay);
  CHECK(a.thrust_delay == b.thrust_delay);
  CHECK(a.thrust_noise_std == b.thrust_noise_std);
  CHECK(a.body_rate_noise_std == b.body_rate_noise_std);
  CHECK(a.max_body_rate == b.max_body_rate);
  CHECK(a.thrust_range.lo == b.thrust_range.lo);
  CHECK(a.thrust_range.hi == b.thrust_range.hi);
  const DomainRandomizationConfig& x = f.domain_randomization;
  const DomainRandomizationConfig& y = d.domain_randomization;
  CHECK(x.enabled == y.enabled);
  for (auto [u, v] : {std::pair{x.mass, y.mass}, {x.max_thrust, y.max_thrust}, {x.inertia_xy, y.inertia_xy},
                      {x.inertia_z, y.inertia_z}, {x.thrust_delay, y.thrust_delay},
                      {x.body_rate_delay, y.body_rate_delay}, {x.drag_coefficient, y.drag_coefficient}}) {
    CHECK(u.lo == v.lo);
    CHECK(u.hi == v.hi);
  }
  const RewardConfig& r = f.rewards;
  const RewardConfig& s = d.rewards;
  CHECK(r.survival == s.survival);
  CHECK(r.linear_velocity == s.linear_velocity);
  CHECK(r.pose == s.pose);
  CHECK(r.height == s.height);
  CHECK(r.action == s.action);
  CHECK(r.action_rate == s.action_rate);
  CHECK(r.smoothness == s.smoothness);
  CHECK(r.yaw_alignment == s.yaw_alignment);
  CHECK(r.waypoint == s.waypoint);
  CHECK(r.obstacle == s.obstacle);
  CHECK(r.out_of_map == s.out_of_map);
  CHECK(r.ref_tracking == s.ref_tracking);
  CHECK(r.obstacle_threshold == s.obstacle_threshold);
  CHECK(r.fov_deg == s.fov_deg);
  CHECK(r.has_target_height == s.has_target_height);
  CHECK(r.target_height_from_reference == s.target_height_from_reference);
  CHECK(r.velocity_eps == s.velocity_eps);
  CHECK(r.waypoint_advance_on_pass == s.waypoint_advance_on_pass);
  CHECK(f.termination.ceiling == d.termination.ceiling);
  CHECK(f.termination.floor == d.termination.floor);
  CHECK(f.termination.max_speed == d.termination.max_speed);
  CHECK(f.termination.out_of_map == d.termination.out_of_map);
  CHECK(f.termination.drone_radius == d.termination.drone_radius);
  CHECK(f.termination.collision == d.termination.collision);
  CHECK(f.success.waypoint_radius == d.success.waypoint_radius);
  CHECK(f.success.min_clearance == d.success.min_clearance);
  CHECK(f.success.end_on_goal == d.success.end_on_goal);
  CHECK(f.obstacles.min_opacity == d.obstacles.min_opacity);
  CHECK(f.obstacles.min_scale == d.obstacles.min_scale);
  CHECK(f.obstacles.max_scale == d.obstacles.max_scale);
  // Every reference.plan key: the file and the built-in defaults give the same cache key.
  CHECK(reference_plan_key(f) == reference_plan_key(d));
}

TEST_CASE("the reward's gradient w.r.t. the action matches finite differences (float64)", "[sim][env][gradients]") {
  NavEnvConfig c = small_config(3);
  c.float64 = true;
  c.render.enabled = false;
  c.observation_noise = 0.0;
  c.start.velocity_range = 1.0;
  c.start.body_rate_range = 0.3;
  // Mid-course, moving, near enough to the end wall for env 2's obstacle term to be active.
  auto start_state = [&](NavEnv& env) {
    QuadState s = placed(env, 0, Vector3d(3.0, 0.4, 1.4), 0.2, Vector3d(0.8, -0.2, 0.1));
    const QuadState s1 = placed(env, 1, Vector3d(8.5, 1.0, 1.1), -0.3, Vector3d(1.2, 0.5, -0.3));
    const QuadState s2 = placed(env, 2, end_wall_spot(env), 0.0, Vector3d(0.3, 0.0, 0.0));
    for (const QuadState* t : {&s1, &s2}) {
      const int i = t == &s1 ? 1 : 2;
      s.p_W[i] = t->p_W[i];
      s.v_W[i] = t->v_W[i];
      s.q_WB[i] = t->q_WB[i];
    }
    return s;
  };
  at::manual_seed(5);
  const at::Tensor a0 = at::rand({3, 4}, at::kDouble) * 1.2 - 0.6;
  auto reward_of = [&](const at::Tensor& a) {
    auto env = make_env(c);
    env->set_state(start_state(*env));
    return env->step(a).reward;
  };
  const at::Tensor a = a0.clone().requires_grad_(true);
  const at::Tensor r = reward_of(a);
  const double h = 1e-6;
  for (int i = 0; i < 3; ++i) {
    const at::Tensor g = torch::autograd::grad({r[i]}, {a}, {}, /*retain_graph=*/true)[0];
    for (int j = 0; j < 4; ++j) {
      at::Tensor ap = a0.clone(), am = a0.clone();
      ap[i][j] += h;
      am[i][j] -= h;
      const double fd = (reward_of(ap)[i].item<double>() - reward_of(am)[i].item<double>()) / (2 * h);
      INFO("env " << i << " action " << j);
      CHECK(g[i][j].item<double>() == Approx(fd).epsilon(1e-5).margin(1e-7));
      // Other envs' actions do not affect this env's reward.
      for (int k = 0; k < 3; ++k)
        if (k != i) CHECK(g[k][j].item<double>() == 0.0);
    }
  }
}

TEST_CASE("a reference-tracking controller flies long_traj_mid to success within the action limits", "[sim][env]") {
  NavEnvConfig c = small_config(6);
  c.render.enabled = false;
  c.reference.source = ReferenceConfig::Source::kPlan;  // planning/ in-process, as by default
  c.dynamics = QuadConfig{};                            // actuator noise on; dynamics randomized (paper eval)
  c.success.end_on_goal = true;
  c.episode_length = 400;
  auto env = make_env(c);
  std::vector<EpisodeSummary> done;
  for (int t = 0; t < c.episode_length && int(done.size()) < c.num_envs; ++t) {
    StepResult r = env->step(tracking_action(*env));
    for (const auto& e : r.finished)
      if (std::none_of(done.begin(), done.end(), [&](const EpisodeSummary& d) { return d.env == e.env; }))
        done.push_back(e);
  }
  int successes = 0;
  for (const auto& e : done) {
    INFO("env " << e.env << ": " << termination_name(e.reason) << " after " << e.length << " steps, "
                << e.waypoints_reached << "/" << e.num_waypoints << " waypoints, clearance " << e.min_clearance);
    CHECK(e.reason == Termination::kGoalReached);
    successes += e.success;
  }
  CHECK(int(done.size()) == c.num_envs);
  CHECK(successes == c.num_envs);
}
