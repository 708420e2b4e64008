#include "experiments/run_lib.h"

#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "experiments/cli_learn_util.h"

namespace gradnav::cli {

namespace fs = std::filesystem;
using learn::EpochStats;
using learn::ShacTrainer;
using learn::TrainConfig;

// ------------------------------------------------------------------------------------------------ training

// New columns go at the end, so readers by column index (reward_curve, scripts/*.sh) keep working. diverged:
// envs reset this epoch because their state diverged (NaN/Inf or over max_speed); nonfinite_rewards: NaN/Inf
// rewards this epoch (learn/shac.h EpochStats).
// The *_s columns after nonfinite_rewards are the epoch's seconds per stage (learn::StageSeconds); like
// seconds and fps (columns 15, 16) they are wall-clock and differ between identical runs.
const char* const kMetricsCsvHeader =
    "epoch,mean_return,mean_length,success_rate,episodes,mean_step_reward,actor_loss,critic_loss,cenet_loss,"
    "cenet_recon,cenet_kl,grad_norm,skipped,lr,seconds,fps,diverged,diverged_total,nonfinite_rewards,"
    "render_s,encoder_s,dynamics_s,collision_s,env_other_s,policy_s,actor_backward_s,critic_s,cenet_s";

std::string metrics_csv_row(const EpochStats& s) {
  const learn::StageSeconds& t = s.stages;
  char b[768];
  std::snprintf(b, sizeof b,
                "%d,%.6g,%.6g,%.6g,%d,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%d,%.6g,%.4f,%.1f,%d,%d,%d,"
                "%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f",
                s.epoch, s.mean_return, s.mean_length, s.success_rate, s.episodes, s.mean_step_reward, s.actor_loss,
                s.critic_loss, s.cenet_loss, s.cenet_recon, s.cenet_kl, s.grad_norm, int(s.skipped), s.lr, s.seconds,
                s.fps, s.diverged, s.diverged_total, s.nonfinite_rewards, t.render, t.encoder, t.dynamics, t.collision,
                t.env_other, t.policy, t.actor_backward, t.critic, t.cenet);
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
      if (best.beaten_by(k, mean)) best = {e, k, n, mean};
    }
  }
  f.close();
  write_text_atomic(path, out);
  return best;
}

}  // namespace

