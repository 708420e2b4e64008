// Rendering benchmark: frames per second for a batch of 128 first-person cameras along a scene's route, at
// 64x36 and 256x144, and time versus scene size. Prints Markdown tables with medians; not a test.
//   bench_render [--scene long_traj_mid] [--repeats 15] [--threads 0] [--batch 128] [--sizes 10000,100000,1000000]
//                [--resolutions 64x36,256x144]
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <ctime>

#include "core/allocator.h"
#include "core/conventions.h"
#include "render/rasterizer.h"
#include "render/scene_synth.h"
#include "render/splat_io.h"

using namespace gradnav;

namespace {

// 128 drone poses spread along the route with jitter, like a batch of training environments.
std::vector<Eigen::Isometry3d> route_cameras(const SceneSpec& spec, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  const auto route = spec.route_W();
  std::vector<Eigen::Isometry3d> poses;
  for (int i = 0; i < n; ++i) {
    const double s = double(i) / n * (route.size() - 1);
    const int k = std::min(int(s), int(route.size()) - 2);
    const double f = s - k;
    const Eigen::Vector3d p = (1 - f) * route[k] + f * route[k + 1] + 0.3 * Eigen::Vector3d(U(rng), U(rng), U(rng));
    const Eigen::Vector3d d = route[k + 1] - route[k];
    const double yaw = std::atan2(d.y(), d.x()) + 0.2 * U(rng);
    poses.push_back(pose_T_WB(p, quat_from_rpy(0.1 * U(rng), 0.1 * U(rng), yaw)) * default_camera_mount_T_BC());
  }
  return poses;
}

double cpu_ms() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

struct Timing {
  double wall_ms;  // median wall-clock time per batch
  double cpu_ms;   // median CPU time per batch, all threads together (robust to a busy machine)
};

Timing time_batches(const SplatRenderer& r, const PinholeCamera& cam, const std::vector<Eigen::Isometry3d>& poses,
                    int repeats, int threads) {
  RenderOptions opt;
  opt.num_threads = threads;
  ImageBatch out;
  r.render(cam, poses, &out, opt);  // warm-up: allocations, page faults
  std::vector<double> wall, cpu;
  for (int i = 0; i < repeats; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = cpu_ms();
    r.render(cam, poses, &out, opt);
    cpu.push_back(cpu_ms() - c0);
    wall.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(wall.begin(), wall.end());
  std::sort(cpu.begin(), cpu.end());
  return {wall[wall.size() / 2], cpu[cpu.size() / 2]};
}

}  // namespace

int main(int argc, char** argv) {
  gradnav::retain_freed_memory();
  std::string scene = "long_traj_mid";
  int repeats = 15, threads = 0, batch = 128;
  std::vector<int> sizes = {10000, 100000, 1000000};
  std::vector<std::pair<int, int>> resolutions = {{64, 36}, {256, 144}};
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--scene") scene = v;
    else if (k == "--repeats") repeats = std::stoi(v);
    else if (k == "--threads") threads = std::stoi(v);
    else if (k == "--batch") batch = std::stoi(v);
    else if (k == "--sizes") {
      sizes.clear();
      std::stringstream ss(v);
      for (std::string tok; std::getline(ss, tok, ',');) sizes.push_back(std::stoi(tok));
    } else if (k == "--resolutions") {  // e.g. 64x36,256x144
      resolutions.clear();
      std::stringstream ss(v);
      for (std::string tok; std::getline(ss, tok, ',');) {
        const auto x = tok.find('x');
        resolutions.emplace_back(std::stoi(tok.substr(0, x)), std::stoi(tok.substr(x + 1)));
      }
    } else {
      std::fprintf(stderr, "bench_render: unknown option %s\n", k.c_str());
      return 2;
    }
  }
  const int used_threads = threads > 0 ? threads : omp_get_max_threads();
  const SceneSpec spec = SceneSpec::load(resolve_scene(scene));
  const GaussianCloud cloud = spec.load_cloud_W();
  const SplatRenderer renderer(cloud);
  const auto poses = route_cameras(spec, batch, 1);
  std::printf("## bench_render: %s (%zu Gaussians), %d cameras, %d threads, median of %d\n\n", spec.name.c_str(),
              cloud.size(), batch, used_threads, repeats);
  std::printf("| resolution | ms per batch (wall) | frames/s | CPU ms per batch (all threads) |\n|---|---:|---:|---:|\n");
  for (const auto& wh : resolutions) {
    const PinholeCamera cam = PinholeCamera::paper_drone(wh.first, wh.second);
    const Timing t = time_batches(renderer, cam, poses, repeats, threads);
    std::printf("| %dx%d | %.1f | %.0f | %.1f |\n", wh.first, wh.second, t.wall_ms, batch / t.wall_ms * 1000.0,
                t.cpu_ms);
  }
  std::printf("\n## time vs scene size (%s synthesized at each size, 64x36, %d cameras)\n\n", scene.c_str(), batch);
  std::printf("| Gaussians | ms per batch (wall) | frames/s | CPU ms per batch |\n|---:|---:|---:|---:|\n");
  for (int n : sizes) {
    SynthOptions o;
    o.target_gaussians = n;
    const SynthScene s = synthesize_scene(scene, o);
    const SplatRenderer r(s.cloud);
    const PinholeCamera cam = PinholeCamera::paper_drone(64, 36);
    const Timing t = time_batches(r, cam, poses, std::max(3, repeats / 3), threads);
    std::printf("| %zu | %.1f | %.0f | %.1f |\n", s.cloud.size(), t.wall_ms, batch / t.wall_ms * 1000.0, t.cpu_ms);
  }
  return 0;
}
