// gradnav experiment sim-timing: the paper's simulation-time table (Sec. III-A, "computation time consumption
// ratio" of the hybrid simulator per step: dynamics 33.5 %, 3DGS rendering 55.7 %, collision check 10.8 %) measured
// on this machine with experiments/sim_timing.h. Writes <out>/table.md, table.csv, breakdown.png, config.yaml.
//   --budget tiny:  8 envs, 4 steps per mode, horizon 4 (a few seconds; the CI smoke test)
//   --budget small (default) and paper: the paper's 128 envs at the named scenes' 64x36 camera, 64 steps per mode,
//            2 horizons of 32 for forward + backward (~15 s on the 2-core machine; the measurement is the same
//            scale as the paper's, so both budgets are one)
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <unistd.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "experiments/cli_learn_util.h"
#include "experiments/experiment_programs.h"
#include "experiments/sim_timing.h"

namespace gradnav::cli {

namespace {

namespace fs = std::filesystem;
using experiments::SimTimingResult;
using experiments::SimTimingRow;

struct Share {
  double dynamics, rendering, collision;  // % of dynamics + rendering + collision (the paper's three items)
};
constexpr Share kPaper{33.5, 55.7, 10.8};

// The budgets, as --budget's help lists them. smoke: 4 steps per mode and one horizon of 4 (the CI smoke test).
struct Budget {
  const char* name;
  const char* note;
  int envs;
  bool smoke;
};
const Budget kBudgets[] = {{"tiny", "CI smoke test", 8, true},
                           {"small", "default, 128 envs", 128, false},
                           {"paper", "same as small", 128, false}};

std::string budget_help() {  // "tiny (CI smoke test) | small (...) | paper (...)"
  std::string h;
  for (const Budget& b : kBudgets) h += (h.empty() ? "" : " | ") + std::string(b.name) + " (" + b.note + ")";
  return h;
}

const Budget& find_budget(const std::string& name) {  // throws "--budget: expected tiny, small or paper, got '..'"
  std::string names;
  for (std::size_t i = 0; i < std::size(kBudgets); ++i) {
    if (kBudgets[i].name == name) return kBudgets[i];
    names += std::string(i == 0 ? "" : i + 1 < std::size(kBudgets) ? ", " : " or ") + kBudgets[i].name;
  }
  throw Error("--budget: expected " + names + ", got '" + name + "'");
}

Share three_item_share(const SimTimingRow& r) {
  const double s = r.dynamics_ms + r.render_ms + r.collision_ms;
  if (s <= 0) return {0, 0, 0};
  return {100 * r.dynamics_ms / s, 100 * r.render_ms / s, 100 * r.collision_ms / s};
}

// Horizontal stacked bars: the paper's ratios and ours (forward with autograd, the SHAC rollout step).
void breakdown_figure(const std::string& path, const std::vector<std::pair<std::string, Share>>& bars) {
  const int W = 900, L = 260, R = 30, T = 50, bar_h = 40, gap = 25;
  const int H = T + int(bars.size()) * (bar_h + gap) + 60;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Scalar col[3] = {cv::Scalar(180, 119, 31), cv::Scalar(14, 127, 255), cv::Scalar(44, 160, 44)};
  const char* names[3] = {"dynamics", "3DGS rendering", "collision check"};
  auto put = [&](const std::string& s, cv::Point p, cv::Scalar c, double sc = 0.5) {
    cv::putText(img, s, p, cv::FONT_HERSHEY_SIMPLEX, sc, c, 1, cv::LINE_AA);
  };
  put("Share of the simulator step (dynamics + rendering + collision = 100 %)", {20, 28}, cv::Scalar(0, 0, 0), 0.55);
  for (std::size_t b = 0; b < bars.size(); ++b) {
    const int y = T + int(b) * (bar_h + gap);
    put(bars[b].first, {20, y + bar_h / 2 + 5}, cv::Scalar(0, 0, 0));
    const double v[3] = {bars[b].second.dynamics, bars[b].second.rendering, bars[b].second.collision};
    double x = L;
    for (int k = 0; k < 3; ++k) {
      const double w = v[k] / 100.0 * (W - L - R);
      cv::rectangle(img, cv::Point(int(x), y), cv::Point(int(x + w), y + bar_h), col[k], cv::FILLED);
      if (w > 38) {
        char s[16];
        std::snprintf(s, sizeof s, "%.1f%%", v[k]);
        put(s, {int(x) + 4, y + bar_h / 2 + 5}, cv::Scalar(255, 255, 255), 0.45);
      }
      x += w;
    }
  }
  int lx = L;
  for (int k = 0; k < 3; ++k) {
    cv::rectangle(img, cv::Point(lx, H - 40), cv::Point(lx + 18, H - 22), col[k], cv::FILLED);
    put(names[k], {lx + 24, H - 26}, cv::Scalar(0, 0, 0));
    lx += 190;
  }
  cv::imwrite(path, img);
}

}  // namespace

void register_sim_timing(CLI::App& parent) {
  struct Args {
    std::string budget = "small", scene = "long_traj_mid", out;
    int envs = 0, threads = 0;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = parent.add_subcommand(
      "sim-timing", "The paper's simulation-time table: % of the step in dynamics, rendering, collision (128 envs)");
  cmd->add_option("--budget", a->budget, budget_help());
  cmd->add_option("--scene", a->scene, "Named scene or scene YAML (default long_traj_mid)");
  cmd->add_option("--envs", a->envs, "Override the number of envs");
  cmd->add_option("--threads", a->threads, "Renderer/LibTorch threads (default 0 = all cores)");
  cmd->add_option("-o,--out", a->out, "Output folder (default results/sim-timing/<budget>)");
  cmd->callback([a] {
    experiments::SimTimingOptions opt;
    const Budget& budget = find_budget(a->budget);
    opt.env.num_envs = budget.envs;
    if (budget.smoke) {
      opt.steps = 4;
      opt.horizon = 4;
      opt.horizons = 1;
    }
    if (a->envs < 0) throw Error("--envs: must be positive, got " + std::to_string(a->envs));
    if (a->envs > 0) opt.env.num_envs = a->envs;
    opt.env.scene = a->scene;
    opt.env.num_threads = a->threads;
    const std::string out = a->out.empty() ? "results/sim-timing/" + a->budget : a->out;
    fs::create_directories(out);
    const bool tty = isatty(fileno(stdout));
    opt.progress = [tty](int done, int total) {
      if (!tty) return;
      const int width = 24, filled = width * done / total;
      std::printf("\r[%s%s] step %d/%d\x1b[K", std::string(filled, '#').c_str(), std::string(width - filled, '.').c_str(),
                  done, total);
      std::fflush(stdout);
    };
    const SimTimingResult r = experiments::measure_sim_timing(opt);
    if (tty) std::printf("\n");

    const SimTimingRow& fwd = r.rows.at(1);  // forward (autograd): the SHAC rollout step
    const SimTimingRow& fb = r.rows.at(2);
    const Share s_fwd = three_item_share(fwd), s_fb = three_item_share(fb);
    std::ostringstream md, csv, cfg;
    char b[512];
    md << "# Simulation-time breakdown (paper Sec. III-A table)\n\n";
    std::snprintf(b, sizeof b,
                  "Scene %s, %d envs, camera %dx%d, %d threads (LibTorch %d), %zu obstacle points; policy: %s. "
                  "Environment construction %.2f s.\n\n",
                  r.scene.c_str(), r.num_envs, r.width, r.height, r.threads, r.torch_threads, r.obstacle_points,
                  r.policy.c_str(), r.build_s);
    md << b;
    md << "| item | paper (%) | ours, forward with autograd (%) | ours, forward + backward (%) | ours, forward (ms per "
          "step) |\n|---|---:|---:|---:|---:|\n";
    const char* names[3] = {"Diff. dynamics sim.", "3DGS rendering", "Collision check"};
    const double paper[3] = {kPaper.dynamics, kPaper.rendering, kPaper.collision};
    const double ours[3] = {s_fwd.dynamics, s_fwd.rendering, s_fwd.collision};
    const double ours_fb[3] = {s_fb.dynamics, s_fb.rendering, s_fb.collision};
    const double ms[3] = {fwd.dynamics_ms, fwd.render_ms, fwd.collision_ms};
    csv << "item,paper_pct,forward_autograd_pct,forward_backward_pct,forward_ms_per_step\n";
    for (int k = 0; k < 3; ++k) {
      std::snprintf(b, sizeof b, "| %s | %.1f | %.1f | %.1f | %.2f |\n", names[k], paper[k], ours[k], ours_fb[k], ms[k]);
      md << b;
      std::snprintf(b, sizeof b, "%s,%.1f,%.2f,%.2f,%.3f\n", names[k], paper[k], ours[k], ours_fb[k], ms[k]);
      csv << b;
    }
    std::snprintf(b, sizeof b,
                  "\nThe three items are normalized to 100 %% as in the paper. Not in them: rewards, observations and "
                  "resets (%.2f ms per step forward) and, for forward + backward, the backward pass (%.2f ms per "
                  "step).\n\nAll modes (ms per env.step() of all %d envs; %% of the row's total):\n\n",
                  fwd.other_ms, fb.backward_ms, r.num_envs);
    md << b << experiments::sim_timing_markdown(r);
    md << "\n![breakdown](breakdown.png)\n";
    cfg << "budget: " << a->budget << "\nscene: " << a->scene << "\nnum_envs: " << r.num_envs << "\nthreads: " << a->threads
        << "\nsteps: " << opt.steps << "\nhorizon: " << opt.horizon << "\nhorizons: " << opt.horizons
        << "\nspread: " << (opt.spread ? "true" : "false") << "\n";
    write_text_atomic(out + "/table.md", md.str());
    write_text_atomic(out + "/table.csv", csv.str());
    write_text_atomic(out + "/config.yaml", cfg.str());
    breakdown_figure(out + "/breakdown.png", {{"paper (GPU)", kPaper},
                                              {"ours, forward (autograd)", s_fwd},
                                              {"ours, forward + backward", s_fb}});
    std::printf("%s\nwritten to %s/ (table.md, table.csv, breakdown.png, config.yaml)\n", md.str().c_str(), out.c_str());
  });
}

}  // namespace gradnav::cli