TrainSummary train_epochs(ShacTrainer& trainer, int until, const std::string& out, const TrainOptions& opt) {
  const TrainConfig& cfg = trainer.config();
  TrainSummary sum;
  sum.metrics_csv = out + "/metrics.csv";
  std::ofstream metrics(sum.metrics_csv, std::ios::app);
  if (!metrics) throw Error(sum.metrics_csv + ": cannot write");
  const bool tty = isatty(fileno(stdout)) && !opt.quiet;
  const int first = trainer.epoch();
  const std::string ckpt = out + "/checkpoints";
  double best = trainer.best_mean_return();
  sum.best_mean_return = std::numeric_limits<double>::quiet_NaN();
  if (best > -1e300) sum.best_mean_return = best;
  sum.final_mean_return = std::numeric_limits<double>::quiet_NaN();
  const std::string label = opt.label.empty() ? "" : opt.label + " ";
  // Validation (TrainConfig validation.*).
  const bool validate = cfg.validation_interval > 0 && cfg.task == "nav" && until > first;
  ValidationBest val_best;
  const std::string val_csv = out + "/validation.csv";
  if (validate) val_best = resume_validation_csv(val_csv, first);
  while (trainer.epoch() < until) {
    const EpochStats st = trainer.train_epoch();
    metrics << metrics_csv_row(st) << "\n";
    metrics.flush();
    sum.seconds += st.seconds;
    sum.stages += st.stages;
    ++sum.epochs_run;
    const auto t_save = std::chrono::steady_clock::now();
    sum.final_mean_return = st.mean_return;
    sum.final_success_rate = st.success_rate;
    if (st.skipped)
      std::fprintf(stderr, "\nepoch %d: non-finite actor loss or gradient (norm %g): update skipped\n", st.epoch,
                   st.grad_norm);
    if (st.diverged)
      std::fprintf(stderr, "\nepoch %d: %d env(s) diverged (%d non-finite state, %d over max speed) and were reset "
                   "(%d so far)\n", st.epoch, st.diverged, st.diverged_nonfinite, st.diverged_speed, st.diverged_total);
    if (st.nonfinite_rewards)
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
    if (validate && (st.epoch % cfg.validation_interval == 0 || st.epoch == until)) {
      const auto t0 = std::chrono::steady_clock::now();
      EvalOptions vo;
      vo.num_envs = cfg.validation_num_envs;
      vo.seed = int64_t(cfg.validation_seed);
      vo.frames = false;
      // A fresh env each time: the same starts and dynamics at every validation (a reused env would draw new
      // ones on reset), so epoch E's result is `gradnav eval --seed <validation.seed>` of that epoch's policy.
      const std::unique_ptr<sim::NavEnv> val_env = make_nav_env(eval_env_config(cfg, vo));
      const EvalResult r = evaluate(trainer, *val_env, vo);
      std::ofstream(val_csv, std::ios::app) << st.epoch << "," << r.k << "," << r.n << "," << r.reward_mean << ","
                                            << r.reward_std << "\n";
      if (val_best.beaten_by(r.k, r.reward_mean)) {
        val_best = {st.epoch, r.k, r.n, r.reward_mean};
        trainer.save(ckpt + "/best_val.pt");
      }
      sum.validation_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (!opt.quiet && !tty)
        std::printf("%svalidation at epoch %d: %s (best %d/%d at epoch %d)\n", label.c_str(), st.epoch,
                    eval_summary_line(r).c_str(), val_best.k, val_best.n, val_best.epoch);
    }
    const double eta = sum.seconds / sum.epochs_run * (until - st.epoch);
    const int width = 24, filled = int(width * double(st.epoch - first) / std::max(1, until - first));
    char line[512];
    std::snprintf(line, sizeof line,
                  "%s[%s%s] epoch %d/%d | reward %.1f | ep len %.0f | success %.2f | %.0f fps | ETA %s", label.c_str(),
                  std::string(filled, '#').c_str(), std::string(width - filled, '.').c_str(), st.epoch, until,
                  st.mean_return, st.mean_length, st.success_rate, st.fps, fmt_duration(eta).c_str());
    if (tty) std::printf("\r%s\x1b[K", line);
    else if (!opt.quiet && (st.epoch % 10 == 0 || st.epoch == until || st.epoch == first + 1))
      std::printf("%s\n", line);
    std::fflush(stdout);
  }
  if (tty && sum.epochs_run > 0) std::printf("\n");
  if (validate && val_best.epoch >= 0 && fs::exists(ckpt + "/best_val.pt")) {
    sum.best_val_checkpoint = ckpt + "/best_val.pt";
    sum.best_val_epoch = val_best.epoch;
    sum.best_val_successes = val_best.k;
    sum.best_val_drones = val_best.n;
  }
  return sum;
}

TrainSummary train_run(const TrainConfig& cfg, const std::string& text, const std::string& out,
                       const TrainOptions& opt) {
  fs::create_directories(out + "/checkpoints");
  // The stored config: relative paths were resolved against the config's folder; keep that folder's meaning.
  write_text_atomic(out + "/config.yaml", text);
  std::unique_ptr<learn::TrainEnv> env = make_env(cfg);
  ShacTrainer trainer(cfg, *env);
  trainer.set_config_text(text);
  const std::string csv = out + "/metrics.csv";
  if (!opt.resume.empty()) {
    trainer.load(opt.resume);
    truncate_csv(csv, trainer.epoch());
    if (!opt.quiet)
      std::printf("resumed from %s at epoch %d%s\n", opt.resume.c_str(), trainer.epoch(),
                  trainer.epoch() > 0 && !trainer.env_state_restored()
                      ? " (envs restarted: the checkpoint holds no state for this env)"
                      : "");
  }
  if (!fs::exists(csv) || opt.resume.empty()) write_text_atomic(csv, std::string(kMetricsCsvHeader) + "\n");
  if (opt.resume.empty())  // a fresh run in an old folder: no stale validated choice
    for (const char* stale : {"/checkpoints/best_val.pt", "/validation.csv", "/policy_best_val.pt"})
      fs::remove(out + stale);
  if (trainer.epoch() == 0 && opt.save_every_epoch) trainer.save(out + "/checkpoints/init.pt");
  TrainSummary sum = train_epochs(trainer, cfg.max_epochs, out, opt);
  sum.final_checkpoint = out + "/checkpoints/final.pt";
  trainer.save(sum.final_checkpoint);
  if (cfg.task == "nav" && opt.export_policy) {
    trainer.export_policy(out + "/policy.pt");
    if (!sum.best_val_checkpoint.empty()) {  // the validated choice as well (the trainer is done with)
      trainer.load(sum.best_val_checkpoint);
      trainer.export_policy(out + "/policy_best_val.pt");
    }
  }
  return sum;
}

