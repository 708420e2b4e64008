// gradnav experiment algorithms: the paper's training-efficiency benchmark (Sec. IV-A, algorithm-benchmark figure).
// Trains GRaD-Nav (learn/shac.h), BPTT (learn/bptt.h) and PPO (learn/ppo.h) under the same sample budget (env steps),
// each once per training seed (--seeds, default 1,2), and writes <out>/table.md, table.csv, levels.csv,
// reward_vs_steps.png, reward_vs_time.png, configs/ and runs/<algorithm>_seed<k>/ (the run folder of `gradnav
// train`: metrics.csv, checkpoints, summary.yaml, eval/). Resumable and shardable as every experiment program
// (experiments/exp_common.h): the same command again skips finished trainings and continues an interrupted one.
//   --budget small (default): the navigation task on --scene (long_traj_mid) with the CPU-sized default config
//            (experiments/configs/default.yaml: 32 envs, 64x36 images, the paper's networks, validation) for all
//            three; 6.1e5 env steps each (the default training's 600 x 32 x 32), BPTT with the full-episode horizon
//            (600 steps, the paper's BPTT column), PPO with learn/ppo.h's defaults (the paper's PPO keys).
//   --budget small --task hover: the state-only hover task (learn/hover_env.h, no rendering), 2e5 steps each.
//   --budget tiny: the CI smoke test (64 env steps, 4 envs, horizon 8).
//   --budget paper: the navigation task with the paper's table (experiments/configs/paper.yaml, bptt.yaml,
//            ppo.yaml) and 1e7 env steps per algorithm (the paper's PPO budget) - GPU-scale, not for this machine.
// Reward levels for the table: fractions of the way from the lowest first reading to the best final mean return of
// any training (mean return = mean over the last 100 finished training episodes).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "experiments/cli_learn_util.h"
#include "experiments/commands.h"
#include "experiments/exp_common.h"
#include "experiments/experiment_programs.h"
#include "experiments/run_lib.h"
#include "learn/bptt.h"
#include "learn/evaluate.h"
#include "learn/hover_env.h"
#include "learn/ppo.h"
#include "learn/shac.h"
#include "learn/train_config.h"

