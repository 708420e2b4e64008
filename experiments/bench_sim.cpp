// Simulation benchmark: env-steps per second of the navigation environment (sim/nav_env.h) with rendering, for
// 128 envs on long_traj_mid at the default 64x36 camera, with the per-stage breakdown of the step (the paper's
// simulation-time table). The measurement and its modes are experiments/sim_timing.h, shared with
// `gradnav experiment sim-timing` (which also writes the table and a figure). Prints Markdown tables; not a test.
//   bench_sim [--scene long_traj_mid] [--envs 128] [--steps 64] [--horizon 32] [--horizons 2] [--threads 0]
//             [--width 64 --height 36] [--reference plan|route] [--policy tracking|random]
//             [--spread 1|0]   (spread the envs along the course, or all at the start)
#include <cstdio>
#include <string>

#include "core/allocator.h"
#include "experiments/sim_timing.h"

using namespace gradnav;

int main(int argc, char** argv) {
  retain_freed_memory();
  experiments::SimTimingOptions opt;
  sim::NavEnvConfig& cfg = opt.env;
  std::string reference = "plan", policy_name = "tracking";
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--scene") cfg.scene = v;
    else if (k == "--envs") cfg.num_envs = std::stoi(v);
    else if (k == "--steps") opt.steps = std::stoi(v);
    else if (k == "--horizon") opt.horizon = std::stoi(v);
    else if (k == "--horizons") opt.horizons = std::stoi(v);
    else if (k == "--threads") cfg.num_threads = std::stoi(v);
    else if (k == "--width") cfg.render.width = std::stoi(v);
    else if (k == "--height") cfg.render.height = std::stoi(v);
    else if (k == "--reference") reference = v;
    else if (k == "--policy") policy_name = v;
    else if (k == "--spread") opt.spread = std::stoi(v) != 0;
    else {
      std::fprintf(stderr, "bench_sim: unknown option %s\n", k.c_str());
      return 2;
    }
  }
  if (reference == "route") cfg.reference.source = sim::ReferenceConfig::Source::kRoute;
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
  opt.tracking = policy_name == "tracking";
  const experiments::SimTimingResult r = experiments::measure_sim_timing(opt);
  std::printf("## bench_sim: %s, %d envs, camera %dx%d, %d threads (LibTorch %d), %zu obstacle points\n\n",
              r.scene.c_str(), r.num_envs, r.width, r.height, r.threads, r.torch_threads, r.obstacle_points);
  std::printf("environment construction (scene load, KD-tree, reference planning): %.2f s\n\n", r.build_s);
  std::printf("%s", experiments::sim_timing_markdown(r).c_str());
  std::printf("\nms columns are per env.step() of all %d envs (backward: per step of the horizon); CPU ms counts all "
              "threads. |dLoss/dW| = %.3g (finite gradients reached the policy).\n",
              r.num_envs, r.grad_norm);
  std::printf("Policy: %s. Episode ends by reason, all runs:", r.policy.c_str());
  if (r.episode_ends.empty()) std::printf(" none");
  for (const auto& [k, v] : r.episode_ends) std::printf(" %s %d;", k.c_str(), v);
  std::printf("\n");
  return 0;
}
