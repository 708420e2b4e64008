#include "experiments/sim_timing.h"

#include <time.h>

#include <chrono>
#include <cstdio>
#include <optional>
#include <thread>

#include <ATen/ATen.h>
#include <ATen/Parallel.h>

#include "sim/nav_env.h"
#include "sim/tracking_controller.h"

namespace gradnav::experiments {

using namespace gradnav::sim;

namespace {

double cpu_s() {  // process CPU time, all threads: robust to a busy machine
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The benchmark's policy: the scripted reference-tracking controller (so the drones fly the course and see
// what a trained policy sees), plus a small differentiable residual 0.1 tanh(o W), so that the backward pass
// reaches parameters through every step like SHAC's actor loss. `--policy random` replaces the controller by
// hover plus a larger random residual (drones wander and crash).
struct BenchPolicy {
  at::Tensor W;
  bool tracking = true;
  double residual = 0.1;
  at::Tensor operator()(NavEnv& env, const at::Tensor& obs) const {
    const at::Tensor o = (obs - obs.mean(0, true)) / (obs.std(0, true, true) + 1e-3);
    at::Tensor base;
    if (tracking) {
      base = tracking_action(env);
    } else {
      const at::Tensor c = env.params().hover_thrust();
      base = env.dynamics().action_from_command(at::cat({at::zeros({env.num_envs(), 3}, c.options()), c}, 1));
    }
    return (base.to(obs.scalar_type()) + residual * at::tanh(at::matmul(o, W))).clamp(-1.0, 1.0);
  }
};

}  // namespace

SimTimingResult measure_sim_timing(const SimTimingOptions& opt) {
  SimTimingResult res;
  const NavEnvConfig& cfg = opt.env;
  const double t_build = now_s();
  NavEnv env(cfg);
  res.build_s = now_s() - t_build;
  std::optional<NavEnv> env_norender;
  if (opt.with_no_render) {
    NavEnvConfig c = cfg;
    c.render.enabled = false;
    env_norender.emplace(c);
  }
  const int n = env.num_envs();
  res.scene = env.scene().name;
  res.num_envs = n;
  res.width = env.camera().width;
  res.height = env.camera().height;
  res.threads = cfg.num_threads > 0 ? cfg.num_threads : int(std::thread::hardware_concurrency());
  res.torch_threads = at::get_num_threads();
  res.obstacle_points = env.obstacles().size();

  at::manual_seed(0);
  BenchPolicy policy;
  policy.W = (at::randn({kObsDim, kActionDim}) * 0.1).requires_grad_(true);
  policy.tracking = opt.tracking;
  policy.residual = policy.tracking ? 0.1 : 0.3;
  res.policy = policy.tracking ? "reference tracking + 0.1 random residual" : "hover + 0.3 random residual";

  const int fb_steps = opt.horizon * opt.horizons;
  const int total = 2 * opt.steps + fb_steps + (opt.with_no_render ? opt.steps + fb_steps : 0);
  int done_steps = 0;
  auto tick = [&] {
    ++done_steps;
    if (opt.progress) opt.progress(done_steps, total);
  };

  // Like a training batch some way into training, the envs are spread along the course: env i starts on the
  // reference trajectory at fraction i / N of its duration, with the reference velocity (a fresh reset puts
  // every drone at the start, whose view down the whole room is the most expensive to render).
  auto spread = [&](NavEnv& e) -> Observation {
    e.reset();
    if (!opt.spread) return e.observation();
    QuadState s = e.state().detached();
    const auto& ref = e.reference().samples;
    std::vector<double> p(3 * n), v(3 * n);
    for (int i = 0; i < n; ++i) {
      const auto& r = ref[std::size_t(double(i) / n * (ref.size() - 1))];
      for (int a = 0; a < 3; ++a) {
        p[3 * i + a] = r.p_W[a];
        v[3 * i + a] = r.v_W[a];
      }
    }
    const auto dt = s.p_W.scalar_type();
    s.p_W = at::from_blob(p.data(), {n, 3}, at::kDouble).to(dt).clone();
    s.v_W = at::from_blob(v.data(), {n, 3}, at::kDouble).to(dt).clone();
    s.q_WB = at::tensor({1.0, 0.0, 0.0, 0.0}, at::kDouble).to(dt).repeat({n, 1});
    s.omega_B = at::zeros_like(s.omega_B);
    return e.set_state(s);
  };
  auto count = [&](const StepResult& r) {
    for (const auto& e : r.finished) ++res.episode_ends[termination_name(e.reason)];
  };
  auto finish = [&](SimTimingRow& r, NavEnv& e, double t0, double c0, int nsteps) {
    const double wall = now_s() - t0;
    const StepTimings& t = e.timings();
    r.cpu_ms_per_step = 1e3 * (cpu_s() - c0) / nsteps;
    r.steps_per_s = double(n) * nsteps / wall;
    r.ms_per_step = 1e3 * wall / nsteps;
    r.dynamics_ms = 1e3 * t.dynamics_s / nsteps;
    r.render_ms = 1e3 * t.render_s / nsteps;
    r.collision_ms = 1e3 * t.collision_s / nsteps;
    r.other_ms = 1e3 * t.other_s / nsteps;
    r.rendering = &e == &env;
  };
  // Rollouts of `steps` steps; with autograd, detached every `horizon` steps.
  auto forward = [&](NavEnv& e, bool grad, const std::string& name) {
    std::optional<at::NoGradGuard> ng;
    if (!grad) ng.emplace();
    Observation o = spread(e);
    e.reset_timings();
    const double t0 = now_s(), c0 = cpu_s();
    for (int t = 0; t < opt.steps; ++t) {
      if (grad && t % opt.horizon == 0) {
        e.detach();
        o = e.observation();
      }
      StepResult r = e.step(policy(e, o.obs));
      count(r);
      o = r.next;
      tick();
    }
    SimTimingRow row{name};
    finish(row, e, t0, c0, opt.steps);
    return row;
  };
  // SHAC-like: `horizons` horizons of `horizon` steps, each followed by backward of the mean reward.
  auto forward_backward = [&](NavEnv& e, const std::string& name) {
    Observation o = spread(e);
    e.reset_timings();
    double backward_s = 0.0;
    const double t0 = now_s(), c0 = cpu_s();
    for (int h = 0; h < opt.horizons; ++h) {
      e.detach();
      o = e.observation();
      at::Tensor loss = at::zeros({}, at::kFloat);
      for (int t = 0; t < opt.horizon; ++t) {
        StepResult r = e.step(policy(e, o.obs));
        count(r);
        loss = loss - r.reward.sum() / double(n * opt.horizon);
        o = r.next;
        tick();
      }
      const double b0 = now_s();
      if (policy.W.grad().defined()) policy.W.mutable_grad().zero_();
      loss.backward();
      backward_s += now_s() - b0;
      res.grad_norm = policy.W.grad().norm().item<double>();
    }
    SimTimingRow row{name};
    finish(row, e, t0, c0, fb_steps);
    row.backward_ms = 1e3 * backward_s / fb_steps;
    return row;
  };

  {  // warm-up (allocations, page faults, thread pools)
    at::NoGradGuard ng;
    Observation o = env.reset();
    for (int t = 0; t < 4; ++t) o = env.step(policy(env, o.obs)).next;
  }
  const std::string fb = "forward + backward (horizon " + std::to_string(opt.horizon) + ")";
  res.rows.push_back(forward(env, false, "forward (no autograd)"));
  res.rows.push_back(forward(env, true, "forward (autograd)"));
  res.rows.push_back(forward_backward(env, fb));
  if (env_norender) {
    res.rows.push_back(forward(*env_norender, false, "forward (no autograd), rendering off"));
    res.rows.push_back(forward_backward(*env_norender, fb + ", rendering off"));
  }
  return res;
}

std::string sim_timing_markdown(const SimTimingResult& res) {
  std::string s;
  char b[512];
  std::snprintf(b, sizeof b,
                "| mode | env-steps/s | ms per step (%d envs) | CPU ms per step | dynamics | rendering | "
                "collision/obstacle | other | backward |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|\n",
                res.num_envs);
  s += b;
  for (const SimTimingRow& r : res.rows) {
    const double total = r.total_ms();
    auto pct = [&](double x) { return total > 0 ? 100.0 * x / total : 0.0; };
    char back[64];
    if (r.backward_ms > 0) std::snprintf(back, sizeof back, "%.1f ms (%.0f%%)", r.backward_ms, pct(r.backward_ms));
    else std::snprintf(back, sizeof back, "-");
    std::snprintf(b, sizeof b,
                  "| %s | %.0f | %.1f | %.1f | %.1f ms (%.0f%%) | %.1f ms (%.0f%%) | %.1f ms (%.0f%%) | %.1f ms (%.0f%%) "
                  "| %s |\n",
                  r.mode.c_str(), r.steps_per_s, r.ms_per_step, r.cpu_ms_per_step, r.dynamics_ms, pct(r.dynamics_ms),
                  r.render_ms, pct(r.render_ms), r.collision_ms, pct(r.collision_ms), r.other_ms, pct(r.other_ms),
                  back);
    s += b;
  }
  return s;
}

}  // namespace gradnav::experiments