namespace gradnav::cli {

namespace {

namespace fs = std::filesystem;
using learn::EpochStats;
using learn::TrainConfig;


// The small budget: the hover task, the paper's networks, CPU-sized learning rates (as experiments/configs/
// default.yaml), one set of shared keys so only the algorithm differs.
const char* kSmallCommon = R"(task: hover
seed: 1
num_threads: 1
gamma: 0.99
lambda: 0.95
lpf: 0.5
obs_rms: true
actor: {units: [512, 256, 128], lr: 1.0e-3, log_std_init: -1.0}
critic: {units: [512, 256, 128], lr: 1.0e-3, iterations: 8, num_batch: 4, target_alpha: 0.2}
cenet: {enabled: true, history: 5, latent: 16, encoder_units: [256, 256, 256], decoder_units: [32, 64, 128, 256],
        kl_weight: 1.0, lr: 5.0e-4, weight_decay: 1.0e-2, iterations: 1}
optim: {betas: [0.7, 0.95], weight_decay: 5.0e-3, grad_norm: 1.0, lr_schedule: cosine, lr_min: 1.0e-5}
eval: {num_envs: 32, seed: 1000}
hover: {num_envs: 32, episode_length: 100, seed: 1}
)";

struct Row {
  int iteration = 0;
  int64_t steps = 0;
  double wall = 0, ret = 0, success = 0, step_reward = 0;
  int episodes = 0;
};

// The algorithms compared, in their order of training and in the curves: the --only key, the label, the name in
// the help of --<key>-config, the curve colour, the small budget's own keys (over kSmallCommon) and the paper
// budget's config.
struct AlgoSpec {
  const char* key;
  const char* label;
  const char* config_name;
  cv::Scalar color;
  const char* small_keys;
  const char* paper_file;
};
const AlgoSpec kAlgoSpecs[] = {
    {"shac", "GRaD-Nav (SHAC)", "GRaD-Nav", cv::Scalar(200, 80, 0), "horizon: 32\n", "experiments/configs/paper.yaml"},
    {"bptt", "BPTT", "BPTT", cv::Scalar(0, 140, 0), "horizon: 100\n", "experiments/configs/bptt.yaml"},
    {"ppo", "PPO", "PPO", cv::Scalar(0, 0, 210),
     "horizon: 32\nppo: {clip: 0.1, entropy_coef: 1.0e-3, value_coef: 0.5, epochs: 5, minibatches: 4}\n",
     "experiments/configs/ppo.yaml"},
};

// One training: an algorithm with one training seed, its run folder and what the table reads of it.
struct Algo {
  std::string key, label;
  cv::Scalar color;
  int seed = 1;
  std::string config_text, config_file, dir;
  learn::PpoConfig pc;  // config_text parsed (a TrainConfig, and PPO's keys)
  std::vector<Row> rows;
  int64_t per_update = 0;
  int envs = 0, horizon = 0;
  int eval_success = 0, eval_n = 0;
  double eval_return = 0;
  std::string per_seed;
};

std::string fmt_g(double v) {
  if (!std::isfinite(v)) return "--";
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}
std::string fmt_steps(double v) {
  if (!std::isfinite(v)) return "not reached";
  char b[32];
  if (v >= 1e6) std::snprintf(b, sizeof b, "%.2fM", v / 1e6);
  else if (v >= 1e3) std::snprintf(b, sizeof b, "%.0fk", v / 1e3);
  else std::snprintf(b, sizeof b, "%.0f", v);
  return b;
}

// A line plot of mean return against x (env steps or seconds), one line per algorithm, with a legend.
void plot(const std::string& path, const std::string& title, const std::string& xlabel, const std::vector<Algo>& algos,
          bool by_time, const std::vector<double>& levels) {
  constexpr int kLegendW = 270;  // the legend's column at the right
  const int W = 900 + kLegendW, H = 500, L = 80, R = 30 + kLegendW, T = 40, B = 60;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  double x1 = 0, y0 = 1e300, y1 = -1e300;
  for (const Algo& a : algos)
    for (const Row& r : a.rows) {
      x1 = std::max(x1, by_time ? r.wall : double(r.steps));
      if (std::isfinite(r.ret)) y0 = std::min(y0, r.ret), y1 = std::max(y1, r.ret);
    }
  if (!(y1 > y0)) y0 = 0, y1 = 1;
  const double pad = 0.05 * (y1 - y0);
  y0 -= pad, y1 += pad;
  x1 = std::max(x1, 1e-9);
  auto X = [&](double x) { return L + int(x / x1 * (W - L - R)); };
  auto Y = [&](double y) { return H - B - int((y - y0) / (y1 - y0) * (H - T - B)); };
  const auto put = [&](const std::string& s, cv::Point p, cv::Scalar c, double scale = 0.45) {
    cv::putText(img, s, p, cv::FONT_HERSHEY_SIMPLEX, scale, c, 1, cv::LINE_AA);
  };
  cv::rectangle(img, cv::Point(L, T), cv::Point(W - R, H - B), cv::Scalar(0, 0, 0));
  for (int k = 0; k <= 5; ++k) {
    const double x = x1 * k / 5, y = y0 + (y1 - y0) * k / 5;
    cv::line(img, {X(x), H - B}, {X(x), H - B + 5}, cv::Scalar(0, 0, 0));
    put(by_time ? fmt_g(x) : fmt_steps(x), {X(x) - 15, H - B + 20}, cv::Scalar(0, 0, 0));
    cv::line(img, {L - 5, Y(y)}, {L, Y(y)}, cv::Scalar(0, 0, 0));
    cv::line(img, {L + 1, Y(y)}, {W - R - 1, Y(y)}, cv::Scalar(235, 235, 235));
    put(fmt_g(y), {5, Y(y) + 5}, cv::Scalar(0, 0, 0));
  }
  for (double lv : levels)
    if (lv > y0 && lv < y1)
      for (int x = L; x < W - R; x += 8) cv::line(img, {x, Y(lv)}, {x + 4, Y(lv)}, cv::Scalar(150, 150, 150));
  const int first_seed = algos.empty() ? 1 : algos.front().seed;  // later training seeds: thinner lines
  for (const Algo& a : algos) {
    cv::Point prev(-1, -1);
    for (const Row& r : a.rows) {
      if (!std::isfinite(r.ret)) continue;
      const cv::Point p(X(by_time ? r.wall : double(r.steps)), Y(r.ret));
      if (prev.x >= 0) cv::line(img, prev, p, a.color, a.seed == first_seed ? 2 : 1, cv::LINE_AA);
      prev = p;
    }
  }
  // The legend beside the plot, where it covers no curve.
  const int lh = 22 * int(algos.size()) + 8, lx = W - kLegendW - 10, ly = T;
  cv::rectangle(img, cv::Point(lx, ly), cv::Point(lx + kLegendW - 10, ly + lh), cv::Scalar(255, 255, 255), cv::FILLED);
  cv::rectangle(img, cv::Point(lx, ly), cv::Point(lx + kLegendW - 10, ly + lh), cv::Scalar(120, 120, 120));
  int legend_y = ly + 20;
  for (const Algo& a : algos) {
    cv::line(img, {lx + 8, legend_y - 4}, {lx + 38, legend_y - 4}, a.color, a.seed == first_seed ? 3 : 1, cv::LINE_AA);
    put(a.label, {lx + 46, legend_y}, cv::Scalar(0, 0, 0), 0.5);
    legend_y += 22;
  }
  put(title, {L, 25}, cv::Scalar(0, 0, 0), 0.55);
  put(xlabel, {W / 2 - 60, H - 15}, cv::Scalar(0, 0, 0), 0.5);
  put("mean episode return (last 100)", {L + 5, T + 15}, cv::Scalar(90, 90, 90), 0.42);
  cv::imwrite(path, img);
}

// A run's metrics.csv rows with the env steps and training time so far.
std::vector<Row> read_rows(const std::string& csv, int64_t per_update) {
  std::vector<Row> rows;
  double wall = 0;
  for (const learn::MetricsRow& m : learn::read_metrics_csv(csv)) {
    Row r;
    r.iteration = m.epoch;
    r.steps = int64_t(m.epoch) * per_update;
    r.ret = m.mean_return;
    r.success = m.success_rate;
    r.episodes = m.episodes;
    r.step_reward = m.mean_step_reward;
    wall += m.seconds;
    r.wall = wall;
    rows.push_back(r);
  }
  return rows;
}

void register_algorithms(CLI::App& parent) {
  struct Args {
    std::string budget = "small", scene = "long_traj_mid", task, out, only = "shac,bptt,ppo", seeds = "1,2";
    double samples = 0;
    std::string configs[std::size(kAlgoSpecs)];  // --<key>-config of kAlgoSpecs[i]
    ExperimentArgs shards;                      // --shard, --collect, -q
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = parent.add_subcommand(
      "algorithms", "GRaD-Nav vs BPTT vs PPO under one sample budget (paper Sec. IV-A): curves and a table");
  cmd->add_option("--budget", a->budget,
                  "small (nav on --scene with experiments/configs/default.yaml, 6.1e5 env steps each = the default "
                  "training; --task hover: 2e5) | tiny (CI smoke test) | paper (nav, paper configs, 1e7 steps)")
      ->check(CLI::IsMember({"tiny", "small", "paper"}));
  cmd->add_option("--scene", a->scene, "Navigation scene (task nav)");
  cmd->add_option("--task", a->task, "nav (default) | hover (state only, no rendering)")
      ->check(CLI::IsMember({"hover", "nav"}));
  cmd->add_option("--samples", a->samples, "Env steps per training (overrides the budget's)");
  cmd->add_option("--only", a->only, "Comma-separated subset of shac,bptt,ppo");
  cmd->add_option("--seeds", a->seeds, "Training seeds, each algorithm trained once per seed (default 1,2)");
  for (std::size_t i = 0; i < std::size(kAlgoSpecs); ++i)
    cmd->add_option(std::string("--") + kAlgoSpecs[i].key + "-config", a->configs[i],
                    std::string(kAlgoSpecs[i].config_name) + " config YAML (default: the budget's)");
  cmd->add_option("-o,--out", a->out, "Results folder (default results/algorithms/<budget>_<task>)");
  cmd->add_flag("-q,--quiet", a->shards.quiet, "No per-epoch progress lines");
  add_shard_options(cmd, a->shards);
  cmd->parse_complete_callback([a] { a->shards.started_s = steady_seconds(); });
  cmd->callback([a] {
    const ExperimentArgs& ea = a->shards;
    const bool paper = a->budget == "paper", tiny = a->budget == "tiny";
    const std::string task = a->task.empty() ? "nav" : a->task;
    const double samples = a->samples > 0 ? a->samples
                           : paper        ? 1e7
                           : tiny         ? 64
                           : task == "nav" ? 32.0 * 32 * 600
                                           : 2e5;
    // The small nav budget: one CPU-sized config for all three, only the algorithm's own keys differ.
    const std::string small_nav = "experiments/configs/default.yaml";
    const std::string out = a->out.empty() ? "results/algorithms/" + a->budget + "_" + task : a->out;
    const std::vector<std::uint64_t> seeds = parse_seeds("--seeds", a->seeds);
    fs::create_directories(out + "/configs");

    // Compose (and so check) every config before the first training starts.
    std::vector<Algo> algos;
    for (std::size_t i = 0; i < std::size(kAlgoSpecs); ++i) {
      const AlgoSpec& spec = kAlgoSpecs[i];
      if (!in_list(a->only, spec.key)) continue;
      const std::string& file = a->configs[i];
      const std::string f = !file.empty() ? file : paper ? spec.paper_file : task == "nav" ? small_nav : "";
      const std::string base_text = f.empty() ? kSmallCommon + std::string(spec.small_keys) : read_text(f);
      const std::string base_path = f.empty() ? out + "/configs/base_" + spec.key + ".yaml" : f;
      if (f.empty()) write_text_atomic(base_path, base_text);
      const learn::PpoConfig base = learn::PpoConfig::parse(base_text, base_path);
      if (base.train.task != task)
        throw Error(base_path + ": task is '" + base.train.task + "', the run uses '" + task + "'");
      if (spec.key == std::string("shac") && base_text.find("\nppo:") != std::string::npos)
        throw Error(base_path + ": a ppo section in a GRaD-Nav config");
      std::vector<std::string> ov;
      if (tiny) ov.push_back(kTinyOverrides);
      int horizon = tiny ? 8 : base.train.horizon;
      const int episode = tiny ? 40 : base.train.env.episode_length;
      if (!paper && task == "nav" && spec.key == std::string("bptt") && f == small_nav) {
        horizon = episode;  // critic-free, the whole episode (paper BPTT column)
        ov.push_back("{horizon: " + std::to_string(horizon) + "}");
      }
      const int envs = task == "hover" ? base.train.hover.num_envs : tiny ? 4 : base.train.env.num_envs;
      const int64_t per_update = int64_t(envs) * horizon;
      const int updates = std::max<int>(1, int(std::ceil(samples / double(per_update))));
      ov.push_back("{max_epochs: " + std::to_string(updates) + "}");
      if (task == "nav") ov.push_back("{env: {scene: '" + a->scene + "'}}");
      for (const std::uint64_t seed : seeds) {
        Algo al;
        al.key = spec.key, al.color = spec.color, al.seed = int(seed);
        al.label = std::string(spec.label) + (seeds.size() > 1 ? ", seed " + std::to_string(seed) : "");
        std::vector<std::string> ovs = ov;
        const std::string sd = std::to_string(seed);
        ovs.push_back(task == "nav" ? "{seed: " + sd + ", env: {seed: " + sd + "}}"
                                    : "{seed: " + sd + ", hover: {seed: " + sd + "}}");
        const std::string name = al.key + "_seed" + sd;
        al.config_text = compose_text(base_text, base_path, ovs, "gradnav experiment algorithms, " + name);
        al.pc = learn::PpoConfig::parse(al.config_text, base_path);  // checked now
        al.config_file = out + "/configs/" + name + ".yaml";
        write_text_atomic(al.config_file, al.config_text);
        al.dir = out + "/runs/" + name;
        al.envs = envs, al.horizon = al.pc.train.horizon, al.per_update = per_update;
        algos.push_back(al);
      }
    }
    if (algos.empty()) fail_only(a->only, "shac,bptt,ppo");
    std::printf("algorithms: %zu trainings (%s x %zu training seeds), %s env steps each, budget %s -> %s\n",
                algos.size(), a->only.c_str(), seeds.size(), fmt_steps(samples).c_str(), a->budget.c_str(),
                out.c_str());

    for (std::size_t i = 0; i < algos.size(); ++i) {
      Algo& al = algos[i];
      print_overall(int(i), int(algos.size()), "next: " + al.label, ea.elapsed_s());
      const learn::PpoConfig& pc = al.pc;
      TrainOptions topt;
      topt.quiet = ea.quiet;
      topt.label = "[" + std::to_string(i + 1) + "/" + std::to_string(algos.size()) + " " + al.key + "]";
      topt.make_trainer = [pc, key = al.key](const TrainConfig& cfg,
                                             learn::TrainEnv& env) -> std::unique_ptr<learn::Trainer> {
        if (key == "bptt") return std::make_unique<learn::BpttTrainer>(cfg, env);
        if (key == "ppo") return std::make_unique<learn::PpoTrainer>(pc, env);
        return std::make_unique<learn::ShacTrainer>(cfg, env);
      };
      TrainSummary ts;
      if (!train_or_collect(ea, i, pc.train, al.config_text, al.dir, topt, &ts)) continue;  // --shard
      al.rows = read_rows(ts.metrics_csv, al.per_update);
      if (al.rows.empty()) throw Error(ts.metrics_csv + ": no rows");
      if (task != "nav") {
        // The hover task's protocol (learn/evaluate.h) on the trained weights (an agent, no trainer: as load_policy).
        learn::EvalOptions eo;
        eo.frames = false;
        eo.num_threads = pc.train.num_threads;
        learn::Agent agent(pc.train, make_env(pc.train)->obs_dim());
        agent.load_weights(ts.final_checkpoint);
        const learn::EvalResult r = learn::evaluate_seeds(agent, pc.train, eo);
        al.eval_success = r.k, al.eval_n = r.n, al.eval_return = r.reward_mean, al.per_seed = per_seed_line(r);
      } else {
        const std::string ckpt = !ts.best_val_checkpoint.empty() ? ts.best_val_checkpoint : ts.final_checkpoint;
        EvalOptions eo;
        LoadedPolicy lp = load_policy(ckpt, "", eo);
        const EvalResult r = evaluate_or_reuse(lp, eo, al.dir + "/eval", ckpt, ts.metrics_csv, !tiny);
        al.eval_success = r.k, al.eval_n = r.n, al.eval_return = r.reward_mean, al.per_seed = per_seed_line(r);
      }
      std::printf("  %s: final mean return %.1f, evaluation %d/%d (seeds %s), return %.1f\n", al.label.c_str(),
                  al.rows.back().ret, al.eval_success, al.eval_n, al.per_seed.c_str(), al.eval_return);
      std::fflush(stdout);
    }
    print_overall(int(algos.size()), int(algos.size()), "done", ea.elapsed_s());
    if (shard_only(ea)) return;  // the tables come from --collect

    // ---- reward levels: fractions between the lowest first reading and the best final return
    double lo = 1e300, hi = -1e300;
    for (const Algo& al : algos) {
      for (const Row& r : al.rows)
        if (std::isfinite(r.ret)) {
          lo = std::min(lo, r.ret);
          break;
        }
      if (!al.rows.empty() && std::isfinite(al.rows.back().ret)) hi = std::max(hi, al.rows.back().ret);
    }
    const std::vector<double> fracs{0.5, 0.75, 0.9};
    std::vector<double> levels;
    for (double f : fracs) levels.push_back(lo + f * (hi - lo));
    auto reach = [](const Algo& al, double level, double* steps, double* wall) {
      *steps = *wall = std::numeric_limits<double>::quiet_NaN();
      for (const Row& r : al.rows)
        if (std::isfinite(r.ret) && r.ret >= level) {
          *steps = double(r.steps);
          *wall = r.wall;
          return;
        }
    };
    std::string command = "gradnav experiment algorithms --budget " + a->budget;
    if (!a->task.empty()) command += " --task " + task;
    if (a->samples > 0) command += " --samples " + fmt_g(a->samples);
    if (a->seeds != "1,2") command += " --seeds " + a->seeds;
    if (task == "nav" && a->scene != "long_traj_mid") command += " --scene " + a->scene;
    if (a->only != "shac,bptt,ppo") command += " --only " + a->only;
    Table t, csv, lv;
    t.header = {"algorithm", "envs x horizon", "updates", "env steps", "training time (s)", "final mean return",
                "success (95 % interval)", "per evaluation seed", "eval return"};
    csv.header = {"algorithm", "training_seed", "envs", "horizon", "updates", "env_steps", "train_seconds",
                  "final_return", "success", "drones", "ci_low", "ci_high", "per_seed", "eval_return", "run"};
    lv.header = {"level", "reward"};
    for (const Algo& al : algos) lv.header.insert(lv.header.end(), {al.label + " steps", al.label + " time (s)"});
    for (const Algo& al : algos) {
      const Row& last = al.rows.back();
      const auto [clo, chi] = learn::wilson_interval(al.eval_success, al.eval_n);
      t.rows.push_back({al.label, std::to_string(al.envs) + " x " + std::to_string(al.horizon),
                        std::to_string(last.iteration), fmt_steps(double(last.steps)), fmt_fixed(last.wall, 0),
                        fmt_fixed(last.ret),
                        std::to_string(al.eval_success) + "/" + std::to_string(al.eval_n) + " (" + fmt_fixed(clo, 2) +
                            "-" + fmt_fixed(chi, 2) + ")",
                        al.per_seed, fmt_fixed(al.eval_return)});
      csv.rows.push_back({al.key, std::to_string(al.seed), std::to_string(al.envs), std::to_string(al.horizon),
                          std::to_string(last.iteration), std::to_string(last.steps), fmt_fixed(last.wall, 1),
                          fmt_g(last.ret), std::to_string(al.eval_success), std::to_string(al.eval_n),
                          fmt_fixed(clo, 3), fmt_fixed(chi, 3), al.per_seed, fmt_g(al.eval_return),
                          fs::relative(al.dir, out).string()});
    }
    for (std::size_t l = 0; l < levels.size(); ++l) {
      char b[64];
      std::snprintf(b, sizeof b, "%.0f%%", 100 * fracs[l]);
      std::vector<std::string> row{b, fmt_fixed(levels[l])};
      for (const Algo& al : algos) {
        double st, w;
        reach(al, levels[l], &st, &w);
        row.push_back(fmt_steps(st));
        row.push_back(std::isfinite(w) ? fmt_fixed(w, 0) : "--");
      }
      lv.rows.push_back(row);
    }
    std::ostringstream md;
    md << "# Training efficiency: GRaD-Nav vs BPTT vs PPO\n\n"
       << "Budget `" << a->budget << "`, task `" << task << "`"
       << (task == "nav" ? " on " + a->scene : std::string(" (state only, no rendering)")) << ", "
       << fmt_steps(samples) << " env steps per training, training seeds " << a->seeds << ". Command: `" << command
       << "` (" << fmt_duration(ea.elapsed_s()) << " for this call).\n\n"
       << "Each algorithm trains from scratch once per training seed with the same networks (actor/critic 512-256-128, "
          "CENet) and environment; training time is the wall-clock time of the updates (validation and evaluation "
          "excluded). Success: the deterministic policy"
       << (task == "nav" ? " (checkpoints/best_val.pt where validation ran, else final.pt)" : "")
       << ", one episode per drone, eval.num_envs drones on each evaluation seed, pooled.\n\n"
       << t.markdown()
       << "\nEnv steps and training time to first reach a reward level (mean return over the last 100 training "
          "episodes; levels are fractions of the way from the lowest first reading, "
       << fmt_g(lo) << ", to the best final return, " << fmt_g(hi) << "):\n\n"
       << lv.markdown()
       << "\nPer training: `runs/<algorithm>_seed<k>/` (config.yaml, metrics.csv, checkpoints, summary.yaml, "
          "eval/). The same command again reads finished trainings back and continues an interrupted one.\n";
    write_text_atomic(out + "/table.md", md.str());
    write_text_atomic(out + "/table.csv", csv.csv());
    write_text_atomic(out + "/levels.csv", lv.csv());
    const std::string what = task == "nav" ? "navigation, " + a->scene : std::string("hover task (state only)");
    plot(out + "/reward_vs_steps.png", "Reward vs env steps: " + what, "env steps", algos, false, levels);
    plot(out + "/reward_vs_time.png", "Reward vs wall-clock training time: " + what, "training time (s)", algos, true,
         levels);
    std::printf("%s", md.str().c_str());
    std::printf("wrote %s/{table.md,table.csv,levels.csv,reward_vs_steps.png,reward_vs_time.png}\n", out.c_str());
  });
}

}  // namespace

void register_experiment_commands(CLI::App& app) {
  // Other experiment families may add to the same `experiment` command.
  CLI::App* exp = nullptr;
  for (CLI::App* s : app.get_subcommands([](CLI::App* c) { return c->get_name() == "experiment"; })) exp = s;
  if (!exp) {
    exp = app.add_subcommand("experiment", "Paper experiments (training-efficiency benchmark, ...)");
    exp->require_subcommand(1);
  }
  register_algorithms(*exp);
  register_sim_timing(*exp);
  register_ablation(*exp);
  register_curriculum(*exp);
  register_latent_pca(*exp);
  register_trajectories(*exp);
}

}  // namespace gradnav::cli
