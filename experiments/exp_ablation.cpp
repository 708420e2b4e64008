// gradnav experiment ablation: the paper's ablation table (Sec. IV-D, "Simulation results of ablation test").
// Five variants - w/o visual obs. (visual.backbone: none, e_t = 0), w/o RGB; w/ depth (visual.input: depth),
// w/o velocity (observation.velocity: false), w/o CENet (cenet.enabled: false), proposed - each trained with
// GRaD-Nav on long_traj_mid and long_traj_right, proposed and w/o CENet with two training seeds (14 trainings),
// then the best checkpoint (the paper: "we roll out the best policy"; best_val.pt, chosen on validation.seed's
// starts, where the config validates) evaluated with the paper's protocol on each of eval.seeds (10 drones each,
// random starts and dynamics, disjoint from the training and validation seeds). Columns: training reward (the
// highest 100-episode mean training return), evaluation reward ± std, success k/30 with its 95 % Wilson interval.
// The two image-free variants switch RGB rendering off (env.render.rgb: false; depth is still rendered for the
// critic's d_t and the depth input), which only saves time: the policy never sees the RGB image.
//
// Writes <out>/table.md, table.csv, reward_curves_<scene>.png, top_views_<scene>.png, configs/<scene>__<variant>.yaml
// and runs/<scene>/<variant>/ (the training run folder of `gradnav train` with eval/ inside).
// Resumable: run again with the same command, finished trainings are not repeated and an interrupted one
// continues from its last checkpoint (learn/train_loop.h TrainOptions::continue_run), with the same table.
//   --budget tiny   the CI smoke test: 2 epochs x 4 envs x horizon 8, 40-step episodes, 2 eval drones per seed.
//   --budget small  (default) experiments/configs/default.yaml as `gradnav train` runs it (600 epochs of 32 envs x
//                   horizon 32 with validation, ~8-15 min each on the idle 2-core machine): 14 trainings, ~2-3 h.
//   --budget paper  experiments/configs/paper.yaml: 128 envs, 600 epochs per training (GPU scale).
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "experiments/cli_learn_util.h"
#include "experiments/experiment_programs.h"
#include "experiments/exp_common.h"
#include "experiments/run_lib.h"

