#include "learn/train_loop.h"

#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <limits>
#include <optional>
#include <sstream>

#include <ATen/CPUGeneratorImpl.h>

#include "learn/agent.h"
#include "learn/envs.h"
#include "learn/evaluate.h"
#include "core/file_io.h"
#include "learn/shac.h"
#include "core/error.h"
#include "core/yaml_reader.h"

namespace gradnav::learn {

namespace fs = std::filesystem;

std::string fmt_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "--";
  char b[32];
  const int t = int(s + 0.5);
  if (t >= 3600) std::snprintf(b, sizeof b, "%dh%02dm", t / 3600, (t / 60) % 60);
  else std::snprintf(b, sizeof b, "%dm%02ds", t / 60, t % 60);
  return b;
}

// New columns go at the end, so readers by column index (reward_curve, scripts/*.sh) keep working. diverged:
// envs reset this epoch because their state diverged (NaN/Inf or over max_speed); nonfinite_rewards: NaN/Inf
// rewards this epoch (learn/shac.h EpochStats).
// The *_s columns after nonfinite_rewards are the epoch's seconds per stage (learn::StageSeconds); like
// seconds and fps (columns 15, 16) they are wall-clock and differ between identical runs.
const char* const kMetricsCsvHeader =
    "epoch,mean_return,mean_length,success_rate,episodes,mean_step_reward,actor_loss,critic_loss,cenet_loss,"
    "cenet_recon,cenet_kl,grad_norm,skipped,lr,seconds,fps,diverged,diverged_total,nonfinite_rewards,"
    "render_s,encoder_s,dynamics_s,collision_s,env_other_s,policy_s,actor_backward_s,critic_s,cenet_s,aux_loss";

std::vector<MetricsRow> read_metrics_csv(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw Error(path + ": cannot be read");
  std::string line;
  std::getline(f, line);  // header
  std::vector<MetricsRow> rows;
  while (std::getline(f, line)) {
    std::vector<std::string> v;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) v.push_back(c);
    if (v.size() < 15) throw Error(path + ": a row with " + std::to_string(v.size()) + " columns");
    MetricsRow r;  // std::atof reads nan as NaN
    r.epoch = std::atoi(v[0].c_str());
    r.mean_return = std::atof(v[1].c_str());
    r.success_rate = std::atof(v[3].c_str());
    r.episodes = std::atoi(v[4].c_str());
    r.mean_step_reward = std::atof(v[5].c_str());
    r.seconds = std::atof(v[14].c_str());
    rows.push_back(r);
  }
  return rows;
}

std::string metrics_csv_row(const EpochStats& s) {
  const learn::StageSeconds& t = s.stages;
  char b[768];
  std::snprintf(b, sizeof b,
                "%d,%.6g,%.6g,%.6g,%d,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%d,%.6g,%.4f,%.1f,%d,%d,%d,"
                "%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.6g",
                s.epoch, s.mean_return, s.mean_length, s.success_rate, s.episodes, s.mean_step_reward, s.actor_loss,
                s.critic_loss, s.cenet_loss, s.cenet_recon, s.cenet_kl, s.grad_norm, int(s.skipped), s.lr, s.seconds,
                s.fps, s.diverged, s.diverged_total, s.nonfinite_rewards, t.render, t.encoder, t.dynamics, t.collision,
                t.env_other, t.policy, t.actor_backward, t.critic, t.cenet, s.aux_loss);
  return b;
}

std::string stage_breakdown(const TrainSummary& s) {
  const learn::StageSeconds& t = s.stages;
  const double total = s.seconds + s.validation_seconds;
  const std::pair<const char*, double> rows[] = {
      {"rendering", t.render},          {"visual encoder", t.encoder},  {"dynamics", t.dynamics},
      {"collision checks", t.collision}, {"rest of env step", t.env_other}, {"policy, CENet, targets", t.policy},
      {"actor backward", t.actor_backward}, {"critic", t.critic},        {"CENet update", t.cenet},
      {"checkpoints", s.checkpoint_seconds}, {"validation", s.validation_seconds},
      {"other", std::max(0.0, s.seconds - t.sum() - s.checkpoint_seconds)}};
  std::string out = "| stage | seconds | share |\n|---|---:|---:|\n";
  char line[160];
  for (const auto& [name, sec] : rows) {
    std::snprintf(line, sizeof line, "| %s | %.1f | %.1f %% |\n", name, sec, total > 0 ? 100.0 * sec / total : 0.0);
    out += line;
  }
  std::snprintf(line, sizeof line, "| **total** (%d epochs) | %.1f | 100 %% |\n", s.epochs_run, total);
  return out + line;
}

