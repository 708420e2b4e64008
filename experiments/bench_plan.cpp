// bench_plan: planning time per named scene, geometry / OMPL / Ceres separately (median of --runs runs), and a
// planner comparison on harder search problems (the named scenes flown start -> goal directly, and a slalom)
// with the straight-segment shortcut disabled, so every leg is searched by OMPL. Markdown out.
//   bench_plan [--runs 3] [--scenes gate_mid,long_traj_right] [--no-planners] [--iterations N]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "core/allocator.h"
#include "core/error.h"
#include "planning/planner.h"
#include "render/scene_synth.h"

using namespace gradnav;
using namespace gradnav::planning;

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : (v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]));
}

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Worst |ESDF - FCL| over random free points in the bounds.
double field_error(const PlanningScene& s, int n) {
  std::mt19937 rng(11);
  const auto& b = s.spec.bounds_W;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double worst = 0.0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d p = b.min() + (b.max() - b.min()).cwiseProduct(Eigen::Vector3d(u(rng), u(rng), u(rng)));
    const double fcl = s.world->clearance(p, 0.0);
    if (fcl > 0.0) worst = std::max(worst, std::abs(s.field.distance(p) - fcl));
  }
  return worst;
}

// A slalom: a 12 m corridor cut by three walls whose 0.9 m holes alternate sides and heights, so every
// straight start-goal segment is blocked and the planner must thread the holes.
SynthScene slalom_scene() {
  SynthScene s;
  s.spec.name = "slalom";
  s.spec.bounds_W = Eigen::AlignedBox3d(Eigen::Vector3d(0, -1.5, 0), Eigen::Vector3d(12, 1.5, 2.5));
  s.spec.start_W = {1, 0, 1.2};
  s.spec.goal_W = {11, 0, 1.2};
  auto panel = [&](Eigen::Vector3f lo, Eigen::Vector3f hi, const Eigen::Vector3f* hole) {
    const float sp = 0.2f;
    int normal = 0;
    for (int a = 0; a < 3; ++a)
      if (hi[a] - lo[a] < 1e-6f) normal = a;
    Eigen::Vector3i n;
    for (int a = 0; a < 3; ++a) n[a] = a == normal ? 0 : int(std::ceil((hi[a] - lo[a]) / sp));
    for (int i = 0; i <= n.x(); ++i)
      for (int j = 0; j <= n.y(); ++j)
        for (int k = 0; k <= n.z(); ++k) {
          const int idx[3] = {i, j, k};
          Eigen::Vector3f p;
          for (int a = 0; a < 3; ++a) p[a] = n[a] == 0 ? lo[a] : lo[a] + (hi[a] - lo[a]) * idx[a] / n[a];
          if (hole && std::abs(p.y() - hole->y()) < 0.45f + sp && std::abs(p.z() - hole->z()) < 0.45f + sp) continue;
          Eigen::Vector3f sc = Eigen::Vector3f::Constant(sp / 2);
          sc[normal] = 0.01f;
          s.cloud.add(p, sc, Eigen::Quaternionf::Identity(), 0.9f, Eigen::Vector3f(0.5f, 0.5f, 0.5f));
        }
  };
  const Eigen::Vector3f lo(0, -1.5f, 0), hi(12, 1.5f, 2.5f);
  panel(lo, {hi.x(), hi.y(), lo.z()}, nullptr);
  panel({lo.x(), lo.y(), hi.z()}, hi, nullptr);
  panel(lo, {hi.x(), lo.y(), hi.z()}, nullptr);
  panel({lo.x(), hi.y(), lo.z()}, hi, nullptr);
  const Eigen::Vector3f holes[3] = {{3, 0.8f, 0.8f}, {6, -0.8f, 1.7f}, {9, 0.8f, 1.2f}};
  for (const auto& h : holes) panel({h.x(), lo.y(), lo.z()}, {h.x(), hi.y(), hi.z()}, &h);
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  gradnav::retain_freed_memory();
  int runs = 3;
  bool planners = true;
  unsigned iterations = 0;  // 0: each planner's default budget
  std::vector<std::string> scenes = named_scene_names();
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--runs") && i + 1 < argc) runs = std::max(1, std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--no-planners")) planners = false;
    else if (!std::strcmp(argv[i], "--iterations") && i + 1 < argc) iterations = unsigned(std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--scenes") && i + 1 < argc) {
      scenes.clear();
      std::stringstream ss(argv[++i]);
      for (std::string s; std::getline(ss, s, ',');) scenes.push_back(s);
    } else {
      std::fprintf(stderr, "usage: bench_plan [--runs N] [--scenes a,b] [--no-planners] [--iterations N]\n");
      return 2;
    }
  }
  try {
    const PlanOptions defaults;
    std::printf("## Planning time per named scene (median of %d runs; default planner %s)\n\n", runs,
                planner_kind_name(defaults.search.planner).c_str());
    std::printf("| scene | Gaussians | obstacles | geometry s (obstacles + FCL + ESDF) | ESDF s | OMPL s (legs searched) | "
                "Ceres s | validate s | plan s (OMPL + Ceres + validate) | path m | trajectory s | max ESDF-FCL error m |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    std::vector<std::pair<std::string, std::unique_ptr<PlanningScene>>> built;
    for (const std::string& name : scenes) {
      const SynthScene synth = synthesize_scene(name);
      std::vector<double> geo, esdf, search, opt, val, total;
      PlanResult last;
      std::unique_ptr<PlanningScene> scene;
      for (int r = 0; r < runs; ++r) {
        auto t0 = std::chrono::steady_clock::now();
        scene = std::make_unique<PlanningScene>(build_planning_scene(synth.spec, synth.cloud, defaults));
        geo.push_back(since(t0));
        esdf.push_back(scene->seconds_field);
        last = plan_reference(*scene, defaults);
        search.push_back(last.seconds_search);
        opt.push_back(last.seconds_optimize);
        val.push_back(last.seconds_validate);
        total.push_back(last.seconds_search + last.seconds_optimize + last.seconds_validate);
      }
      std::printf("| %s | %zu | %zu | %.3f | %.3f | %.4f (%d/%zu) | %.3f | %.3f | %.3f | %.2f | %.2f | %.3f |\n",
                  name.c_str(), synth.cloud.size(), scene->obstacles.size(), median(geo), median(esdf), median(search),
                  last.path.legs_planned, last.route_W.size() - 1, median(opt), median(val), median(total),
                  polyline_length(last.path.path_W), last.trajectory.duration(), field_error(*scene, 2000));
      std::fflush(stdout);
      built.emplace_back(name, std::move(scene));
    }
    if (!planners) return 0;
    {
      // Harder search problems: the named scenes flown start -> goal directly (no waypoints, no gate), and the
      // slalom, where no straight segment is free.
      std::vector<std::pair<std::string, std::unique_ptr<PlanningScene>>> direct;
      for (const std::string& name : scenes) {
        SynthScene synth = synthesize_scene(name);
        synth.spec.waypoints_W.clear();
        synth.spec.gate.reset();
        direct.emplace_back(name + " (direct)", std::make_unique<PlanningScene>(build_planning_scene(synth.spec, synth.cloud, defaults)));
      }
      const SynthScene slalom = slalom_scene();
      direct.emplace_back("slalom", std::make_unique<PlanningScene>(build_planning_scene(slalom.spec, slalom.cloud, defaults)));
      built = std::move(direct);  // the scenes with waypoints have only straight-feasible legs
    }
    std::printf("\n## OMPL planners on search problems: start -> goal directly, every leg searched (median of %d seeds)\n\n", runs);
    std::printf("| planner | scene | OMPL s | path m | plan s (OMPL + Ceres + validate) | solved |\n|---|---|---|---|---|---|\n");
    for (PlannerKind kind : {PlannerKind::kRRTstar, PlannerKind::kInformedRRTstar, PlannerKind::kBITstar}) {
      std::vector<double> all_search, all_len;
      int solved_all = 0, tried_all = 0;
      for (auto& [name, scene] : built) {
        PlanOptions o = defaults;
        o.search.planner = kind;
        o.search.try_straight_first = false;
        if (iterations) o.search.iterations_per_leg = iterations;
        std::vector<double> search, len, total;
        int solved = 0;
        for (int r = 0; r < runs; ++r) {
          o.search.seed = 1 + r;
          try {
            const PlanResult res = plan_reference(*scene, o);
            search.push_back(res.seconds_search);
            len.push_back(polyline_length(res.path.path_W));
            total.push_back(res.seconds_search + res.seconds_optimize + res.seconds_validate);
            ++solved;
          } catch (const Error& e) {
            std::fprintf(stderr, "%s / %s: %s\n", planner_kind_name(kind).c_str(), name.c_str(), e.what());
          }
        }
        std::printf("| %s | %s | %.3f | %.2f | %.3f | %d/%d |\n", planner_kind_name(kind).c_str(), name.c_str(),
                    median(search), median(len), median(total), solved, runs);
        std::fflush(stdout);
        all_search.insert(all_search.end(), search.begin(), search.end());
        all_len.insert(all_len.end(), len.begin(), len.end());
        solved_all += solved;
        tried_all += runs;
      }
      std::printf("| **%s** | all | %.3f | %.2f | | %d/%d |\n", planner_kind_name(kind).c_str(), median(all_search),
                  median(all_len), solved_all, tried_all);
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_plan: %s\n", e.what());
    return 2;
  }
  return 0;
}
