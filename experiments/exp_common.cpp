#include "experiments/exp_common.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "core/error.h"
#include "experiments/cli_learn_util.h"
#include "experiments/run_lib.h"

namespace gradnav::cli {

namespace fs = std::filesystem;

namespace {

YAML::Node merge(YAML::Node base, const YAML::Node& over) {
  if (!base.IsMap() || !over.IsMap()) return YAML::Clone(over);
  for (const auto& kv : over) {
    const std::string key = kv.first.Scalar();
    if (base[key] && base[key].IsMap() && kv.second.IsMap()) base[key] = merge(base[key], kv.second);
    else base[key] = YAML::Clone(kv.second);
  }
  return base;
}

}  // namespace

const char* const kTinyOverrides = R"({max_epochs: 2, horizon: 8, save_interval: 0,
  critic: {iterations: 2}, eval: {num_envs: 2},
  env: {num_envs: 4, episode_length: 40}})";

std::string compose_text(const std::string& base_text, const std::string& base_path,
                         const std::vector<std::string>& overrides, const std::string& what) {
  YAML::Node node;
  try {
    node = YAML::Load(base_text);
  } catch (const YAML::Exception& e) {
    throw Error(base_path + ": " + e.what());
  }
  if (node.IsNull()) node = YAML::Node(YAML::NodeType::Map);
  std::string notes = "# " + what + ": " + base_path + " with\n";
  for (const std::string& o : overrides) {
    YAML::Node on;
    try {
      on = YAML::Load(o);
    } catch (const YAML::Exception& e) {
      throw Error(what + ": override '" + o + "': " + e.what());
    }
    if (!on.IsMap()) throw Error(what + ": override '" + o + "' is not a YAML mapping");
    node = merge(node, on);
    std::string one;  // on one line, runs of white space collapsed
    for (char c : o)
      if (!std::isspace(static_cast<unsigned char>(c))) one += c;
      else if (!one.empty() && one.back() != ' ') one += ' ';
    notes += "#   " + one + "\n";
  }
  YAML::Emitter e;
  e << node;
  return notes + e.c_str() + "\n";
}

RunConfig compose_config(const std::string& base_path, const std::vector<std::string>& overrides,
                         const std::string& what) {
  RunConfig rc;
  rc.text = compose_text(read_text(base_path), base_path, overrides, what);
  rc.cfg = learn::TrainConfig::parse(rc.text, base_path);
  return rc;
}

void add_experiment_options(CLI::App* cmd, ExperimentArgs& a, const std::string& budget_help) {
  cmd->add_option("--budget", a.budget, budget_help)->check(CLI::IsMember({"tiny", "small", "paper"}));
  cmd->add_option("--config", a.config,
                  "Base experiment YAML (default: experiments/configs/default.yaml; paper.yaml for --budget paper)");
  cmd->add_option("-o,--out", a.out, "Results folder (default results/<experiment>/<budget>)");
  cmd->add_flag("-q,--quiet", a.quiet, "No per-epoch progress lines");
  add_shard_options(cmd, a);
}

void add_shard_options(CLI::App* cmd, ExperimentArgs& a) {
  cmd->add_option_function<std::string>(
      "--shard",
      [&a](const std::string& v) {
        int i = -1, n = 0;
        char tail = 0;
        if (std::sscanf(v.c_str(), "%d/%d%c", &i, &n, &tail) != 2 || n < 1 || i < 0 || i >= n)
          throw CLI::ValidationError("--shard", "'" + v + "': expected I/N with 0 <= I < N (e.g. 2/8)");
        a.shard_index = i;
        a.shard_count = n;
      },
      "Train only the I-th of N shares of the trainings (I/N, 0-based; a Slurm array task: "
      "scripts/slurm/experiment.sbatch), no table");
  cmd->add_flag("--collect", a.collect, "Train nothing: build the tables from the finished runs of all shards");
}

bool in_shard(const ExperimentArgs& a, std::size_t index) {
  return !a.collect && int(index % std::size_t(a.shard_count)) == a.shard_index;
}

bool shard_only(const ExperimentArgs& a) { return a.shard_count > 1 && !a.collect; }