namespace {

// Keeps the CSV rows up to `epoch` (resume continues the file where the checkpoint was taken). A file written
// before the last columns existed gets the current header, its rows empty fields for the missing columns.
void truncate_csv(const std::string& path, int epoch) {
  std::ifstream f(path);
  if (!f) return;
  std::string line, out;
  bool header = true;
  std::string pad;
  while (std::getline(f, line)) {
    if (header) {
      const std::string current = kMetricsCsvHeader;
      if (line != current && current.compare(0, line.size() + 1, line + ",") == 0)
        pad = std::string(std::count(current.begin() + long(line.size()), current.end(), ','), ',');
      out += (pad.empty() ? line : current) + "\n";
      header = false;
      continue;
    }
    if (std::atoi(line.c_str()) <= epoch) out += line + pad + "\n";
  }
  f.close();
  write_text_atomic(path, out);
}

// validation.csv: one row per validation (epoch, successes, drones, mean and std return). On a resumed run the
// rows after the resume epoch are dropped, and the best of the rest is what best_val.pt holds.
constexpr const char* kValidationCsvHeader = "epoch,successes,drones,reward_mean,reward_std";

struct ValidationBest {
  int epoch = -1, k = -1, n = 0;
  double reward = -std::numeric_limits<double>::infinity();
  int last_epoch = -1;  // the latest validation on record
  bool beaten_by(int k2, double reward2) const { return k2 > k || (k2 == k && reward2 > reward); }
};

ValidationBest resume_validation_csv(const std::string& path, int epoch) {
  ValidationBest best;
  std::ifstream f(path);
  std::string out = std::string(kValidationCsvHeader) + "\n", line;
  if (f) {
    std::getline(f, line);  // header
    while (std::getline(f, line)) {
      int e = 0, k = 0, n = 0;
      double mean = 0, sd = 0;
      if (std::sscanf(line.c_str(), "%d,%d,%d,%lf,%lf", &e, &k, &n, &mean, &sd) != 5 || e > epoch) continue;
      out += line + "\n";
      if (best.beaten_by(k, mean)) best = {e, k, n, mean, best.last_epoch};
      best.last_epoch = std::max(best.last_epoch, e);
    }
  }
  f.close();
  write_text_atomic(path, out);
  return best;
}

}  // namespace