// ------------------------------------------------------------------------------------------------ evaluation

namespace {

cv::Mat to_bgr(const at::Tensor& rgb_hw3) {
  const at::Tensor u8 = (rgb_hw3.clamp(0, 1) * 255).round().to(at::kByte).contiguous();
  cv::Mat m(int(u8.size(0)), int(u8.size(1)), CV_8UC3, u8.data_ptr<uint8_t>());
  cv::Mat bgr;
  cv::cvtColor(m, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

}  // namespace

std::unique_ptr<sim::NavEnv> make_nav_env(const sim::NavEnvConfig& cfg) {
  // The reference depends on the scene and the reference settings only (planning uses its default options).
  struct Assets {
    sim::LoadedScene scene;
    planning::ReferenceTrajectory reference;
  };
  static std::map<std::string, std::shared_ptr<const Assets>> cache;
  static std::mutex mu;
  const std::string key = cfg.scene + "\n" + cfg.scene_cache_dir + "\n" + std::to_string(int(cfg.reference.source)) +
                          "\n" + cfg.reference.csv + "\n" + std::to_string(cfg.reference.speed);
  std::shared_ptr<const Assets> hit;
  {
    std::lock_guard<std::mutex> lock(mu);
    auto it = cache.find(key);
    if (it != cache.end()) hit = it->second;
  }
  if (hit) return std::make_unique<sim::NavEnv>(cfg, hit->scene.spec, hit->scene.cloud_W, hit->reference);
  auto assets = std::make_shared<Assets>();
  assets->scene = sim::load_scene(cfg);
  auto env = std::make_unique<sim::NavEnv>(cfg, assets->scene.spec, assets->scene.cloud_W);
  assets->reference = env->reference();
  std::lock_guard<std::mutex> lock(mu);
  cache.emplace(key, std::move(assets));
  return env;
}

sim::NavEnvConfig eval_env_config(const TrainConfig& cfg, const EvalOptions& opt) {
  sim::NavEnvConfig e = cfg.env;
  if (!opt.scene.empty()) e.scene = opt.scene;
  e.num_envs = opt.num_envs > 0 ? opt.num_envs : cfg.eval_num_envs;
  e.seed = opt.seed >= 0 ? std::uint64_t(opt.seed) : cfg.eval_seed;
  if (opt.episode_length > 0) e.episode_length = opt.episode_length;
  return e;
}

EvalResult evaluate(ShacTrainer& trainer, sim::NavEnv& env, const EvalOptions& opt) {
  const TrainConfig& cfg = trainer.config();
  const int64_t n = env.num_envs();
  const std::vector<Eigen::Vector3d>& wps = env.waypoints();
  EvalResult res;
  res.scene = env.scene().name;
  res.seed = env.config().seed;
  res.n = int(n);
  res.traces.resize(std::size_t(n));
  for (DroneTrace& t : res.traces) t.closest_approach.assign(wps.size(), std::numeric_limits<double>::infinity());
  learn::Policy policy = trainer.policy();
  if (opt.latent && !policy.use_cenet) throw Error("evaluate: latent recording needs a policy with CENet enabled");
  auto record = [&](DroneTrace& t, const Eigen::Vector3f& p, float speed) {
    t.p_W.push_back(p);
    t.speed.push_back(speed);
    for (std::size_t w = 0; w < wps.size(); ++w)
      t.closest_approach[w] = std::min(t.closest_approach[w], (p.cast<double>() - wps[w]).norm());
  };
  auto positions = [](const at::Tensor& priv) {
    return priv.slice(1, sim::obs_layout::kPrivPosition, sim::obs_layout::kPrivPosition + 3).to(at::kFloat).contiguous();
  };
  // The trainer's LibTorch thread count, as in training (building a NavEnv sets its own render thread count).
  torch::set_num_threads(cfg.num_threads);
  torch::NoGradGuard ng;
  sim::Observation obs = env.reset();
  torch::Tensor hist = trainer.new_history(n), prev = torch::zeros({n, 4});
  torch::Tensor fresh = torch::ones({n}, torch::kBool);
  {
    const at::Tensor p = positions(obs.privileged);
    for (int64_t i = 0; i < n; ++i) {
      const float* q = p.data_ptr<float>() + 3 * i;
      record(res.traces[std::size_t(i)], Eigen::Vector3f(q[0], q[1], q[2]), 0.0f);
    }
  }
  int finished = 0;
  for (int t = 0; t < env.config().episode_length + 1 && finished < n; ++t) {
    if (opt.frames && obs.rgb.defined() && !res.traces[0].done && t % 4 == 0) res.frames.push_back(to_bgr(obs.rgb[0]));
    const torch::Tensor act = trainer.act_eval(obs, hist);
    if (opt.latent) {
      const torch::Tensor z = policy.cenet->forward(hist, false).mu.to(torch::kFloat).contiguous();
      const int64_t L = z.size(1);
      for (int64_t i = 0; i < n; ++i) {
        DroneTrace& tr = res.traces[std::size_t(i)];
        if (tr.done) continue;
        const float* zi = z.data_ptr<float>() + L * i;
        tr.z.emplace_back(zi, zi + L);
      }
    }
    const torch::Tensor a_f =
        cfg.lpf >= 1.0 ? act : torch::where(fresh.unsqueeze(1), act, cfg.lpf * act + (1 - cfg.lpf) * prev);
    sim::StepResult r = env.step(a_f);
    prev = a_f;
    fresh = r.terminated.logical_or(r.truncated);
    const at::Tensor p = positions(r.final.privileged);
    const at::Tensor v = r.final.privileged.slice(1, sim::obs_layout::kVelocity, sim::obs_layout::kVelocity + 3)
                             .norm(2, 1)
                             .to(at::kFloat)
                             .contiguous();
    for (int64_t i = 0; i < n; ++i) {
      DroneTrace& tr = res.traces[std::size_t(i)];
      if (tr.done) continue;
      const float* q = p.data_ptr<float>() + 3 * i;
      record(tr, Eigen::Vector3f(q[0], q[1], q[2]), v.data_ptr<float>()[i]);
    }
    for (const sim::EpisodeSummary& s : r.finished) {
      DroneTrace& tr = res.traces[std::size_t(s.env)];
      if (tr.done) continue;
      tr.summary = s;
      tr.done = true;
      ++finished;
    }
    hist = torch::where(fresh.view({n, 1, 1}), torch::zeros_like(hist), hist);
    obs = r.next;
  }
  double mean = 0, sq = 0;
  for (const DroneTrace& t : res.traces) {
    res.k += t.summary.success;
    mean += t.summary.episode_return;
    sq += t.summary.episode_return * t.summary.episode_return;
  }
  mean /= double(n);
  res.reward_mean = mean;
  res.reward_std = std::sqrt(std::max(0.0, sq / double(n) - mean * mean));
  return res;
}

LoadedPolicy load_policy(const std::string& checkpoint, const std::string& config_path, const EvalOptions& opt) {
  const fs::path run = fs::path(checkpoint).parent_path().parent_path();
  LoadedPolicy lp;
  lp.cfg = config_path.empty()
               ? TrainConfig::parse(ShacTrainer::read_config_text(checkpoint), (run / "config.yaml").string())
               : TrainConfig::load(config_path);
  if (lp.cfg.task != "nav")
    throw Error(checkpoint + ": evaluation needs a nav-task checkpoint (this one is " + lp.cfg.task + ")");
  lp.env = std::make_unique<learn::NavEnvAdapter>(make_nav_env(eval_env_config(lp.cfg, opt)));
  lp.trainer = std::make_unique<ShacTrainer>(lp.cfg, *lp.env);
  lp.trainer->load(checkpoint);
  return lp;
}

std::string eval_summary_line(const EvalResult& r) {
  char b[160];
  std::snprintf(b, sizeof b, "success %d/%d, reward %.1f ± %.1f", r.k, r.n, r.reward_mean, r.reward_std);
  return b;
}

void write_eval_report(const std::string& out, const EvalResult& res, const sim::NavEnv& env, const std::string& what,
                       const std::string& metrics_csv, bool figures) {
  fs::create_directories(out);
  const std::size_t nw = env.waypoints().size();
  std::ostringstream table;
  table << "env,success,reason,length,return,waypoints_reached,num_waypoints,min_clearance";
  for (std::size_t w = 0; w < nw; ++w) table << ",closest_wp" << w + 1;
  table << "\n";
  for (const DroneTrace& t : res.traces) {
    table << t.summary.env << "," << int(t.summary.success) << "," << sim::termination_name(t.summary.reason) << ","
          << t.summary.length << "," << t.summary.episode_return << "," << t.summary.waypoints_reached << ","
          << t.summary.num_waypoints << "," << t.summary.min_clearance;
    for (double d : t.closest_approach) table << "," << d;
    table << "\n";
  }
  write_text_atomic(out + "/eval.csv", table.str());
  std::ostringstream md;
  char b[512];
  std::snprintf(b, sizeof b,
                "# Evaluation of %s\n\nscene %s, %d drones (seed %llu), deterministic policy\n\n"
                "| success | reward (mean ± std) |\n|---|---|\n| %d/%d | %.1f ± %.1f |\n\n",
                what.c_str(), res.scene.c_str(), res.n, (unsigned long long)res.seed, res.k, res.n, res.reward_mean,
                res.reward_std);
  md << b;
  std::snprintf(b, sizeof b, "Closest approach: the least distance (m) of the drone to each of the %d waypoints over "
                "its episode (success needs each within %.2f m, in order).\n\n", int(nw),
                env.config().success.waypoint_radius);
  md << b;
  md << "| env | success | end | steps | return | waypoints | min clearance (m) | closest approach (m) |\n"
        "|---|---|---|---|---|---|---|---|\n";
  for (const DroneTrace& t : res.traces) {
    std::string closest;
    for (double d : t.closest_approach) {
      char c[32];
      std::snprintf(c, sizeof c, "%s%.2f", closest.empty() ? "" : " / ", d);
      closest += c;
    }
    std::snprintf(b, sizeof b, "| %d | %s | %s | %d | %.1f | %d/%d | %.2f | %s |\n", t.summary.env,
                  t.summary.success ? "yes" : "no", sim::termination_name(t.summary.reason), t.summary.length,
                  t.summary.episode_return, t.summary.waypoints_reached, t.summary.num_waypoints,
                  t.summary.min_clearance, closest.c_str());
    md << b;
  }
  write_text_atomic(out + "/eval.md", md.str());
  // Every drone's path, for plots and analysis of one's own (step 0 = the start).
  std::ostringstream traj;
  traj << "env,step,x,y,z,speed\n";
  for (std::size_t e = 0; e < res.traces.size(); ++e) {
    const DroneTrace& t = res.traces[e];
    for (std::size_t k = 0; k < t.p_W.size(); ++k) {
      std::snprintf(b, sizeof b, "%zu,%zu,%.4f,%.4f,%.4f,%.4f\n", e, k, t.p_W[k].x(), t.p_W[k].y(), t.p_W[k].z(),
                    t.speed[k]);
      traj << b;
    }
  }
  write_text_atomic(out + "/trajectories.csv", traj.str());
  if (figures) {
    top_view(out + "/top_view.png", env, res.traces);
    frame_strip(out + "/first_person.png", res.frames);
    reward_curve(metrics_csv, out + "/reward_curve.png");
  }
}

// ------------------------------------------------------------------------------------------------ figures

namespace {

cv::Scalar speed_color(float s, float s_max) {
  const float f = std::clamp(s / std::max(1e-3f, s_max), 0.0f, 1.0f);
  cv::Mat px(1, 1, CV_8UC1, cv::Scalar(int(f * 255)));
  cv::Mat c;
  cv::applyColorMap(px, c, cv::COLORMAP_JET);
  const cv::Vec3b v = c.at<cv::Vec3b>(0, 0);
  return cv::Scalar(v[0], v[1], v[2]);
}

}  // namespace

cv::Mat top_view_image(const sim::NavEnv& env, const std::vector<DroneTrace>& traces, const std::string& title) {
  const SceneSpec& sc = env.scene();
  const Eigen::Vector3d lo = sc.bounds_W.min(), hi = sc.bounds_W.max();
  const double ppm = std::min(1200.0 / std::max(1e-3, hi.x() - lo.x()), 700.0 / std::max(1e-3, hi.y() - lo.y()));
  const int W = int((hi.x() - lo.x()) * ppm) + 1, H = int((hi.y() - lo.y()) * ppm) + 1;
  const int margin_r = 90;
  cv::Mat img(H + 40, W + margin_r, CV_8UC3, cv::Scalar(255, 255, 255));
  auto px = [&](double x, double y) { return cv::Point(int((x - lo.x()) * ppm), 40 + int((hi.y() - y) * ppm)); };
  // Obstacles between knee and head height (the floor and ceiling would cover the whole view).
  const double zlo = lo.z() + 0.3, zhi = std::min(hi.z() - 0.3, lo.z() + 2.5);
  for (const Eigen::Vector3f& q : env.obstacles().points())
    if (q.z() > zlo && q.z() < zhi) cv::circle(img, px(q.x(), q.y()), 1, cv::Scalar(150, 150, 150), cv::FILLED);
  const auto& ref = env.reference().samples;
  for (std::size_t i = 1; i < ref.size(); ++i)
    cv::line(img, px(ref[i - 1].p_W.x(), ref[i - 1].p_W.y()), px(ref[i].p_W.x(), ref[i].p_W.y()), cv::Scalar(0, 0, 0),
             1, cv::LINE_AA);
  const double rad = env.config().success.waypoint_radius;
  for (const Eigen::Vector3d& w : env.waypoints())
    cv::circle(img, px(w.x(), w.y()), std::max(2, int(rad * ppm)), cv::Scalar(0, 160, 0), 2, cv::LINE_AA);
  float s_max = 0.0f;
  for (const DroneTrace& t : traces)
    for (float s : t.speed) s_max = std::max(s_max, s);
  for (const DroneTrace& t : traces) {
    for (std::size_t i = 1; i < t.p_W.size(); ++i)
      cv::line(img, px(t.p_W[i - 1].x(), t.p_W[i - 1].y()), px(t.p_W[i].x(), t.p_W[i].y()),
               speed_color(t.speed[i], s_max), 2, cv::LINE_AA);
    if (!t.p_W.empty()) {
      const cv::Point end = px(t.p_W.back().x(), t.p_W.back().y());
      if (t.summary.success) cv::circle(img, end, 5, cv::Scalar(0, 160, 0), cv::FILLED);
      else cv::drawMarker(img, end, cv::Scalar(0, 0, 220), cv::MARKER_TILTED_CROSS, 12, 2);
    }
  }
  // Colour bar.
  for (int y = 0; y < H - 20; ++y) {
    const float f = 1.0f - float(y) / float(H - 20);
    cv::line(img, cv::Point(W + 20, 50 + y), cv::Point(W + 40, 50 + y), speed_color(f * s_max, s_max));
  }
  char b[256];
  std::snprintf(b, sizeof b, "%.1f m/s", s_max);
  cv::putText(img, b, cv::Point(W + 5, 45), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0));
  cv::putText(img, "0", cv::Point(W + 45, 40 + H - 20), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0));
  int k = 0;
  for (const DroneTrace& t : traces) k += t.summary.success;
  if (title.empty()) {
    std::snprintf(b, sizeof b, "%s: top view, speed-coloured, success %d/%d", sc.name.c_str(), k, int(traces.size()));
  } else {
    // OpenCV's Hershey fonts are ASCII only.
    std::string t;
    for (std::size_t i = 0; i < title.size(); ++i) {
      if (title.compare(i, 2, "\u00b1") == 0) t += "+/-", ++i;
      else if (static_cast<unsigned char>(title[i]) < 0x80) t += title[i];
      else if ((static_cast<unsigned char>(title[i]) & 0xC0) != 0x80) t += '?';
    }
    std::snprintf(b, sizeof b, "%s", t.c_str());
  }
  cv::putText(img, b, cv::Point(10, 25), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  return img;
}

void top_view(const std::string& path, const sim::NavEnv& env, const std::vector<DroneTrace>& traces,
              const std::string& title) {
  cv::imwrite(path, top_view_image(env, traces, title));
}

void frame_strip(const std::string& path, const std::vector<cv::Mat>& frames) {
  if (frames.empty()) return;
  const int cols = 4, scale = 4;
  const int n = std::min<int>(8, int(frames.size()));
  std::vector<cv::Mat> picked;
  for (int i = 0; i < n; ++i) picked.push_back(frames[std::size_t(i) * (frames.size() - 1) / std::max(1, n - 1)]);
  const int w = picked[0].cols * scale, h = picked[0].rows * scale;
  const int rows = (n + cols - 1) / cols;
  cv::Mat strip(rows * h, cols * w, CV_8UC3, cv::Scalar(0, 0, 0));
  for (int i = 0; i < n; ++i) {
    cv::Mat big;
    cv::resize(picked[i], big, cv::Size(w, h), 0, 0, cv::INTER_NEAREST);
    big.copyTo(strip(cv::Rect((i % cols) * w, (i / cols) * h, w, h)));
  }
  cv::imwrite(path, strip);
}

namespace {

// epoch, mean return, success rate of each metrics CSV row with a finite mean return.
void read_curve(const std::string& csv, std::vector<double>* ep, std::vector<double>* ret, std::vector<double>* suc) {
  std::ifstream f(csv);
  if (!f) return;
  std::string line;
  std::getline(f, line);
  while (std::getline(f, line)) {
    std::stringstream s(line);
    std::string c;
    std::vector<double> v;
    while (std::getline(s, c, ',')) v.push_back(std::atof(c.c_str()));
    if (v.size() < 4 || !std::isfinite(v[1])) continue;
    ep->push_back(v[0]);
    ret->push_back(v[1]);
    suc->push_back(v[3]);
  }
}

}  // namespace

void reward_curve(const std::string& csv, const std::string& path) {
  std::vector<double> ep, ret, suc;
  read_curve(csv, &ep, &ret, &suc);
  if (ep.size() < 2) return;
  const int W = 800, H = 400, L = 70, R = 60, T = 30, B = 50;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  const double rmin = *std::min_element(ret.begin(), ret.end()), rmax = *std::max_element(ret.begin(), ret.end());
  const double e0 = ep.front(), e1 = ep.back();
  auto X = [&](double e) { return L + int((e - e0) / std::max(1e-9, e1 - e0) * (W - L - R)); };
  auto Yr = [&](double r) { return H - B - int((r - rmin) / std::max(1e-9, rmax - rmin) * (H - T - B)); };
  auto Ys = [&](double s) { return H - B - int(s * (H - T - B)); };
  cv::rectangle(img, cv::Point(L, T), cv::Point(W - R, H - B), cv::Scalar(0, 0, 0));
  for (std::size_t i = 1; i < ep.size(); ++i) {
    cv::line(img, {X(ep[i - 1]), Yr(ret[i - 1])}, {X(ep[i]), Yr(ret[i])}, cv::Scalar(200, 80, 0), 2, cv::LINE_AA);
    cv::line(img, {X(ep[i - 1]), Ys(suc[i - 1])}, {X(ep[i]), Ys(suc[i])}, cv::Scalar(0, 150, 0), 1, cv::LINE_AA);
  }
  char b[128];
  const auto put = [&](const std::string& s, cv::Point p, cv::Scalar c) {
    cv::putText(img, s, p, cv::FONT_HERSHEY_SIMPLEX, 0.45, c, 1, cv::LINE_AA);
  };
  std::snprintf(b, sizeof b, "%.0f", rmax);
  put(b, {5, T + 5}, cv::Scalar(200, 80, 0));
  std::snprintf(b, sizeof b, "%.0f", rmin);
  put(b, {5, H - B}, cv::Scalar(200, 80, 0));
  put("1.0", {W - R + 5, T + 5}, cv::Scalar(0, 150, 0));
  put("0.0", {W - R + 5, H - B}, cv::Scalar(0, 150, 0));
  std::snprintf(b, sizeof b, "epoch %.0f", e0);
  put(b, {L, H - B + 20}, cv::Scalar(0, 0, 0));
  std::snprintf(b, sizeof b, "epoch %.0f", e1);
  put(b, {W - R - 80, H - B + 20}, cv::Scalar(0, 0, 0));
  put("mean episode return (last 100 episodes)", {L, 20}, cv::Scalar(200, 80, 0));
  put("success rate", {L + 360, 20}, cv::Scalar(0, 150, 0));
  cv::imwrite(path, img);
}

void reward_curves(const std::string& path, const std::string& title,
                   const std::vector<std::pair<std::string, std::string>>& label_csv) {
  struct Series {
    std::string label;
    std::vector<double> ep, ret, suc;
  };
  std::vector<Series> series;
  double e0 = 1e300, e1 = -1e300, r0 = 1e300, r1 = -1e300;
  for (const auto& [label, csv] : label_csv) {
    Series s;
    s.label = label;
    read_curve(csv, &s.ep, &s.ret, &s.suc);
    if (s.ep.size() < 2) continue;
    e0 = std::min(e0, s.ep.front()), e1 = std::max(e1, s.ep.back());
    r0 = std::min(r0, *std::min_element(s.ret.begin(), s.ret.end()));
    r1 = std::max(r1, *std::max_element(s.ret.begin(), s.ret.end()));
    series.push_back(std::move(s));
  }
  if (series.empty()) return;
  const int W = 900, H = 450, L = 80, R = 30, T = 40, B = 50;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  auto X = [&](double e) { return L + int((e - e0) / std::max(1e-9, e1 - e0) * (W - L - R)); };
  auto Y = [&](double r) { return H - B - int((r - r0) / std::max(1e-9, r1 - r0) * (H - T - B)); };
  const auto put = [&](const std::string& t, cv::Point p, cv::Scalar c, double scale = 0.45) {
    cv::putText(img, t, p, cv::FONT_HERSHEY_SIMPLEX, scale, c, 1, cv::LINE_AA);
  };
  cv::rectangle(img, cv::Point(L, T), cv::Point(W - R, H - B), cv::Scalar(0, 0, 0));
  const cv::Scalar colors[] = {{200, 80, 0}, {0, 140, 0}, {0, 0, 210}, {160, 0, 160}, {0, 140, 200}, {90, 90, 90}};
  for (std::size_t k = 0; k < series.size(); ++k) {
    const Series& s = series[k];
    for (std::size_t i = 1; i < s.ep.size(); ++i)
      cv::line(img, {X(s.ep[i - 1]), Y(s.ret[i - 1])}, {X(s.ep[i]), Y(s.ret[i])}, colors[k % 6], 2, cv::LINE_AA);
  }
  // Legend in a box at the lower right (returns rise over training, towards the upper right).
  const int lw = 220, lh = 20 * int(series.size()) + 10, lx = W - R - lw - 8, ly = H - B - lh - 8;
  cv::rectangle(img, {lx, ly}, {lx + lw, ly + lh}, cv::Scalar(255, 255, 255), cv::FILLED);
  cv::rectangle(img, {lx, ly}, {lx + lw, ly + lh}, cv::Scalar(120, 120, 120));
  for (std::size_t k = 0; k < series.size(); ++k) {
    const int y = ly + 18 + 20 * int(k);
    cv::line(img, {lx + 8, y - 4}, {lx + 38, y - 4}, colors[k % 6], 3, cv::LINE_AA);
    put(series[k].label, {lx + 46, y}, cv::Scalar(0, 0, 0));
  }
  char b[64];
  std::snprintf(b, sizeof b, "%.0f", r1);
  put(b, {5, T + 5}, cv::Scalar(0, 0, 0));
  std::snprintf(b, sizeof b, "%.0f", r0);
  put(b, {5, H - B}, cv::Scalar(0, 0, 0));
  std::snprintf(b, sizeof b, "epoch %.0f", e0);
  put(b, {L, H - B + 20}, cv::Scalar(0, 0, 0));
  std::snprintf(b, sizeof b, "epoch %.0f", e1);
  put(b, {W - R - 80, H - B + 20}, cv::Scalar(0, 0, 0));
  put(title + " - mean training return (last 100 episodes)", {L, 25}, cv::Scalar(0, 0, 0), 0.5);
  cv::imwrite(path, img);
}

void write_stacked(const std::string& path, const std::vector<cv::Mat>& images_in, double scale) {
  if (images_in.empty()) return;
  std::vector<cv::Mat> images;
  for (const cv::Mat& m : images_in) {
    cv::Mat r;
    if (scale != 1.0) cv::resize(m, r, cv::Size(), scale, scale, cv::INTER_AREA);
    else r = m;
    images.push_back(r);
  }
  int w = 0, h = 0;
  for (const cv::Mat& m : images) w = std::max(w, m.cols), h += m.rows;
  cv::Mat out(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  int y = 0;
  for (const cv::Mat& m : images) {
    m.copyTo(out(cv::Rect(0, y, m.cols, m.rows)));
    y += m.rows;
  }
  cv::imwrite(path, out);
}

}  // namespace gradnav::cli
