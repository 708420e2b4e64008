// Simulation benchmark: env-steps per second of the navigation environment (sim/nav_env.h) with rendering, for
// 128 envs on long_traj_mid at the default 64x36 camera, with the per-stage breakdown of the step (the paper's
// simulation-time table: dynamics, rendering, collision check). Three modes:
//   forward (no autograd)      env.step under NoGradGuard, as in evaluation and PPO-style rollouts
//   forward (autograd)         env.step recording the graph, as in a SHAC rollout
//   forward + backward         a 32-step horizon rolled out through a small differentiable policy, then
//                              backward of the summed reward to the policy parameters (SHAC's actor loss)
// Prints Markdown tables; not a test.
//   bench_sim [--scene long_traj_mid] [--envs 128] [--steps 64] [--horizon 32] [--horizons 2] [--threads 0]
//             [--width 64 --height 36] [--reference plan|route] [--policy tracking|random]
//             [--spread 1|0]   (spread the envs along the course, or all at the start)
#include <malloc.h>
#include <time.h>

#include <chrono>
#include <map>
#include <optional>
#include <cstdio>
#include <string>
#include <thread>

#include <ATen/ATen.h>
#include <ATen/Parallel.h>

#include "sim/nav_env.h"
#include "sim/tracking_controller.h"

using namespace gradnav;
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

struct Row {
  std::string mode;
  double steps_per_s = 0, ms_per_step = 0, cpu_ms_per_step = 0, dyn = 0, render = 0, collision = 0, other = 0, backward = 0;
  int episodes_ended = 0;
};

void print_rows(const std::vector<Row>& rows, int envs) {
  std::printf("| mode | env-steps/s | ms per step (%d envs) | CPU ms per step | dynamics | rendering | collision/obstacle "
              "| other | backward |\n",
              envs);
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const Row& r : rows) {
    const double total = r.dyn + r.render + r.collision + r.other + r.backward;
    auto pct = [&](double x) { return total > 0 ? 100.0 * x / total : 0.0; };
    char back[64];
    if (r.backward > 0) std::snprintf(back, sizeof back, "%.1f ms (%.0f%%)", r.backward, pct(r.backward));
    else std::snprintf(back, sizeof back, "-");
    std::printf("| %s | %.0f | %.1f | %.1f | %.1f ms (%.0f%%) | %.1f ms (%.0f%%) | %.1f ms (%.0f%%) | %.1f ms (%.0f%%) | %s |\n",
                r.mode.c_str(), r.steps_per_s, r.ms_per_step, r.cpu_ms_per_step, r.dyn, pct(r.dyn), r.render, pct(r.render), r.collision,
                pct(r.collision), r.other, pct(r.other), back);
  }
}

}  // namespace