TrainSummary train_epochs(Trainer& trainer, int until, const std::string& out, const TrainOptions& opt) {
  const TrainConfig& cfg = trainer.config();
  dist::Group& group = trainer.group();
  const bool root = group.is_root();  // the one rank that writes files and progress
  const bool quiet = opt.quiet || !root;
  TrainSummary sum;
  sum.metrics_csv = out + "/metrics.csv";
  std::ofstream metrics;
  if (root) {
    metrics.open(sum.metrics_csv, std::ios::app);
    if (!metrics) throw Error(sum.metrics_csv + ": cannot write");
  }
  const bool tty = isatty(fileno(stdout)) && !quiet;
  const int first = trainer.epoch();
  const std::string ckpt = out + "/checkpoints";
  double best = trainer.best_mean_return();
  sum.best_mean_return = std::numeric_limits<double>::quiet_NaN();
  if (best > -1e300) sum.best_mean_return = best;
  if (opt.save_best && best > -1e300 && fs::exists(ckpt + "/best.pt")) sum.best_checkpoint = ckpt + "/best.pt";
  sum.final_mean_return = std::numeric_limits<double>::quiet_NaN();
  const std::string label = opt.label.empty() ? "" : opt.label + " ";
  // Validation (TrainConfig validation.*). A resumed run reads back the validations up to its epoch, also when it
  // has nothing left to train (killed after its last epoch), so its best_val.pt stays the run's choice.
  const bool validating = cfg.validation_interval > 0 && cfg.task == "nav";
  ValidationBest val_best;
  const std::string val_csv = out + "/validation.csv";
  if (validating && root) val_best = resume_validation_csv(val_csv, first);
  const auto validation_due = [&](int epoch) {
    return validating && epoch > 0 && (epoch % cfg.validation_interval == 0 || epoch == until);
  };
  // Runs f and counts its wall time as validation time (the time the training spent on, or waiting for, validations).
  const auto validation_time = [&](auto&& f) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    sum.validation_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  // The validation envs of one validation: a fresh env per scene each time (a reused env would draw new starts
  // and dynamics on reset), so epoch E's result is `gradnav eval --seeds <validation.seed>` of that epoch's policy.
  // A scene mixture validates on each of its scenes, pooled.
  EvalOptions vo;
  vo.num_envs = cfg.validation_num_envs;
  vo.frames = false;
  vo.num_threads = cfg.num_threads;
  const auto validation_envs = [&] {
    std::vector<std::unique_ptr<sim::NavEnv>> envs;
    for (const std::string& scene : cfg.scenes.empty() ? std::vector<std::string>{cfg.env.scene} : cfg.scenes) {
      EvalOptions o = vo;
      o.scene = scene;
      envs.push_back(make_nav_env(eval_env_config(cfg, o, cfg.validation_seed)));
    }
    torch::set_num_threads(cfg.num_threads);  // building an env set its render thread count
    return envs;
  };
  const auto run_validation = [vo](const Agent& agent, const std::vector<std::unique_ptr<sim::NavEnv>>& envs) {
    std::vector<EvalResult> per_scene;
    for (const auto& env : envs) per_scene.push_back(evaluate(agent, *env, vo));
    return pool_results(std::move(per_scene));
  };
  // Appends a validation to validation.csv and says it; true when it beats the best so far (root only).
  const auto record_validation = [&](int epoch, const EvalResult& r) {
    std::ofstream(val_csv, std::ios::app) << epoch << "," << r.k << "," << r.n << "," << r.reward_mean << ","
                                          << r.reward_std << "\n";
    const bool improved = val_best.beaten_by(r.k, r.reward_mean);
    if (improved) val_best = {epoch, r.k, r.n, r.reward_mean, val_best.last_epoch};
    val_best.last_epoch = epoch;
    if (!quiet && !tty)
      std::printf("%svalidation at epoch %d: %s (best %d/%d at epoch %d)\n", label.c_str(), epoch,
                  eval_summary_line(r).c_str(), val_best.k, val_best.n, val_best.epoch);
    return improved;
  };
  // Validates the trainer's policy as that of `epoch`, now (collective: every rank calls it).
  const auto validate = [&](int epoch) {
    validation_time([&] {
      // Rank 0 validates (the ranks hold the same policy) and tells the others whether to save best_val.pt.
      bool improved = false;
      if (root) improved = record_validation(epoch, run_validation(trainer.agent(), validation_envs()));
      improved = dist::sum_across(group, {improved ? 1.0 : 0.0})[0] > 0.5;
      if (improved) trainer.save(ckpt + "/best_val.pt");
    });
  };

  // In a single-process run a validation runs on a thread of its own beside the next epochs' training (at a lower
  // priority, so it takes the core that the learner's one-thread stages leave idle): the policy of epoch E is
  // saved to checkpoints/validating_epoch_E.pt, which becomes best_val.pt if it wins. The training does not
  // depend on validations, so its results are the same as with validations in line; one validation at a time
  // (the next waits for it), and the last before train_epochs returns. A run killed while one was in flight
  // validates that file first when it resumes. validation_seconds counts only the time the training waited.
  const bool background = validating && group.world_size() == 1;
  struct InFlight {
    int epoch;
    std::string checkpoint;
    std::vector<std::unique_ptr<sim::NavEnv>> envs;
    std::future<EvalResult> result;
  };
  std::unique_ptr<Agent> snapshot;  // the validated policy, loaded from its checkpoint (outlives in_flight)
  std::optional<InFlight> in_flight;
  const auto load_snapshot = [&](const std::string& checkpoint) {
    if (!snapshot) {
      // Building networks draws their initial weights from LibTorch's global generator, which the training draws
      // from too: restore it, so that the training's random numbers are the same as without this copy.
      at::Generator gen = at::detail::getDefaultCPUGenerator();
      const at::Tensor state = gen.get_state();
      snapshot = std::make_unique<Agent>(cfg, trainer.agent().obs_dim());
      gen.set_state(state);
    }
    snapshot->load_weights(checkpoint);
  };
  const auto conclude = [&](int epoch, const std::string& checkpoint, const EvalResult& r) {
    if (record_validation(epoch, r)) fs::rename(checkpoint, ckpt + "/best_val.pt");
    else fs::remove(checkpoint);
  };
  const auto finish_in_flight = [&](bool wait) {
    if (!in_flight) return;
    if (!wait && in_flight->result.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return;
    EvalResult r;
    validation_time([&] { r = in_flight->result.get(); });
    conclude(in_flight->epoch, in_flight->checkpoint, r);
    in_flight.reset();
  };
  const auto start_validation = [&](int epoch) {
    finish_in_flight(true);
    validation_time([&] {
      InFlight& v = in_flight.emplace(
          InFlight{epoch, ckpt + "/validating_epoch_" + std::to_string(epoch) + ".pt", validation_envs(), {}});
      trainer.save(v.checkpoint);
      load_snapshot(v.checkpoint);
      const int threads = cfg.num_threads;
      v.result = std::async(std::launch::async, [&agent = *snapshot, &envs = v.envs, &run_validation, threads] {
        if (::nice(10) == -1) {}  // this thread and the render threads it starts; failure leaves it as it was
        torch::set_num_threads(threads);
        return run_validation(agent, envs);
      });
    });
  };
  // Killed while a validation ran beside the training: that one first (the rows after the resume epoch are gone).
  if (background && fs::is_directory(ckpt)) {
    std::vector<std::pair<int, std::string>> left;
    for (const auto& entry : fs::directory_iterator(ckpt)) {
      const std::string name = entry.path().filename().string();
      int e = -1;
      if (std::sscanf(name.c_str(), "validating_epoch_%d.pt", &e) == 1) left.emplace_back(e, entry.path().string());
    }
    std::sort(left.begin(), left.end());
    for (const auto& [e, file] : left) {
      if (e > val_best.last_epoch && e <= first) {
        validation_time([&] {
          load_snapshot(file);
          conclude(e, file, run_validation(*snapshot, validation_envs()));
        });
      } else {
        fs::remove(file);
      }
    }
  }
  // Killed between an epoch's last.pt and its validation: that validation first, as the uninterrupted run had it.
  const bool missed = root && validation_due(first) && val_best.last_epoch < first;
  if (dist::sum_across(group, {missed ? 1.0 : 0.0})[0] > 0.5) validate(first);
  while (trainer.epoch() < until) {
    const EpochStats st = trainer.train_epoch();
    if (root) {
      metrics << metrics_csv_row(st) << "\n";
      metrics.flush();
    }
    sum.seconds += st.seconds;
    sum.stages += st.stages;
    ++sum.epochs_run;
    const auto t_save = std::chrono::steady_clock::now();
    sum.final_mean_return = st.mean_return;
    sum.final_success_rate = st.success_rate;
    if (st.skipped && root)
      std::fprintf(stderr, "\nepoch %d: non-finite actor loss or gradient (norm %g): update skipped\n", st.epoch,
                   st.grad_norm);
    if (st.diverged && root)
      std::fprintf(stderr, "\nepoch %d: %d env(s) diverged (%d non-finite state, %d over max speed) and were reset "
                   "(%d so far)\n", st.epoch, st.diverged, st.diverged_nonfinite, st.diverged_speed, st.diverged_total);
    if (st.nonfinite_rewards && root)
      std::fprintf(stderr, "\nepoch %d: %d NaN/Inf reward(s) (%d so far)\n", st.epoch, st.nonfinite_rewards,
                   st.nonfinite_rewards_total);
    if (std::isfinite(st.mean_return) && st.mean_return > best) {
      best = st.mean_return;
      sum.best_mean_return = best;
      if (opt.save_best) {
        sum.best_checkpoint = ckpt + "/best.pt";
        trainer.save(sum.best_checkpoint);
      }
    }
    if (opt.save_every_epoch) {
      if (cfg.save_interval > 0 && st.epoch % cfg.save_interval == 0)
        trainer.save(ckpt + "/epoch_" + std::to_string(st.epoch) + ".pt");
      trainer.save(ckpt + "/last.pt");
    }
    const double save_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_save).count();
    sum.checkpoint_seconds += save_s;
    sum.seconds += save_s;
    if (background) {
      finish_in_flight(false);
      if (validation_due(st.epoch)) start_validation(st.epoch);
    } else if (validation_due(st.epoch)) {
      validate(st.epoch);
    }
    const double eta = sum.seconds / sum.epochs_run * (until - st.epoch);
    const int width = 24, filled = int(width * double(st.epoch - first) / std::max(1, until - first));
    char line[512];
    std::snprintf(line, sizeof line,
                  "%s[%s%s] epoch %d/%d | reward %.1f | ep len %.0f | success %.2f | %.0f fps | ETA %s", label.c_str(),
                  std::string(filled, '#').c_str(), std::string(width - filled, '.').c_str(), st.epoch, until,
                  st.mean_return, st.mean_length, st.success_rate, st.fps, fmt_duration(eta).c_str());
    if (tty) std::printf("\r%s\x1b[K", line);
    else if (!quiet && (st.epoch % 10 == 0 || st.epoch == until || st.epoch == first + 1))
      std::printf("%s\n", line);
    std::fflush(stdout);
  }
  finish_in_flight(true);
  if (tty && sum.epochs_run > 0) std::printf("\n");
  if (root && validating && val_best.epoch >= 0 && fs::exists(ckpt + "/best_val.pt")) {
    sum.best_val_checkpoint = ckpt + "/best_val.pt";
    sum.best_val_epoch = val_best.epoch;
    sum.best_val_successes = val_best.k;
    sum.best_val_drones = val_best.n;
  }
  return sum;
}