bool train_or_collect(const ExperimentArgs& a, std::size_t index, const learn::TrainConfig& cfg,
                      const std::string& text, const std::string& run, const TrainOptions& options, TrainSummary* sum) {
  if (a.collect && a.shard_count > 1) throw Error("--collect and --shard: give one of them");
  // Every experiment continues what its folder holds (learn/train_loop.h continue_run): a finished run is read back.
  TrainOptions opt = options;
  opt.continue_run = true;
  if (in_shard(a, index)) {
    *sum = train_run(cfg, text, run, opt);
    return !shard_only(a);
  }
  if (!a.collect) return false;
  if (!fs::exists(run + "/summary.yaml"))
    throw Error(run + ": not finished (no summary.yaml): run its shard (training " + std::to_string(index) +
                ") before --collect");
  *sum = train_run(cfg, text, run, opt);  // the finished run's summary; nothing is trained
  return true;
}

double steady_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double ExperimentArgs::elapsed_s() const { return steady_seconds() - started_s; }

CLI::App* add_experiment(CLI::App& parent, ExperimentArgs& a, const ExperimentInfo& info) {
  CLI::App* cmd = parent.add_subcommand(info.name, info.description);
  add_experiment_options(cmd, a, info.budget_help);
  a.name = info.name;
  cmd->parse_complete_callback([&a] { a.started_s = steady_seconds(); });
  return cmd;
}

std::string base_config_path(const ExperimentArgs& a) {
  const std::string p = !a.config.empty() ? a.config
                        : a.budget == "paper" ? "experiments/configs/paper.yaml"
                                              : "experiments/configs/default.yaml";
  if (!fs::is_regular_file(p))
    throw Error(p + ": base config not found (run from the repository root, or give --config)");
  return p;
}

std::string output_dir(const ExperimentArgs& a, const std::string& name) {
  return a.out.empty() ? "results/" + name + "/" + a.budget : a.out;
}

std::string output_dir(const ExperimentArgs& a) { return output_dir(a, a.name); }

void add_only_option(CLI::App* cmd, std::string& only, const std::string& keys) {
  cmd->add_option("--only", only, "Comma-separated subset of " + keys);
}

bool in_list(const std::string& list, const std::string& key) {
  return ("," + list + ",").find("," + key + ",") != std::string::npos;
}

void fail_only(const std::string& only, const std::string& keys) {
  throw Error("--only '" + only + "': expected a subset of " + keys);
}

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s + ",") {
    if (c == ',') {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else if (c != ' ') {
      cur += c;
    }
  }
  return out;
}

std::vector<std::uint64_t> parse_seeds(const std::string& option, const std::string& list) {
  std::vector<std::uint64_t> out;
  for (const std::string& item : split_list(list)) {
    char* end = nullptr;
    const long long v = std::strtoll(item.c_str(), &end, 10);
    if (*end != '\0' || v < 0 || v > 2147483647 || !std::isdigit(static_cast<unsigned char>(item[0])))
      throw Error(option + " '" + item + "': expected a whole number in [0, 2147483647]");
    if (std::find(out.begin(), out.end(), std::uint64_t(v)) != out.end())
      throw Error(option + ": seed " + item + " is listed twice");
    out.push_back(std::uint64_t(v));
  }
  return out;
}

std::string Table::markdown() const {
  std::ostringstream s;
  s << "|";
  for (const std::string& h : header) s << " " << h << " |";
  s << "\n|";
  for (std::size_t i = 0; i < header.size(); ++i) s << "---|";
  s << "\n";
  for (const auto& r : rows) {
    s << "|";
    for (const std::string& c : r) s << " " << c << " |";
    s << "\n";
  }
  return s.str();
}

std::string Table::csv() const {
  auto cell = [](const std::string& c) {
    if (c.find_first_of(",\"\n") == std::string::npos) return c;
    std::string q = "\"";
    for (char ch : c) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
    return q + "\"";
  };
  std::ostringstream s;
  for (std::size_t i = 0; i < header.size(); ++i) s << (i ? "," : "") << cell(header[i]);
  s << "\n";
  for (const auto& r : rows) {
    for (std::size_t i = 0; i < r.size(); ++i) s << (i ? "," : "") << cell(r[i]);
    s << "\n";
  }
  return s.str();
}