int main(int argc, char** argv) {
  // Big temporaries go back to the OS on every free by default; keeping them steadies timings (DESIGN §2).
  mallopt(M_MMAP_THRESHOLD, 256 * 1024 * 1024);
  mallopt(M_TRIM_THRESHOLD, 512 * 1024 * 1024);
  NavEnvConfig cfg;
  int steps = 64, horizon = 32, horizons = 2;
  std::string reference = "plan", policy_name = "tracking";
  bool spread_starts = true;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--scene") cfg.scene = v;
    else if (k == "--envs") cfg.num_envs = std::stoi(v);
    else if (k == "--steps") steps = std::stoi(v);
    else if (k == "--horizon") horizon = std::stoi(v);
    else if (k == "--horizons") horizons = std::stoi(v);
    else if (k == "--threads") cfg.num_threads = std::stoi(v);
    else if (k == "--width") cfg.render.width = std::stoi(v);
    else if (k == "--height") cfg.render.height = std::stoi(v);
    else if (k == "--reference") reference = v;
    else if (k == "--policy") policy_name = v;
    else if (k == "--spread") spread_starts = std::stoi(v) != 0;
    else {
      std::fprintf(stderr, "bench_sim: unknown option %s\n", k.c_str());
      return 2;
    }
  }
  if (reference == "route") cfg.reference.source = ReferenceConfig::Source::kRoute;
  else if (reference != "plan") {
    std::fprintf(stderr, "bench_sim: --reference must be plan or route\n");
    return 2;
  }
  if (policy_name != "tracking" && policy_name != "random") {
    std::fprintf(stderr, "bench_sim: --policy must be tracking or random\n");
    return 2;
  }
  if ((cfg.render.width == 0) != (cfg.render.height == 0)) {
    std::fprintf(stderr, "bench_sim: give both --width and --height\n");
    return 2;
  }

  const double t_build = now_s();
  NavEnv env(cfg);
  const double build_s = now_s() - t_build;
  NavEnvConfig cfg_norender = cfg;
  cfg_norender.render.enabled = false;
  NavEnv env_norender(cfg_norender);
  const int n = env.num_envs();
  at::manual_seed(0);
  BenchPolicy policy;
  policy.W = (at::randn({kObsDim, kActionDim}) * 0.1).requires_grad_(true);
  policy.tracking = policy_name == "tracking";
  policy.residual = policy.tracking ? 0.1 : 0.3;
  std::printf("## bench_sim: %s, %d envs, camera %dx%d, %d threads (LibTorch %d), %zu obstacle points\n\n",
              env.scene().name.c_str(), n, env.camera().width, env.camera().height,
              cfg.num_threads > 0 ? cfg.num_threads : int(std::thread::hardware_concurrency()), at::get_num_threads(),
              env.obstacles().size());
  std::printf("environment construction (scene load, KD-tree, reference planning): %.2f s\n\n", build_s);

  std::map<std::string, int> reasons;
  int ended = 0;

  // Like a training batch some way into training, the envs are spread along the course: env i starts on the
  // reference trajectory at fraction i / N of its duration, with the reference velocity (a fresh reset puts
  // every drone at the start, whose view down the whole room is the most expensive to render).
  auto spread = [&](NavEnv& e) -> Observation {
    e.reset();
    if (!spread_starts) return e.observation();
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
    ended += int(r.finished.size());
    for (const auto& e : r.finished) ++reasons[termination_name(e.reason)];
  };
  auto finish = [&](Row& r, NavEnv& e, double t0, double c0, int nsteps) {
    const double wall = now_s() - t0;
    const StepTimings& t = e.timings();
    r.cpu_ms_per_step = 1e3 * (cpu_s() - c0) / nsteps;
    r.steps_per_s = double(n) * nsteps / wall;
    r.ms_per_step = 1e3 * wall / nsteps;
    r.dyn = 1e3 * t.dynamics_s / nsteps;
    r.render = 1e3 * t.render_s / nsteps;
    r.collision = 1e3 * t.collision_s / nsteps;
    r.other = 1e3 * t.other_s / nsteps;
    r.episodes_ended = ended;
  };
  // Rollouts of `steps` steps; with autograd, detached every `horizon` steps.
  auto forward = [&](NavEnv& e, bool grad, const std::string& name) {
    std::optional<at::NoGradGuard> ng;
    if (!grad) ng.emplace();
    Observation o = spread(e);
    e.reset_timings();
    ended = 0;
    const double t0 = now_s(), c0 = cpu_s();
    for (int t = 0; t < steps; ++t) {
      if (grad && t % horizon == 0) {
        e.detach();
        o = e.observation();
      }
      StepResult r = e.step(policy(e, o.obs));
      count(r);
      o = r.next;
    }
    Row row{name};
    finish(row, e, t0, c0, steps);
    return row;
  };
  double grad_norm = 0.0;
  // SHAC-like: `horizons` horizons of `horizon` steps, each followed by backward of the mean reward.
  auto forward_backward = [&](NavEnv& e, const std::string& name) {
    Observation o = spread(e);
    e.reset_timings();
    ended = 0;
    double backward_s = 0.0;
    const double t0 = now_s(), c0 = cpu_s();
    for (int h = 0; h < horizons; ++h) {
      e.detach();
      o = e.observation();
      at::Tensor loss = at::zeros({}, at::kFloat);
      for (int t = 0; t < horizon; ++t) {
        StepResult r = e.step(policy(e, o.obs));
        count(r);
        loss = loss - r.reward.sum() / double(n * horizon);
        o = r.next;
      }
      const double b0 = now_s();
      if (policy.W.grad().defined()) policy.W.mutable_grad().zero_();
      loss.backward();
      backward_s += now_s() - b0;
      grad_norm = policy.W.grad().norm().item<double>();
    }
    const int nsteps = horizon * horizons;
    Row row{name};
    finish(row, e, t0, c0, nsteps);
    row.backward = 1e3 * backward_s / nsteps;
    return row;
  };

  {  // warm-up (allocations, page faults, thread pools)
    at::NoGradGuard ng;
    Observation o = env.reset();
    for (int t = 0; t < 4; ++t) o = env.step(policy(env, o.obs)).next;
  }
  const std::string fb = "forward + backward (horizon " + std::to_string(horizon) + ")";
  std::vector<Row> rows;
  rows.push_back(forward(env, false, "forward (no autograd)"));
  rows.push_back(forward(env, true, "forward (autograd)"));
  rows.push_back(forward_backward(env, fb));
  rows.push_back(forward(env_norender, false, "forward (no autograd), rendering off"));
  rows.push_back(forward_backward(env_norender, fb + ", rendering off"));
  print_rows(rows, n);
  std::printf("\nms columns are per env.step() of all %d envs (backward: per step of the horizon); CPU ms counts all "
              "threads. |dLoss/dW| = %.3g (finite gradients reached the policy).\n",
              n, grad_norm);
  std::printf("Policy: %s. Episode ends by reason, all runs:", policy.tracking ? "reference tracking + 0.1 random residual"
                                                                             : "hover + 0.3 random residual");
  if (reasons.empty()) std::printf(" none");
  for (const auto& [k, v] : reasons) std::printf(" %s %d;", k.c_str(), v);
  std::printf("\n");
  return 0;
}