namespace {

std::string shortest(double v) {
  char b[64];
  const auto r = std::to_chars(b, b + sizeof b, v);
  return std::string(b, r.ptr);
}

// Every epoch's training time in a run's metrics.csv, whichever call ran it.
double metrics_seconds(const std::string& path) {
  double total = 0;
  for (const MetricsRow& r : read_metrics_csv(path)) total += r.seconds;
  return total;
}

void write_summary(const std::string& path, const TrainSummary& s) {
  const auto quoted = [](const std::string& v) {  // a YAML single-quoted scalar
    std::string q = "'";
    for (char c : v) q += c == '\'' ? std::string("''") : std::string(1, c);
    return q + "'";
  };
  std::string y = "# train_run's summary: the run in this folder is finished\n";
  y += "epochs_run: " + std::to_string(s.epochs_run) + "\n";
  y += "best_mean_return: " + shortest(s.best_mean_return) + "\n";
  y += "final_mean_return: " + shortest(s.final_mean_return) + "\n";
  y += "final_success_rate: " + shortest(s.final_success_rate) + "\n";
  y += "seconds: " + shortest(s.seconds) + "\n";
  y += "total_seconds: " + shortest(s.total_seconds) + "\n";
  y += "validation_seconds: " + shortest(s.validation_seconds) + "\n";
  y += "best_checkpoint: " + quoted(s.best_checkpoint) + "\n";
  y += "best_val_checkpoint: " + quoted(s.best_val_checkpoint) + "\n";
  y += "best_val_epoch: " + std::to_string(s.best_val_epoch) + "\n";
  y += "best_val_successes: " + std::to_string(s.best_val_successes) + "\n";
  y += "best_val_drones: " + std::to_string(s.best_val_drones) + "\n";
  y += "final_checkpoint: " + quoted(s.final_checkpoint) + "\n";
  y += "metrics_csv: " + quoted(s.metrics_csv) + "\n";
  write_text_atomic(path, y);
}

TrainSummary read_summary(const std::string& path) {
  const yaml::Reader r = yaml::reader(path);
  auto num = [&](const char* k) {  // .nan is what shortest() writes for NaN
    const std::string v = r.child(k).as_string();
    return v == "nan" || v == "-nan" ? std::numeric_limits<double>::quiet_NaN() : r.child(k).as_double();
  };
  TrainSummary s;
  s.epochs_run = r.child("epochs_run").as_int();
  s.best_mean_return = num("best_mean_return");
  s.final_mean_return = num("final_mean_return");
  s.final_success_rate = num("final_success_rate");
  s.seconds = num("seconds");
  s.total_seconds = num("total_seconds");
  s.validation_seconds = num("validation_seconds");
  s.best_checkpoint = r.child("best_checkpoint").as_string();
  s.best_val_checkpoint = r.child("best_val_checkpoint").as_string();
  s.best_val_epoch = r.child("best_val_epoch").as_int();
  s.best_val_successes = r.child("best_val_successes").as_int();
  s.best_val_drones = r.child("best_val_drones").as_int();
  s.final_checkpoint = r.child("final_checkpoint").as_string();
  s.metrics_csv = r.child("metrics_csv").as_string();
  return s;
}

// The first line where two texts differ, for the error of a folder holding another config's run.
std::string first_difference(const std::string& a, const std::string& b) {
  std::istringstream sa(a), sb(b);
  std::string la, lb;
  for (int n = 1;; ++n) {
    const bool ea = !std::getline(sa, la), eb = !std::getline(sb, lb);
    if (ea && eb) return "none";
    if (ea || eb || la != lb)
      return "line " + std::to_string(n) + ": '" + (ea ? "" : la) + "' there, '" + (eb ? "" : lb) + "' now";
  }
}

}  // namespace