std::string fmt_fixed(double v, int decimals) {
  if (!std::isfinite(v)) return "--";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", decimals, v);
  return b;
}

std::string fmt_pm(double mean, double sd, int decimals) {
  return fmt_fixed(mean, decimals) + " ± " + fmt_fixed(sd, decimals);
}

CheckpointArg parse_checkpoint_arg(const std::string& arg) {
  CheckpointArg c;
  const std::size_t at = arg.rfind('@');
  c.path = at == std::string::npos ? arg : arg.substr(0, at);
  if (at != std::string::npos) c.scene = arg.substr(at + 1);
  if (c.path.empty()) throw Error("--checkpoint '" + arg + "': expected PATH or PATH@SCENE");
  if (!fs::is_regular_file(c.path)) throw Error(c.path + ": checkpoint not found");
  return c;
}

std::vector<CheckpointArg> parse_checkpoint_args(const std::vector<std::string>& args) {
  std::vector<CheckpointArg> out;
  for (const std::string& s : args) out.push_back(parse_checkpoint_arg(s));
  return out;
}

void add_policy_study(CLI::App& parent, const PolicyStudy& st, PolicyRun run) {
  auto a = std::make_shared<PolicyArgs>();
  a->scene = st.scene;
  CLI::App* cmd = add_experiment(parent, a->common, st.info);
  cmd->add_option("--checkpoint", a->checkpoints, st.checkpoint_help);
  cmd->add_option(st.scene_flag, a->scene, st.scene_help);
  cmd->add_option("--drones", a->drones, st.drones_help);
  cmd->callback([a, run] {
    const std::string out = output_dir(a->common);
    fs::create_directories(out);
    run(*a, out, parse_checkpoint_args(a->checkpoints));
  });
}

std::string train_default_policy(const ExperimentArgs& a, const std::string& scene, int small_epochs,
                                 const std::string& run, const std::string& what, std::size_t index) {
  std::vector<std::string> ov;
  if (a.budget == "tiny") ov.push_back(kTinyOverrides);
  if (a.budget == "small") ov.push_back("{max_epochs: " + std::to_string(small_epochs) + "}");
  ov.push_back("{env: {scene: '" + scene + "'}}");
  const RunConfig rc = compose_config(base_config_path(a), ov, what);
  std::printf("%s: no --checkpoint, training a policy on %s first (%d epochs, %d envs) -> %s\n", what.c_str(),
              scene.c_str(), rc.cfg.max_epochs, rc.cfg.env.num_envs, run.c_str());
  TrainOptions topt;
  topt.quiet = a.quiet;
  topt.label = "[train " + scene + "]";
  TrainSummary ts;
  if (!train_or_collect(a, index, rc.cfg, rc.text, run, topt, &ts)) return "";
  return ts.best_checkpoint.empty() ? ts.final_checkpoint : ts.best_checkpoint;
}

void print_overall(int done, int total, const std::string& what, double elapsed) {
  const int width = 20, filled = total > 0 ? width * done / total : width;
  const double eta = done > 0 ? elapsed / done * (total - done) : std::nan("");
  std::printf("[%s%s] %d/%d %s | %s elapsed | ETA %s\n", std::string(filled, '=').c_str(),
              std::string(width - filled, ' ').c_str(), done, total, what.c_str(), fmt_duration(elapsed).c_str(),
              fmt_duration(eta).c_str());
  std::fflush(stdout);
}

std::string paper_comparison(const std::string& intro, const Table& results, const std::string& paper_heading,
                             const Table& paper, const std::string& notes) {
  return intro + results.markdown() + "\n" + paper_heading + ":\n\n" + paper.markdown() + "\n" + notes;
}

void write_results(const std::string& out, const std::string& md, const Table& csv, const std::string& shown,
                   const std::string& others) {
  write_text_atomic(out + "/table.md", md);
  write_text_atomic(out + "/table.csv", csv.csv());
  std::printf("\n%s\nwrote %s/{table.md,table.csv,%s}\n", shown.c_str(), out.c_str(), others.c_str());
}

}  // namespace gradnav::cli
