// gradnav experiment curriculum: one visual policy for every gate (paper Sec. III-C.5) and the simulation column of
// the paper's generalization table ("Experimental results of generalizable policies"). Per method one policy is
// trained on a mixture of gate scenes at once: the batch's envs are spread over the scenes, each with its own
// splat renderer, obstacles and planned reference (config key `scenes`, learn/scene_mixture_env.h; the paper's
// "mixture of different surrounding environments", where the paper itself rolls through the scenes in rounds).
// The default mixture is the paper's gate_left, gate_mid and gate_right plus ten placements that fill the gaps
// between them (gate_y_m105 ... gate_y_p135, y from -1.05 to +1.35 m), so that no place between the trained
// gates is more than ~0.2 m from a trained one and the policy cannot fly a few memorized tracks. The start
// is the same in every scene and o_t holds no position, so only the image tells where the gate is. The best
// validated policy (validation on the training scenes) is evaluated with the paper's protocol on each of
// eval.seeds (10 drones each: k/30) on the paper's three gates and on three gate placements no training run sees:
// gate_heldout (y = +0.5 m) and gate_between (y = -0.65 m) between trained positions, gate_outside (y = +1.8 m)
// outside them, each with its own distractor layout. The program refuses a config whose training scenes include
// a held-out one or put a gate within kHeldOutMargin_m of a held-out gate, so they stay unseen.
//
// Methods: proposed; w/o CENet (cenet.enabled: false); w/o RGB, w/ depth (visual.input: depth); and the decisive
// control, blind (visual.backbone: none): a policy that cannot see cannot know where the gate is, so it must
// fail on at least two of the three gates, or the scenes could be flown without vision.
//
// Writes <out>/table.md, table.csv, top_views_<method>.png (every evaluation scene), reward_curves.png,
// configs/<method>.yaml and runs/<method>/ (the training run folder of `gradnav train`, eval/<scene>/ inside).
// Resumable: the same command again skips finished trainings and continues an interrupted one from its last
// checkpoint (learn/train_loop.h TrainOptions::continue_run), giving the same table.
//   --budget tiny   the CI smoke test: 2 epochs x 13 envs (one per scene) x horizon 8, 40-step episodes, 2 eval
//                   drones per seed.
//   --budget small  (default) experiments/configs/curriculum.yaml: the default config on the 13 gate scenes,
//                   400-step episodes (the courses are ~8 m), the auxiliary waypoint loss (visual.aux_waypoint).
//   --budget paper  experiments/configs/paper.yaml on the paper's three gates, its episodes 400 steps, 128 envs.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/error.h"
#include "experiments/cli_learn_util.h"
#include "experiments/experiment_programs.h"
#include "experiments/exp_common.h"
#include "experiments/run_lib.h"
#include "render/scene.h"
#include "render/scene_catalog.h"