TrainSummary train_run(const TrainConfig& cfg, const std::string& text, const std::string& out,
                       const TrainOptions& options) {
  TrainOptions opt = options;
  if (opt.continue_run && opt.resume.empty() && fs::exists(out + "/config.yaml")) {
    const std::string old = read_text(out + "/config.yaml");
    if (old != text)
      throw Error(out + ": holds a run of another configuration (" + first_difference(old, text) +
                  "); delete the folder or choose another output folder");
    if (fs::exists(out + "/summary.yaml")) {
      if (!opt.quiet) std::printf("%s: finished run, not trained again\n", out.c_str());
      return read_summary(out + "/summary.yaml");
    }
    if (fs::exists(out + "/checkpoints/last.pt")) opt.resume = out + "/checkpoints/last.pt";
  }
  const std::shared_ptr<dist::Group> group = opt.group ? opt.group : dist::single_process_group();
  const bool root = group->is_root();
  if (root) {
    fs::remove(out + "/summary.yaml");  // training (again): the folder's run is unfinished until the end
    fs::create_directories(out + "/checkpoints");
    // The stored config: relative paths were resolved against the config's folder; keep that folder's meaning.
    write_text_atomic(out + "/config.yaml", text);
  }
  std::unique_ptr<learn::TrainEnv> env = make_env(cfg, group->rank(), group->world_size());
  const std::unique_ptr<Trainer> made =
      opt.make_trainer ? opt.make_trainer(cfg, *env) : std::make_unique<ShacTrainer>(cfg, *env);
  Trainer& trainer = *made;
  trainer.set_group(group);  // rank 0's initial weights on every rank
  trainer.set_config_text(text);
  const std::string csv = out + "/metrics.csv";
  if (!opt.resume.empty()) {
    trainer.load(opt.resume);  // every rank: the same networks, each its own envs' carry-over
    if (root) truncate_csv(csv, trainer.epoch());
    if (!opt.quiet && root)
      std::printf("resumed from %s at epoch %d%s\n", opt.resume.c_str(), trainer.epoch(),
                  trainer.epoch() > 0 && !trainer.env_state_restored()
                      ? " (envs restarted: the checkpoint holds no state for this env)"
                      : "");
  }
  if (root && (!fs::exists(csv) || opt.resume.empty()))
    write_text_atomic(csv, std::string(kMetricsCsvHeader) + "\n");
  if (root && opt.resume.empty())  // a fresh run in an old folder: no stale validated choice
    for (const char* stale : {"/checkpoints/best_val.pt", "/validation.csv", "/policy_best_val.pt"})
      fs::remove(out + stale);
  if (trainer.epoch() == 0 && opt.save_every_epoch) trainer.save(out + "/checkpoints/init.pt");
  TrainSummary sum = train_epochs(trainer, cfg.max_epochs, out, opt);
  sum.final_checkpoint = out + "/checkpoints/final.pt";
  trainer.save(sum.final_checkpoint);
  if (root && cfg.task == "nav" && opt.export_policy) {
    trainer.agent().export_policy(out + "/policy.pt");
    if (!sum.best_val_checkpoint.empty()) {  // the validated choice as well (the trainer is done with)
      trainer.load(sum.best_val_checkpoint);
      trainer.agent().export_policy(out + "/policy_best_val.pt");
    }
  }
  sum.total_seconds = metrics_seconds(csv);
  if (root) write_summary(out + "/summary.yaml", sum);  // last: its presence says the run is finished
  return sum;
}

}  // namespace gradnav::learn
