// gradnav train | eval: GRaD-Nav training (learn/shac.h) with progress, metrics CSV and checkpoints, and the
// paper's evaluation protocol (Sec. IV-B) with figures.
#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "experiments/cli_learn_util.h"
#include "experiments/commands.h"
#include "learn/hover_env.h"
#include "learn/shac.h"
#include "learn/train_config.h"
#include "render/error.h"

namespace gradnav::cli {

namespace {

namespace fs = std::filesystem;
using learn::EpochStats;
using learn::ShacTrainer;
using learn::TrainConfig;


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
const char* kCsvHeader =
    "epoch,mean_return,mean_length,success_rate,episodes,mean_step_reward,actor_loss,critic_loss,cenet_loss,"
    "cenet_recon,cenet_kl,grad_norm,skipped,lr,seconds,fps,diverged,diverged_total,nonfinite_rewards";

std::string csv_row(const EpochStats& s) {
  char b[512];
  std::snprintf(b, sizeof b, "%d,%.6g,%.6g,%.6g,%d,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%d,%.6g,%.4f,%.1f,%d,%d,%d",
                s.epoch, s.mean_return, s.mean_length, s.success_rate, s.episodes, s.mean_step_reward, s.actor_loss,
                s.critic_loss, s.cenet_loss, s.cenet_recon, s.cenet_kl, s.grad_norm, int(s.skipped), s.lr, s.seconds,
                s.fps, s.diverged, s.diverged_total, s.nonfinite_rewards);
  return b;
}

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
      const std::string current = kCsvHeader;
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

void register_train(CLI::App& app) {
  struct Args {
    std::string config, out, resume;
    int epochs = 0;
    bool quiet = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("train", "Train a GRaD-Nav policy (SHAC through the differentiable simulator)");
  cmd->add_option("--config", a->config, "Experiment YAML (experiments/configs/default.yaml)")->required();
  cmd->add_option("-o,--out", a->out, "Run folder (default results/train/<config name>)");
  cmd->add_option("--resume", a->resume, "Continue from a checkpoint (e.g. <run>/checkpoints/last.pt)");
  cmd->add_option("--epochs", a->epochs, "Override max_epochs");
  cmd->add_flag("-q,--quiet", a->quiet, "No progress bar");
  cmd->callback([a] {
    std::string text = read_text(a->config);
    TrainConfig cfg = TrainConfig::load(a->config);
    if (a->epochs > 0) {
      cfg.max_epochs = a->epochs;
      text += "\nmax_epochs: " + std::to_string(a->epochs) + "  # --epochs\n";
    }
    const std::string out = a->out.empty() ? "results/train/" + fs::path(a->config).stem().string() : a->out;
    fs::create_directories(out + "/checkpoints");
    // The stored config: relative paths were resolved against the config's folder; keep that folder's meaning.
    write_text_atomic(out + "/config.yaml", text);
    std::unique_ptr<learn::TrainEnv> env = make_env(cfg);
    ShacTrainer trainer(cfg, *env);
    trainer.set_config_text(text);
    const std::string csv = out + "/metrics.csv";
    if (!a->resume.empty()) {
      trainer.load(a->resume);
      truncate_csv(csv, trainer.epoch());
      std::printf("resumed from %s at epoch %d%s\n", a->resume.c_str(), trainer.epoch(),
                  trainer.epoch() > 0 && !trainer.env_state_restored()
                      ? " (envs restarted: the checkpoint holds no state for this env)"
                      : "");
    }
    if (!fs::exists(csv) || a->resume.empty()) write_text_atomic(csv, std::string(kCsvHeader) + "\n");
    std::ofstream metrics(csv, std::ios::app);
    const bool tty = isatty(fileno(stdout)) && !a->quiet;
    if (trainer.epoch() == 0) trainer.save(out + "/checkpoints/init.pt");
    double elapsed = 0.0;
    int done_here = 0;
    double best = trainer.best_mean_return();
    EpochStats st;
    while (trainer.epoch() < cfg.max_epochs) {
      st = trainer.train_epoch();
      metrics << csv_row(st) << "\n";
      metrics.flush();
      elapsed += st.seconds;
      ++done_here;
      if (st.skipped) std::fprintf(stderr, "\nepoch %d: non-finite actor loss or gradient (norm %g): update skipped\n",
                                   st.epoch, st.grad_norm);
      if (st.diverged)
        std::fprintf(stderr, "\nepoch %d: %d env(s) diverged (%d non-finite state, %d over max speed) and were reset "
                     "(%d so far)\n", st.epoch, st.diverged, st.diverged_nonfinite, st.diverged_speed,
                     st.diverged_total);
      if (st.nonfinite_rewards)
        std::fprintf(stderr, "\nepoch %d: %d NaN/Inf reward(s) (%d so far)\n", st.epoch, st.nonfinite_rewards,
                     st.nonfinite_rewards_total);
      if (std::isfinite(st.mean_return) && st.mean_return > best) {
        best = st.mean_return;
        trainer.save(out + "/checkpoints/best.pt");
      }
      if (cfg.save_interval > 0 && st.epoch % cfg.save_interval == 0)
        trainer.save(out + "/checkpoints/epoch_" + std::to_string(st.epoch) + ".pt");
      trainer.save(out + "/checkpoints/last.pt");
      const double eta = elapsed / done_here * (cfg.max_epochs - st.epoch);
      const int width = 24, filled = int(width * double(st.epoch) / cfg.max_epochs);
      char line[512];
      std::snprintf(line, sizeof line,
                    "[%s%s] epoch %d/%d | reward %.1f | ep len %.0f | success %.2f | %.0f fps | ETA %s",
                    std::string(filled, '#').c_str(), std::string(width - filled, '.').c_str(), st.epoch,
                    cfg.max_epochs, st.mean_return, st.mean_length, st.success_rate, st.fps, fmt_duration(eta).c_str());
      if (tty) std::printf("\r%s\x1b[K", line);
      else if (!a->quiet && (st.epoch % 10 == 0 || st.epoch == cfg.max_epochs || st.epoch == 1)) std::printf("%s\n", line);
      std::fflush(stdout);
    }
    if (tty) std::printf("\n");
    trainer.save(out + "/checkpoints/final.pt");
    if (cfg.task == "nav") trainer.export_policy(out + "/policy.pt");
    std::printf("trained %d epochs in %s; best mean return %.1f; checkpoints in %s/checkpoints, metrics %s\n",
                done_here, fmt_duration(elapsed).c_str(), best, out.c_str(), csv.c_str());
  });
}

// ------------------------------------------------------------------------------------------------ evaluation

struct EnvTrace {
  std::vector<Eigen::Vector3f> p;
  std::vector<float> speed;
  sim::EpisodeSummary summary;
  bool done = false;
};

cv::Scalar speed_color(float s, float s_max) {
  const float f = std::clamp(s / std::max(1e-3f, s_max), 0.0f, 1.0f);
  cv::Mat px(1, 1, CV_8UC1, cv::Scalar(int(f * 255)));
  cv::Mat c;
  cv::applyColorMap(px, c, cv::COLORMAP_JET);
  const cv::Vec3b v = c.at<cv::Vec3b>(0, 0);
  return cv::Scalar(v[0], v[1], v[2]);
}

void top_view(const std::string& path, const sim::NavEnv& env, const std::vector<EnvTrace>& traces) {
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
  for (const EnvTrace& t : traces)
    for (float s : t.speed) s_max = std::max(s_max, s);
  for (const EnvTrace& t : traces) {
    for (std::size_t i = 1; i < t.p.size(); ++i)
      cv::line(img, px(t.p[i - 1].x(), t.p[i - 1].y()), px(t.p[i].x(), t.p[i].y()), speed_color(t.speed[i], s_max), 2,
               cv::LINE_AA);
    if (!t.p.empty()) {
      const cv::Point end = px(t.p.back().x(), t.p.back().y());
      if (t.summary.success) cv::circle(img, end, 5, cv::Scalar(0, 160, 0), cv::FILLED);
      else cv::drawMarker(img, end, cv::Scalar(0, 0, 220), cv::MARKER_TILTED_CROSS, 12, 2);
    }
  }
  // Colour bar.
  for (int y = 0; y < H - 20; ++y) {
    const float f = 1.0f - float(y) / float(H - 20);
    cv::line(img, cv::Point(W + 20, 50 + y), cv::Point(W + 40, 50 + y), speed_color(f * s_max, s_max));
  }
  char b[64];
  std::snprintf(b, sizeof b, "%.1f m/s", s_max);
  cv::putText(img, b, cv::Point(W + 5, 45), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0));
  cv::putText(img, "0", cv::Point(W + 45, 40 + H - 20), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0));
  int k = 0;
  for (const EnvTrace& t : traces) k += t.summary.success;
  std::snprintf(b, sizeof b, "%s: top view, speed-coloured, success %d/%d", sc.name.c_str(), k, int(traces.size()));
  cv::putText(img, b, cv::Point(10, 25), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::imwrite(path, img);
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

// Mean return and success rate per epoch from a training metrics CSV.
void reward_curve(const std::string& csv, const std::string& path) {
  std::ifstream f(csv);
  if (!f) return;
  std::string line;
  std::getline(f, line);
  std::vector<double> ep, ret, suc;
  while (std::getline(f, line)) {
    std::stringstream s(line);
    std::string c;
    std::vector<double> v;
    while (std::getline(s, c, ',')) v.push_back(std::atof(c.c_str()));
    if (v.size() < 4 || !std::isfinite(v[1])) continue;
    ep.push_back(v[0]);
    ret.push_back(v[1]);
    suc.push_back(v[3]);
  }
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

cv::Mat to_bgr(const at::Tensor& rgb_hw3) {
  const at::Tensor u8 = (rgb_hw3.clamp(0, 1) * 255).round().to(at::kByte).contiguous();
  cv::Mat m(int(u8.size(0)), int(u8.size(1)), CV_8UC3, u8.data_ptr<uint8_t>());
  cv::Mat bgr;
  cv::cvtColor(m, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

void register_eval(CLI::App& app) {
  struct Args {
    std::string checkpoint, out, config, scene, metrics;
    int num_envs = 0;
    int seed = -1;
    bool no_figures = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("eval", "Evaluate a trained policy (paper Sec. IV-B: 10 drones, success k/10)");
  cmd->add_option("--checkpoint", a->checkpoint, "A checkpoint of `gradnav train` (e.g. <run>/checkpoints/best.pt)")
      ->required();
  cmd->add_option("-o,--out", a->out, "Output folder (default <run>/eval)");
  cmd->add_option("--config", a->config, "Experiment YAML (default: the one stored in the checkpoint)");
  cmd->add_option("--scene", a->scene, "Evaluate on another scene (named or YAML)");
  cmd->add_option("--num-envs", a->num_envs, "Drones (default eval.num_envs, 10)");
  cmd->add_option("--seed", a->seed, "Seed of starts and dynamics (default eval.seed)");
  cmd->add_option("--metrics", a->metrics, "Training metrics CSV for the reward curve (default <run>/metrics.csv)");
  cmd->add_flag("--no-figures", a->no_figures, "Skip the figures");
  cmd->callback([a] {
    const fs::path ck(a->checkpoint);
    const fs::path run = ck.parent_path().parent_path();
    TrainConfig cfg = a->config.empty() ? TrainConfig::parse(ShacTrainer::read_config_text(a->checkpoint),
                                                             (run / "config.yaml").string())
                                        : TrainConfig::load(a->config);
    if (cfg.task != "nav") throw Error(a->checkpoint + ": eval needs a nav-task checkpoint (this one is " + cfg.task + ")");
    if (!a->scene.empty()) cfg.env.scene = a->scene;
    cfg.env.num_envs = a->num_envs > 0 ? a->num_envs : cfg.eval_num_envs;
    cfg.env.seed = a->seed >= 0 ? std::uint64_t(a->seed) : cfg.eval_seed;
    const std::string out = a->out.empty() ? (run / "eval").string() : a->out;
    fs::create_directories(out);
    auto nav_owned = std::make_unique<sim::NavEnv>(cfg.env);
    sim::NavEnv* nav = nav_owned.get();
    learn::NavEnvAdapter env(std::move(nav_owned));
    ShacTrainer trainer(cfg, env);
    trainer.load(a->checkpoint);
    const int64_t n = cfg.env.num_envs;
    std::vector<EnvTrace> traces(n);
    std::vector<cv::Mat> frames;
    torch::NoGradGuard ng;
    sim::Observation obs = env.reset();
    torch::Tensor hist = trainer.new_history(n), prev = torch::zeros({n, 4});
    torch::Tensor fresh = torch::ones({n}, torch::kBool);
    {
      const at::Tensor p = obs.privileged.slice(1, sim::obs_layout::kPrivPosition, sim::obs_layout::kPrivPosition + 3);
      for (int64_t i = 0; i < n; ++i)
        traces[i].p.emplace_back(p[i][0].item<float>(), p[i][1].item<float>(), p[i][2].item<float>()), traces[i].speed.push_back(0.0f);
    }
    int finished = 0;
    for (int t = 0; t < cfg.env.episode_length + 1 && finished < n; ++t) {
      if (obs.rgb.defined() && !traces[0].done && t % 4 == 0) frames.push_back(to_bgr(obs.rgb[0]));
      const torch::Tensor act = trainer.act_eval(obs, hist);
      const torch::Tensor a_f = cfg.lpf >= 1.0 ? act : torch::where(fresh.unsqueeze(1), act, cfg.lpf * act + (1 - cfg.lpf) * prev);
      sim::StepResult r = env.step(a_f);
      prev = a_f;
      fresh = r.terminated.logical_or(r.truncated);
      const at::Tensor p = r.final.privileged.slice(1, sim::obs_layout::kPrivPosition, sim::obs_layout::kPrivPosition + 3);
      const at::Tensor v = r.final.privileged.slice(1, sim::obs_layout::kVelocity, sim::obs_layout::kVelocity + 3).norm(2, 1);
      for (int64_t i = 0; i < n; ++i) {
        if (traces[i].done) continue;
        traces[i].p.emplace_back(p[i][0].item<float>(), p[i][1].item<float>(), p[i][2].item<float>());
        traces[i].speed.push_back(v[i].item<float>());
      }
      for (const sim::EpisodeSummary& s : r.finished) {
        if (traces[s.env].done) continue;
        traces[s.env].summary = s;
        traces[s.env].done = true;
        ++finished;
      }
      hist = torch::where(fresh.view({n, 1, 1}), torch::zeros_like(hist), hist);
      obs = r.next;
    }
    // Report.
    int k = 0;
    double mean = 0, sq = 0;
    std::ostringstream table;
    table << "env,success,reason,length,return,waypoints_reached,num_waypoints,min_clearance\n";
    for (const EnvTrace& t : traces) {
      k += t.summary.success;
      mean += t.summary.episode_return;
      sq += t.summary.episode_return * t.summary.episode_return;
      table << t.summary.env << "," << int(t.summary.success) << "," << sim::termination_name(t.summary.reason) << ","
            << t.summary.length << "," << t.summary.episode_return << "," << t.summary.waypoints_reached << ","
            << t.summary.num_waypoints << "," << t.summary.min_clearance << "\n";
    }
    mean /= double(n);
    const double sd = std::sqrt(std::max(0.0, sq / double(n) - mean * mean));
    write_text_atomic(out + "/eval.csv", table.str());
    std::ostringstream md;
    char b[512];
    std::snprintf(b, sizeof b,
                  "# Evaluation of %s\n\nscene %s, %d drones (seed %llu), deterministic policy\n\n"
                  "| success | reward (mean ± std) |\n|---|---|\n| %d/%d | %.1f ± %.1f |\n\n",
                  a->checkpoint.c_str(), nav->scene().name.c_str(), int(n), (unsigned long long)cfg.env.seed, k,
                  int(n), mean, sd);
    md << b << "| env | success | end | steps | return | waypoints | min clearance (m) |\n|---|---|---|---|---|---|---|\n";
    for (const EnvTrace& t : traces) {
      std::snprintf(b, sizeof b, "| %d | %s | %s | %d | %.1f | %d/%d | %.2f |\n", t.summary.env,
                    t.summary.success ? "yes" : "no", sim::termination_name(t.summary.reason), t.summary.length,
                    t.summary.episode_return, t.summary.waypoints_reached, t.summary.num_waypoints,
                    t.summary.min_clearance);
      md << b;
    }
    write_text_atomic(out + "/eval.md", md.str());
    if (!a->no_figures) {
      top_view(out + "/top_view.png", *nav, traces);
      frame_strip(out + "/first_person.png", frames);
      reward_curve(a->metrics.empty() ? (run / "metrics.csv").string() : a->metrics, out + "/reward_curve.png");
    }
    std::printf("success %d/%d, reward %.1f ± %.1f; report %s/eval.md\n", k, int(n), mean, sd, out.c_str());
  });
}

void register_export(CLI::App& app) {
  struct Args {
    std::string checkpoint, out;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("export", "Export a checkpoint's policy as one TorchScript module");
  cmd->add_option("--checkpoint", a->checkpoint, "A checkpoint of `gradnav train`")->required();
  cmd->add_option("-o,--out", a->out, "Output file (default <run>/policy.pt)");
  cmd->callback([a] {
    const fs::path run = fs::path(a->checkpoint).parent_path().parent_path();
    TrainConfig cfg = TrainConfig::parse(ShacTrainer::read_config_text(a->checkpoint), (run / "config.yaml").string());
    // The networks' shapes need the env's dimensions, not the env itself: a one-env hover/nav instance supplies them.
    std::unique_ptr<learn::TrainEnv> env;
    if (cfg.task == "hover") {
      cfg.hover.num_envs = 1;
      env = std::make_unique<learn::HoverEnv>(cfg.hover);
    } else {
      cfg.env.num_envs = 1;
      env = std::make_unique<learn::NavEnvAdapter>(std::make_unique<sim::NavEnv>(cfg.env));
    }
    ShacTrainer trainer(cfg, *env);
    trainer.load(a->checkpoint);
    const std::string out = a->out.empty() ? (run / "policy.pt").string() : a->out;
    trainer.export_policy(out);
    std::printf("wrote %s\n", out.c_str());
  });
}

}  // namespace

void register_learn_commands(CLI::App& app) {
  register_train(app);
  register_eval(app);
  register_export(app);
}

}  // namespace gradnav::cli