namespace gradnav::cli {

namespace {

namespace fs = std::filesystem;

struct Method : ConfigVariant {
  int paper[3];  // the paper's simulation successes of 10 (left, middle, right gate); -1 = not in the paper
};

const Method kMethods[] = {
    {{"proposed", "Proposed", "{}"}, {10, 10, 9}},
    {{"no_cenet", "w/o CENet", "{cenet: {enabled: false}}"}, {9, 10, 7}},
    {{"depth", "w/o RGB; w/ depth", "{visual: {input: depth}, env: {render: {rgb: false}}}"}, {4, 7, 5}},
    {{"blind", "Blind (no visual input, control)",
      "{visual: {backbone: none, aux_waypoint: 0, aux_backbone: false}, env: {render: {rgb: false}}}"},
     {-1, -1, -1}},
};
const char* const kMethodKeys = "proposed,no_cenet,depth,blind";  // as --only lists them
const ExperimentInfo kInfo = {
    "curriculum",
    "One policy for every gate: a mixture of gate_left/mid/right (paper Sec. III-C.5), evaluated on each and on "
    "three held-out gate placements, k/30",
    "tiny (CI smoke test) | small (experiments/configs/curriculum.yaml) | paper (paper.yaml, 128 envs)"};

const char* const kPaperScenes = "[gate_left, gate_mid, gate_right]";  // --budget paper trains on these
struct EvalScene {
  const char* name;
  const char* label;
  bool held_out;
};
const EvalScene kEvalScenes[] = {
    {"gate_left", "Left gate (y = +1.1 m)", false},
    {"gate_mid", "Middle gate (y = -0.1 m)", false},
    {"gate_right", "Right gate (y = -1.2 m)", false},
    {"gate_heldout", "Held out, between (y = +0.5 m)", true},
    {"gate_between", "Held out, between (y = -0.65 m)", true},
    {"gate_outside", "Held out, outside (y = +1.8 m)", true},
};

// How near (m) a training scene's gate may come to a held-out gate (the default mixture's gates are 0.1-0.35 m
// apart).
constexpr double kHeldOutMargin_m = 0.2;

// The gate centre of a training scene: a named scene's recipe, else the scene YAML's gate (none: no gate).
std::optional<Eigen::Vector3d> training_gate_W(const std::string& scene) {
  if (is_named_scene(scene)) return named_scene(scene).gate_W;
  const SceneSpec spec = SceneSpec::load(scene);
  if (!spec.gate) return std::nullopt;
  return spec.gate->center_W;
}

// Throws gradnav::Error when a training scene is a held-out one (by name, also as a YAML path's stem) or its gate
// lies within kHeldOutMargin_m of a held-out gate.
void check_held_out(const std::vector<std::string>& scenes, const std::string& what) {
  for (const std::string& s : scenes) {
    for (const EvalScene& es : kEvalScenes)
      if (es.held_out && (s == es.name || fs::path(s).stem() == es.name))
        throw Error(what + ": `scenes` lists " + s + ", a held-out evaluation scene of the curriculum; train on "
                    "other placements");
    const std::optional<Eigen::Vector3d> gate_W = training_gate_W(s);  // read once per training scene
    if (!gate_W) continue;
    for (const EvalScene& es : kEvalScenes) {
      if (!es.held_out) continue;
      const double d = (*gate_W - named_scene(es.name).gate_W).norm();
      if (d < kHeldOutMargin_m - 1e-9)  // a decimal 0.2 m apart may be a hair below it in binary
        throw Error(what + ": the gate of training scene " + s + " is " + fmt_fixed(d, 2) + " m from that of the "
                    "held-out " + es.name + " (at least " + fmt_fixed(kHeldOutMargin_m, 2) + " m keeps it unseen)");
    }
  }
}

std::string scene_list(const std::vector<std::string>& scenes) {
  std::string s;
  for (const std::string& n : scenes) s += (s.empty() ? "" : ", ") + n;
  return s;
}

std::string fmt_success(const EvalResult& r) {
  const auto [lo, hi] = wilson_interval(r.k, r.n);
  return std::to_string(r.k) + "/" + std::to_string(r.n) + " (" + fmt_fixed(lo, 2) + "-" + fmt_fixed(hi, 2) + ")";
}

}  // namespace

void register_curriculum(CLI::App& parent) {
  struct Args {
    ExperimentArgs common;
    std::string only, set;
    int epochs = 0;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = add_experiment(parent, a->common, kInfo);
  add_only_option(cmd, a->only, kMethodKeys);
  cmd->add_option("--epochs", a->epochs, "Epochs per training (overrides the budget's)");
  cmd->add_option("--set", a->set, "A YAML mapping merged into every method's config last, e.g. '{env: {num_envs: 48}}'");
  cmd->callback([a] {
    const ExperimentArgs& ea = a->common;
    ExperimentArgs with_base = ea;
    if (with_base.config.empty() && ea.budget != "paper") with_base.config = "experiments/configs/curriculum.yaml";
    const std::string base = base_config_path(with_base);
    const std::string out = output_dir(ea);
    const std::vector<const Method*> methods = select_only(a->only, kMethods, kMethodKeys);
    std::vector<std::string> budget;
    if (ea.budget == "tiny") budget.push_back(kTinyOverrides);
    if (ea.budget == "paper")
      budget.push_back(std::string("{scenes: ") + kPaperScenes + ", env: {scene: gate_mid, episode_length: 400}}");
    if (a->epochs > 0) budget.push_back("{max_epochs: " + std::to_string(a->epochs) + "}");
    fs::create_directories(out + "/configs");
    std::vector<RunConfig> cfgs;
    for (const Method* m : methods) {
      std::vector<std::string> ov = budget;
      if (ea.budget == "tiny") {  // one env per training scene at least (before --set, which may set it)
        std::vector<std::string> own{m->overrides};
        if (!a->set.empty()) own.push_back(a->set);
        const std::size_t scenes = compose_config(base, own, "gradnav experiment curriculum").cfg.scenes.size();
        ov.push_back("{env: {num_envs: " + std::to_string(std::max<std::size_t>(4, scenes)) + "}}");
      }
      ov.push_back(m->overrides);
      if (!a->set.empty()) ov.push_back(a->set);
      cfgs.push_back(compose_config(base, ov, "gradnav experiment curriculum, " + std::string(m->key)));
      if (cfgs.back().cfg.scenes.size() < 2)
        throw Error(base + ": the curriculum needs a config with `scenes` (two or more training scenes)");
      check_held_out(cfgs.back().cfg.scenes, base + " (method " + m->key + ")");
      write_text_atomic(out + "/configs/" + m->key + ".yaml", cfgs.back().text);
    }
    const learn::TrainConfig& c0 = cfgs[0].cfg;
    std::printf("curriculum: %zu methods, %d epochs each of %d envs over %zu scenes (horizon %d), budget %s -> %s\n",
                methods.size(), c0.max_epochs, c0.env.num_envs, c0.scenes.size(), c0.horizon, ea.budget.c_str(),
                out.c_str());

    struct Row {
      std::vector<EvalResult> evals;
      double train_s = 0;
      std::string checkpoint;
    };
    std::vector<Row> rows(methods.size());
    std::vector<std::pair<std::string, std::string>> curves;
    for (std::size_t mi = 0; mi < methods.size(); ++mi) {
      const Method& m = *methods[mi];
      const RunConfig& rc = cfgs[mi];
      print_overall(int(mi), int(methods.size()), "next: " + std::string(m.label), ea.elapsed_s());
      const std::string run = out + "/runs/" + m.key;
      TrainOptions topt;
      topt.quiet = ea.quiet;
      topt.label = "[" + std::to_string(mi + 1) + "/" + std::to_string(methods.size()) + " " + m.key + "]";
      TrainSummary ts;
      if (!train_or_collect(ea, mi, rc.cfg, rc.text, run, topt, &ts)) continue;  // --shard
      Row& row = rows[mi];
      row.train_s = ts.total_seconds;
      row.checkpoint = !ts.best_val_checkpoint.empty() ? ts.best_val_checkpoint
                       : !ts.best_checkpoint.empty()   ? ts.best_checkpoint
                                                       : ts.final_checkpoint;
      curves.emplace_back(m.label, ts.metrics_csv);
      std::vector<cv::Mat> views;
      for (const EvalScene& es : kEvalScenes) {
        EvalOptions eo;
        eo.scene = es.name;
        LoadedPolicy lp = load_policy(row.checkpoint, "", eo);
        EvalResult r = evaluate_or_reuse(lp, eo, run + "/eval/" + es.name, row.checkpoint, ts.metrics_csv, true);
        views.push_back(
            top_view_image(lp.nav(), r.traces, std::string(m.label) + " on " + es.name + ": " + eval_summary_line(r)));
        std::printf("  %s on %s: %s (seeds %s)\n", m.label, es.name, eval_summary_line(r).c_str(),
                    per_seed_line(r).c_str());
        row.evals.push_back(std::move(r));
      }
      write_stacked(out + "/top_views_" + m.key + ".png", views, 0.5);
    }
    print_overall(int(methods.size()), int(methods.size()), "done", ea.elapsed_s());
    if (shard_only(ea)) return;  // the tables come from --collect
    reward_curves(out + "/reward_curves.png", "Curriculum: training over the gate mixture", curves);

    Table t, csv;
    t.header = {"Method"};
    for (const EvalScene& es : kEvalScenes) t.header.push_back(es.label);
    t.header.push_back("training time");
    csv.header = {"method", "label", "scene", "held_out", "success", "drones", "ci_low", "ci_high", "per_seed",
                  "eval_reward_mean", "eval_reward_std", "epochs", "train_seconds", "checkpoint"};
    for (std::size_t mi = 0; mi < methods.size(); ++mi) {
      std::vector<std::string> row{methods[mi]->label};
      for (std::size_t e = 0; e < std::size(kEvalScenes); ++e) {
        const EvalResult& r = rows[mi].evals[e];
        const auto [lo, hi] = wilson_interval(r.k, r.n);
        row.push_back(fmt_success(r));
        csv.rows.push_back({methods[mi]->key, methods[mi]->label, kEvalScenes[e].name,
                            kEvalScenes[e].held_out ? "1" : "0", std::to_string(r.k), std::to_string(r.n),
                            fmt_fixed(lo, 3), fmt_fixed(hi, 3), per_seed_line(r), fmt_fixed(r.reward_mean, 3),
                            fmt_fixed(r.reward_std, 3), std::to_string(cfgs[mi].cfg.max_epochs),
                            fmt_fixed(rows[mi].train_s, 1), fs::relative(rows[mi].checkpoint, out).string()});
      }
      row.push_back(fmt_duration(rows[mi].train_s));
      t.rows.push_back(row);
    }
    Table paper;
    paper.header = {"Method (paper, simulation)", "Left gate", "Middle gate", "Right gate"};
    for (const Method& m : kMethods)
      if (m.paper[0] >= 0)
        paper.rows.push_back({m.label, std::to_string(m.paper[0]) + "/10", std::to_string(m.paper[1]) + "/10",
                              std::to_string(m.paper[2]) + "/10"});
    // Concatenated, not printf'd into a fixed buffer: the scene list and the base path have no bound.
    std::string md = "# One policy for every gate (paper Sec. III-C.5, generalization table)\n\nBudget `" + ea.budget +
                     "`: base `" + base + "`; per method one policy trained on a mixture of " + scene_list(c0.scenes) +
                     " (" + std::to_string(c0.env.num_envs) + " envs spread over the scenes, horizon " +
                     std::to_string(c0.horizon) + ", " + std::to_string(c0.max_epochs) + " epochs, " +
                     std::to_string(c0.env.episode_length) + "-step episodes), the best of its validations on the "
                     "training scenes (seed " + std::to_string(c0.validation_seed) + ") evaluated with " +
                     std::to_string(c0.eval_num_envs) + " drones on each of seeds " + seed_list(c0.eval_seeds) +
                     " per scene: success k/n (95 % Wilson interval). Command: `gradnav experiment curriculum "
                     "--budget " + ea.budget + "`. Total time " + fmt_duration(ea.elapsed_s()) + ".\n\n";
    md += "The three held-out placements are never trained on nor used to choose a checkpoint; the blind control "
          "(visual.backbone: none) shows how far the gates can be flown without vision.\n\n";
    md = paper_comparison(md, t, "The paper's simulation column (its curriculum: 5 rounds x 100 epochs, 128 envs)",
                          paper,
                          "Per method: `runs/<method>/` (metrics.csv, validation.csv, checkpoints, summary.yaml, "
                          "eval/<scene>/eval.md with each drone's closest approach to every waypoint); figures "
                          "`top_views_<method>.png`, `reward_curves.png`; configs in `configs/`.\n");
    write_results(out, md, csv, t.markdown(), "top_views_*.png,reward_curves.png,configs/,runs/");
  });
}

}  // namespace gradnav::cli