namespace gradnav::cli {

namespace {

namespace fs = std::filesystem;

struct Variant : ConfigVariant {
  // The paper's numbers (long_traj_mid, long_traj_right): training reward, eval reward, eval std, successes of 10.
  double paper[2][4];
  int training_seeds = 1;  // seeds 1 .. training_seeds (seed and env.seed), each its own training
};

const Variant kVariants[] = {
    {{"no_visual", "w/o visual obs.", "{visual: {backbone: none}, env: {render: {rgb: false}}}"},
     {{3720.1, 3761.4, 60.1, 0}, {4162.4, 4148.3, 76.3, 0}}},
    {{"depth", "w/o RGB; w/ depth", "{visual: {input: depth}, env: {render: {rgb: false}}}"},
     {{3828.6, 3805.7, 45.9, 0}, {4168.2, 4161.7, 27.5, 0}}},
    {{"no_velocity", "w/o velocity", "{observation: {velocity: false}}"},
     {{3579.6, 3430.1, 116.8, 0}, {4030.1, 4012.0, 113.4, 0}}},
    {{"no_cenet", "w/o CENet", "{cenet: {enabled: false}}"}, {{4014.0, 4124.3, 140.9, 4}, {4641.7, 4583.9, 238.1, 5}},
     2},
    {{"proposed", "Proposed", "{}"}, {{4622.1, 4893.6, 24.8, 8}, {4928.5, 4718.3, 12.6, 7}}, 2},
};
const char* const kVariantKeys = "no_visual,depth,no_velocity,no_cenet,proposed";  // as --only lists them
const ExperimentInfo kInfo = {
    "ablation", "The paper's ablation table: 5 variants x 2 scenes, training reward, eval reward, success k/30",
    "tiny (CI smoke test, ~1 min) | small (default.yaml as `gradnav train` runs it, 14 trainings, ~2-3 h) | paper "
    "(paper.yaml, 600 epochs each)"};

struct Cell {
  double train_reward = 0, eval_mean = 0, eval_sd = 0, train_s = 0, eval_s = 0;
  int k = 0, n = 0, epochs = 0;
  std::string checkpoint, per_seed;
};

// One training of the table: a variant on a scene with one training seed.
struct Run {
  std::size_t scene = 0;
  const Variant* variant = nullptr;
  int seed = 1;
  RunConfig rc;
  std::string dir, label;
  Cell cell;
};

std::string row_label(const Variant& v, int seed) {
  return v.training_seeds > 1 ? std::string(v.label) + " (training seed " + std::to_string(seed) + ")" : v.label;
}

}  // namespace

void register_ablation(CLI::App& parent) {
  struct Args {
    ExperimentArgs common;
    std::string scenes = "long_traj_mid,long_traj_right";
    std::string only;
    int epochs = 0;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = add_experiment(parent, a->common, kInfo);
  cmd->add_option("--scenes", a->scenes, "Comma-separated scenes (default long_traj_mid,long_traj_right)");
  add_only_option(cmd, a->only, kVariantKeys);
  cmd->add_option("--epochs", a->epochs, "Epochs per training (overrides the budget's)");
  cmd->callback([a] {
    const ExperimentArgs& ea = a->common;
    const std::string base = base_config_path(ea);
    const std::string out = output_dir(ea);
    const std::vector<std::string> scenes = split_list(a->scenes);
    if (scenes.empty()) throw Error("--scenes: no scene given");
    const std::vector<const Variant*> variants = select_only(a->only, kVariants, kVariantKeys);
    std::vector<std::string> budget;
    if (ea.budget == "tiny") budget.push_back(kTinyOverrides);
    if (a->epochs > 0) budget.push_back("{max_epochs: " + std::to_string(a->epochs) + "}");
    fs::create_directories(out + "/configs");

    // Compose (and so check) every config before the first training starts.
    std::vector<Run> runs;
    for (std::size_t s = 0; s < scenes.size(); ++s)
      for (const Variant* v : variants)
        for (int seed = 1; seed <= v->training_seeds; ++seed) {
          Run r;
          r.scene = s;
          r.variant = v;
          r.seed = seed;
          std::vector<std::string> ov = budget;
          ov.push_back(v->overrides);
          ov.push_back("{env: {scene: '" + scenes[s] + "'}}");
          std::string name = v->key;
          if (seed > 1) {
            ov.push_back("{seed: " + std::to_string(seed) + ", env: {seed: " + std::to_string(seed) + "}}");
            name += "_seed" + std::to_string(seed);
          }
          r.rc = compose_config(base, ov, "gradnav experiment ablation, " + name);
          write_text_atomic(out + "/configs/" + scenes[s] + "__" + name + ".yaml", r.rc.text);
          r.dir = out + "/runs/" + scenes[s] + "/" + name;
          r.label = row_label(*v, seed) + " on " + scenes[s];
          runs.push_back(std::move(r));
        }
    const learn::TrainConfig& c0 = runs[0].rc.cfg;
    std::printf("ablation: %zu trainings (%zu variants x %zu scenes, two training seeds for proposed and w/o CENet), "
                "%d epochs each (%d envs x horizon %d), budget %s -> %s\n",
                runs.size(), variants.size(), scenes.size(), c0.max_epochs, c0.env.num_envs, c0.horizon,
                ea.budget.c_str(), out.c_str());

    std::vector<std::vector<cv::Mat>> views(scenes.size());
    std::vector<std::vector<std::pair<std::string, std::string>>> curves(scenes.size());
    for (std::size_t i = 0; i < runs.size(); ++i) {
      Run& run = runs[i];
      print_overall(int(i), int(runs.size()), "next: " + run.label, ea.elapsed_s());
      TrainOptions topt;
      topt.quiet = ea.quiet;
      topt.label = "[" + std::to_string(i + 1) + "/" + std::to_string(runs.size()) + " " + run.variant->key + "]";
      TrainSummary ts;
      if (!train_or_collect(ea, i, run.rc.cfg, run.rc.text, run.dir, topt, &ts)) continue;  // --shard
      Cell& c = run.cell;
      c.train_reward = ts.best_mean_return;
      c.train_s = ts.total_seconds;
      c.epochs = run.rc.cfg.max_epochs;
      c.checkpoint = !ts.best_val_checkpoint.empty() ? ts.best_val_checkpoint
                     : !ts.best_checkpoint.empty()   ? ts.best_checkpoint
                                                     : ts.final_checkpoint;
      const double t_eval = steady_seconds();
      EvalOptions eo;
      LoadedPolicy lp = load_policy(c.checkpoint, "", eo);
      const EvalResult r = evaluate_or_reuse(lp, eo, run.dir + "/eval", c.checkpoint, ts.metrics_csv, true);
      c.eval_mean = r.reward_mean;
      c.eval_sd = r.reward_std;
      c.k = r.k;
      c.n = r.n;
      c.per_seed = per_seed_line(r);
      c.eval_s = steady_seconds() - t_eval;
      views[run.scene].push_back(top_view_image(lp.nav(), r.traces, run.label + ": " + eval_summary_line(r)));
      curves[run.scene].emplace_back(row_label(*run.variant, run.seed), ts.metrics_csv);
      std::printf("  %s: training reward %s, evaluation %s (seeds %s; %s of training, %s of evaluation)\n",
                  run.label.c_str(), fmt_fixed(c.train_reward).c_str(), eval_summary_line(r).c_str(),
                  c.per_seed.c_str(), fmt_duration(c.train_s).c_str(), fmt_duration(c.eval_s).c_str());
    }
    print_overall(int(runs.size()), int(runs.size()), "done", ea.elapsed_s());
    if (shard_only(ea)) return;  // the tables come from --collect
    for (std::size_t s = 0; s < scenes.size(); ++s) {
      write_stacked(out + "/top_views_" + scenes[s] + ".png", views[s], 0.5);
      reward_curves(out + "/reward_curves_" + scenes[s] + ".png", "Ablation on " + scenes[s], curves[s]);
    }

    // ---- tables: a row per variant and training seed, the scenes side by side
    Table t, csv;
    t.header = {"Method"};
    for (const std::string& sc : scenes)
      for (const char* col : {"training reward", "evaluation reward", "success (95 % interval)"})
        t.header.push_back(sc + ": " + col);
    csv.header = {"scene", "variant", "training_seed", "method", "training_reward", "eval_reward_mean",
                  "eval_reward_std", "success", "drones", "ci_low", "ci_high", "per_seed", "epochs", "train_seconds",
                  "eval_seconds", "checkpoint"};
    for (const Variant* v : variants)
      for (int seed = 1; seed <= v->training_seeds; ++seed) {
        std::vector<std::string> row{row_label(*v, seed)};
        for (std::size_t s = 0; s < scenes.size(); ++s)
          for (const Run& run : runs) {
            if (run.scene != s || run.variant != v || run.seed != seed) continue;
            const Cell& c = run.cell;
            const auto [lo, hi] = wilson_interval(c.k, c.n);
            row.push_back(fmt_fixed(c.train_reward));
            row.push_back(fmt_pm(c.eval_mean, c.eval_sd));
            row.push_back(std::to_string(c.k) + "/" + std::to_string(c.n) + " (" + fmt_fixed(lo, 2) + "-" +
                          fmt_fixed(hi, 2) + ")");
            csv.rows.push_back({scenes[s], v->key, std::to_string(seed), v->label, fmt_fixed(c.train_reward, 3),
                                fmt_fixed(c.eval_mean, 3), fmt_fixed(c.eval_sd, 3), std::to_string(c.k),
                                std::to_string(c.n), fmt_fixed(lo, 3), fmt_fixed(hi, 3), c.per_seed,
                                std::to_string(c.epochs), fmt_fixed(c.train_s, 1), fmt_fixed(c.eval_s, 1),
                                fs::relative(c.checkpoint, out).string()});
          }
        t.rows.push_back(row);
      }
    Table paper;
    paper.header = {"Method (paper)"};
    for (const char* sc : {"long_traj_mid", "long_traj_right"})
      for (const char* col : {"training reward", "evaluation reward", "success"})
        paper.header.push_back(std::string(sc) + ": " + col);
    for (const Variant& v : kVariants) {
      std::vector<std::string> row{v.label};
      for (int s = 0; s < 2; ++s) {
        row.push_back(fmt_fixed(v.paper[s][0]));
        row.push_back(fmt_pm(v.paper[s][1], v.paper[s][2]));
        row.push_back(std::to_string(int(v.paper[s][3])) + "/10");
      }
      paper.rows.push_back(row);
    }
    std::string md = "# Ablation (paper Sec. IV-D)\n\n";
    char b[1024];
    std::snprintf(b, sizeof b,
                  "Budget `%s`: base `%s`, %d epochs per training (%d envs x horizon %d = %d env steps per epoch, "
                  "%d-step episodes), validation every %d epochs on seed %llu; evaluation of each best checkpoint "
                  "(best_val.pt where the config validates) with %d drones on each of seeds %s. Command: "
                  "`gradnav experiment ablation --budget %s`. Total time %s.\n\n",
                  ea.budget.c_str(), base.c_str(), c0.max_epochs, c0.env.num_envs, c0.horizon,
                  c0.env.num_envs * c0.horizon, c0.env.episode_length, c0.validation_interval,
                  (unsigned long long)c0.validation_seed, c0.eval_num_envs, seed_list(c0.eval_seeds).c_str(),
                  ea.budget.c_str(), fmt_duration(ea.elapsed_s()).c_str());
    md += b;
    md += "Training reward: the highest 100-episode mean training return; evaluation: deterministic policy, one "
          "episode per drone, success = no early termination, every waypoint within 0.3 m in order, clearance >= "
          "0.2 m (paper Sec. IV-B); the interval is the 95 % Wilson score interval.\n\n";
    md = paper_comparison(md, t, "The paper's table (600 epochs x 128 envs each, 10 drones) for comparison", paper,
                          "Per run: `runs/<scene>/<variant>[_seed2]/` (metrics.csv, checkpoints, summary.yaml, "
                          "eval/eval.md with each drone's closest approach to every waypoint); configs in "
                          "`configs/`; figures `top_views_<scene>.png`, `reward_curves_<scene>.png`.\n");
    write_results(out, md, csv, t.markdown(), "top_views_*.png,reward_curves_*.png,configs/,runs/");
  });
}

}  // namespace gradnav::cli
