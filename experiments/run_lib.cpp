#include "experiments/run_lib.h"

#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/conventions.h"
#include "core/error.h"
#include "core/file_io.h"
#include "core/hash.h"
#include "experiments/cli_learn_util.h"
#include "render/image_io.h"

namespace gradnav::cli {

namespace fs = std::filesystem;

void write_eval_report(const std::string& out, const EvalResult& res, const sim::NavEnv& env, const std::string& what,
                       const std::string& metrics_csv, bool figures) {
  fs::create_directories(out);
  const std::size_t nw = env.waypoints().size();
  const auto ci = wilson_interval(res.k, res.n);
  std::vector<std::uint64_t> seed_of;  // each trace's evaluation seed
  for (const SeedResult& p : res.per_seed) seed_of.insert(seed_of.end(), std::size_t(p.n), p.seed);
  seed_of.resize(res.traces.size(), res.per_seed.empty() ? 0 : res.per_seed.back().seed);
  std::ostringstream table;
  table << std::setprecision(10);  // enough to read the values back (evaluate_or_reuse)
  table << "seed,env,success,reason,length,return,waypoints_reached,num_waypoints,min_clearance";
  for (std::size_t w = 0; w < nw; ++w) table << ",closest_wp" << w + 1;
  table << "\n";
  for (std::size_t e = 0; e < res.traces.size(); ++e) {
    const DroneTrace& t = res.traces[e];
    table << seed_of[e] << "," << t.summary.env << "," << int(t.summary.success) << "," << sim::termination_name(t.summary.reason) << ","
          << t.summary.length << "," << t.summary.episode_return << "," << t.summary.waypoints_reached << ","
          << t.summary.num_waypoints << "," << t.summary.min_clearance;
    for (double d : t.closest_approach) table << "," << d;
    table << "\n";
  }
  write_text_atomic(out + "/eval.csv", table.str());
  std::ostringstream md;
  char b[512];
  std::snprintf(b, sizeof b,
                "# Evaluation of %s\n\nscene %s, %d drones (successes per seed %s), deterministic policy\n\n"
                "| success | 95 %% interval | reward (mean ± std) |\n|---|---|---|\n| %d/%d | %.2f-%.2f | %.1f ± %.1f |\n\n",
                what.c_str(), res.scene.c_str(), res.n, per_seed_line(res).c_str(), res.k, res.n, ci.first,
                ci.second, res.reward_mean, res.reward_std);
  md << b;
  std::snprintf(b, sizeof b, "Closest approach: the least distance (m) of the drone to each of the %d waypoints over "
                "its episode (success needs each within %.2f m, in order).\n\n", int(nw),
                env.config().success.waypoint_radius);
  md << b;
  md << "| seed | env | success | end | steps | return | waypoints | min clearance (m) | closest approach (m) |\n"
        "|---|---|---|---|---|---|---|---|---|\n";
  for (std::size_t e = 0; e < res.traces.size(); ++e) {
    const DroneTrace& t = res.traces[e];
    std::string closest;
    for (double d : t.closest_approach) {
      char c[32];
      std::snprintf(c, sizeof c, "%s%.2f", closest.empty() ? "" : " / ", d);
      closest += c;
    }
    std::snprintf(b, sizeof b, "| %llu | %d | %s | %s | %d | %.1f | %d/%d | %.2f | %s |\n",
                  (unsigned long long)seed_of[e], t.summary.env,
                  t.summary.success ? "yes" : "no", sim::termination_name(t.summary.reason), t.summary.length,
                  t.summary.episode_return, t.summary.waypoints_reached, t.summary.num_waypoints,
                  t.summary.min_clearance, closest.c_str());
    md << b;
  }
  write_text_atomic(out + "/eval.md", md.str());
  // Every drone's path, for plots and analysis of one's own (step 0 = the start).
  std::ostringstream traj;
  traj << "seed,env,step,x,y,z,speed\n";
  for (std::size_t e = 0; e < res.traces.size(); ++e) {
    const DroneTrace& t = res.traces[e];
    for (std::size_t k = 0; k < t.p_W.size(); ++k) {
      std::snprintf(b, sizeof b, "%llu,%d,%zu,%.4f,%.4f,%.4f,%.4f\n", (unsigned long long)seed_of[e], t.summary.env, k, t.p_W[k].x(), t.p_W[k].y(), t.p_W[k].z(),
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

namespace {

// FNV-1a (64 bit) of a file's bytes: which checkpoint an evaluation record belongs to.
std::string file_fingerprint(const std::string& path) {
  const std::string bytes = read_text(path);
  const std::uint64_t h = fnv1a64(bytes.data(), bytes.size());
  char b[32];
  std::snprintf(b, sizeof b, "%016llx-%zu", (unsigned long long)h, bytes.size());
  return b;
}

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(cell);
  return out;
}

// The key of an evaluation: what must match for a record to stand for a new one.
std::string evaluation_key(const std::string& checkpoint, LoadedPolicy& lp, const EvalOptions& options) {
  const std::vector<std::uint64_t> seeds = learn::eval_seeds(lp.cfg, options);
  std::string key = "checkpoint " + file_fingerprint(checkpoint) + "; scene " + lp.env->nav()->scene().name +
                    "; drones " + std::to_string(eval_env_config(lp.cfg, options, seeds.at(0)).num_envs) + "; seeds";
  for (std::uint64_t s : seeds) key += " " + std::to_string(s);
  return key;
}

// The report in `dir` read back when its record has `key`; false (and a line saying why, for a record that is
// there but does not match or does not parse) otherwise.
bool read_evaluation(const std::string& dir, const std::string& key, EvalResult* out) {
  const std::string record_path = dir + "/evaluated.txt";
  if (!fs::exists(record_path)) return false;
  try {
    std::map<std::string, std::string> rec;
    std::istringstream in(read_text(record_path));
    for (std::string line; std::getline(in, line);) {
      const std::size_t c = line.find(": ");
      if (c != std::string::npos) rec[line.substr(0, c)] = line.substr(c + 2);
    }
    if (rec["key"] != key) {
      std::printf("  %s: an evaluation of another checkpoint or protocol; evaluating again\n", record_path.c_str());
      return false;
    }
    EvalResult r;
    r.scene = rec.at("scene");
    r.k = std::stoi(rec.at("k"));
    r.n = std::stoi(rec.at("n"));
    r.reward_mean = std::stod(rec.at("reward_mean"));
    r.reward_std = std::stod(rec.at("reward_std"));
    std::istringstream ps(rec.at("per_seed"));
    for (SeedResult sr; ps >> sr.seed >> sr.k >> sr.n;) r.per_seed.push_back(sr);
    std::istringstream table(read_text(dir + "/eval.csv"));
    std::string line;
    std::getline(table, line);  // header
    std::map<std::pair<std::uint64_t, int>, std::size_t> index;  // (seed, env) -> trace
    while (std::getline(table, line)) {
      const std::vector<std::string> f = split_csv_line(line);
      if (f.size() < 9) throw Error("eval.csv: a row of " + std::to_string(f.size()) + " cells");
      DroneTrace t;
      t.done = true;
      t.summary.env = std::stoi(f[1]);
      t.summary.success = f[2] == "1";
      t.summary.reason = sim::Termination::kNone;
      for (int v = 0; v <= int(sim::Termination::kNonFinite); ++v)
        if (f[3] == sim::termination_name(sim::Termination(v))) t.summary.reason = sim::Termination(v);
      t.summary.length = std::stoi(f[4]);
      t.summary.episode_return = std::stod(f[5]);
      t.summary.waypoints_reached = std::stoi(f[6]);
      t.summary.num_waypoints = std::stoi(f[7]);
      t.summary.min_clearance = std::stod(f[8]);
      for (std::size_t w = 9; w < f.size(); ++w) t.closest_approach.push_back(std::stod(f[w]));
      index[{std::stoull(f[0]), t.summary.env}] = r.traces.size();
      r.traces.push_back(std::move(t));
    }
    std::istringstream traj(read_text(dir + "/trajectories.csv"));
    std::getline(traj, line);
    while (std::getline(traj, line)) {
      const std::vector<std::string> f = split_csv_line(line);
      if (f.size() != 7) throw Error("trajectories.csv: a row of " + std::to_string(f.size()) + " cells");
      DroneTrace& t = r.traces.at(index.at({std::stoull(f[0]), std::stoi(f[1])}));
      t.p_W.emplace_back(std::stof(f[3]), std::stof(f[4]), std::stof(f[5]));
      t.speed.push_back(std::stof(f[6]));
    }
    if (int(r.traces.size()) != r.n) throw Error("eval.csv has " + std::to_string(r.traces.size()) + " drones, the record " + std::to_string(r.n));
    *out = std::move(r);
    return true;
  } catch (const std::exception& e) {
    std::printf("  %s: cannot be read back (%s); evaluating again\n", record_path.c_str(), e.what());
    return false;
  }
}

}  // namespace

EvalResult evaluate_or_reuse(LoadedPolicy& lp, const EvalOptions& options, const std::string& dir,
                             const std::string& checkpoint, const std::string& metrics_csv, bool figures) {
  const std::string key = evaluation_key(checkpoint, lp, options);
  EvalResult r;
  if (read_evaluation(dir, key, &r)) return r;
  fs::remove(dir + "/evaluated.txt");
  r = lp.evaluate(options);
  write_eval_report(dir, r, lp.nav(), checkpoint, metrics_csv, figures);
  std::ostringstream rec;
  rec << std::setprecision(17) << "# gradnav's record of the evaluation in this folder (evaluate_or_reuse)\n"
      << "key: " << key << "\nscene: " << r.scene << "\nk: " << r.k << "\nn: " << r.n
      << "\nreward_mean: " << r.reward_mean << "\nreward_std: " << r.reward_std << "\nper_seed:";
  for (const SeedResult& p : r.per_seed) rec << " " << p.seed << " " << p.k << " " << p.n;
  rec << "\n";
  write_text_atomic(dir + "/evaluated.txt", rec.str());
  return r;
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

namespace {

// The top view's background (obstacles, reference, waypoint circles) and its metric mapping; the still
// (top_view_image) and the animation (write_eval_videos) draw the drones' paths onto it, then the legend.
struct TopView {
  cv::Mat img;
  Eigen::Vector3d lo;
  double ppm = 1.0;  // pixels per metre
  double hi_y = 0.0;
  int map_w = 0, map_h = 0;  // the map's pixels; the colour bar is to its right
  float s_max = 0.0f;        // the speed at the top of the colour scale
  cv::Mat legend, legend_mask;  // the colour bar and the title, drawn once (an animation lays them on every frame)
  cv::Point px(double x, double y) const { return cv::Point(int((x - lo.x()) * ppm), 40 + int((hi_y - y) * ppm)); }
  cv::Point px(const Eigen::Vector3f& p) const { return px(p.x(), p.y()); }
};

float fastest(const std::vector<DroneTrace>& traces) {
  float s_max = 0.0f;
  for (const DroneTrace& t : traces)
    for (float s : t.speed) s_max = std::max(s_max, s);
  return s_max;
}

TopView top_view_frame(const sim::NavEnv& env, const std::vector<DroneTrace>& traces, const std::string& title) {
  const SceneSpec& sc = env.scene();
  const Eigen::Vector3d lo = sc.bounds_W.min(), hi = sc.bounds_W.max();
  TopView v;
  v.lo = lo;
  v.hi_y = hi.y();
  v.ppm = std::min(1200.0 / std::max(1e-3, hi.x() - lo.x()), 700.0 / std::max(1e-3, hi.y() - lo.y()));
  v.s_max = fastest(traces);
  v.map_w = int((hi.x() - lo.x()) * v.ppm) + 1, v.map_h = int((hi.y() - lo.y()) * v.ppm) + 1;
  const int margin_r = 90;
  v.img = cv::Mat(v.map_h + 40, v.map_w + margin_r, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::Mat& img = v.img;
  // Obstacles between knee and head height (the floor and ceiling would cover the whole view).
  const double zlo = lo.z() + 0.3, zhi = std::min(hi.z() - 0.3, lo.z() + 2.5);
  for (const Eigen::Vector3f& q : env.obstacles().points())
    if (q.z() > zlo && q.z() < zhi) cv::circle(img, v.px(q), 1, cv::Scalar(150, 150, 150), cv::FILLED);
  const auto& ref = env.reference().samples;
  for (std::size_t i = 1; i < ref.size(); ++i)
    cv::line(img, v.px(ref[i - 1].p_W.x(), ref[i - 1].p_W.y()), v.px(ref[i].p_W.x(), ref[i].p_W.y()),
             cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  const double rad = env.config().success.waypoint_radius;
  for (const Eigen::Vector3d& w : env.waypoints())
    cv::circle(img, v.px(w.x(), w.y()), std::max(2, int(rad * v.ppm)), cv::Scalar(0, 160, 0), 2, cv::LINE_AA);
  // The legend: the speed colour bar and the title.
  const int W = v.map_w, H = v.map_h;
  cv::Mat& lg = v.legend;
  lg = cv::Mat(img.size(), CV_8UC3, cv::Scalar(255, 255, 255));
  for (int y = 0; y < H - 20; ++y) {
    const float f = 1.0f - float(y) / float(H - 20);
    cv::line(lg, cv::Point(W + 20, 50 + y), cv::Point(W + 40, 50 + y), speed_color(f * v.s_max, v.s_max));
  }
  char b[256];
  std::snprintf(b, sizeof b, "%.1f m/s", v.s_max);
  cv::putText(lg, b, cv::Point(W + 5, 45), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0));
  cv::putText(lg, "0", cv::Point(W + 45, 40 + H - 20), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0));
  int k = 0;
  for (const DroneTrace& t : traces) k += t.summary.success;
  std::string text;
  if (title.empty()) {
    std::snprintf(b, sizeof b, "%s: top view, speed-coloured, success %d/%d", sc.name.c_str(), k, int(traces.size()));
    text = b;
  } else {
    // OpenCV's Hershey fonts are ASCII only.
    for (std::size_t i = 0; i < title.size(); ++i) {
      if (title.compare(i, 2, "\u00b1") == 0) text += "+/-", ++i;
      else if (static_cast<unsigned char>(title[i]) < 0x80) text += title[i];
      else if ((static_cast<unsigned char>(title[i]) & 0xC0) != 0x80) text += '?';
    }
  }
  cv::putText(lg, text, cv::Point(10, 25), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::inRange(lg, cv::Scalar(255, 255, 255), cv::Scalar(255, 255, 255), v.legend_mask);
  cv::bitwise_not(v.legend_mask, v.legend_mask);
  return v;
}

// The legend over whatever paths left the map.
void draw_legend(cv::Mat& img, const TopView& v) { v.legend.copyTo(img, v.legend_mask); }

// Path segments [from, to) of a trace (segment i joins p_W[i - 1] and p_W[i]), coloured by speed.
void draw_path(TopView& v, const DroneTrace& t, std::size_t from, std::size_t to) {
  for (std::size_t i = std::max<std::size_t>(from, 1); i < std::min(to, t.p_W.size()); ++i)
    cv::line(v.img, v.px(t.p_W[i - 1]), v.px(t.p_W[i]), speed_color(t.speed[i], v.s_max), 2, cv::LINE_AA);
}

// ● success / ✕ failure where a drone's episode ended.
void draw_end(cv::Mat& img, const TopView& v, const DroneTrace& t) {
  if (t.p_W.empty()) return;
  const cv::Point end = v.px(t.p_W.back());
  if (t.summary.success) cv::circle(img, end, 5, cv::Scalar(0, 160, 0), cv::FILLED);
  else cv::drawMarker(img, end, cv::Scalar(0, 0, 220), cv::MARKER_TILTED_CROSS, 12, 2);
}

}  // namespace

cv::Mat top_view_image(const sim::NavEnv& env, const std::vector<DroneTrace>& traces, const std::string& title) {
  TopView v = top_view_frame(env, traces, title);
  for (const DroneTrace& t : traces) {
    draw_path(v, t, 1, t.p_W.size());
    draw_end(v.img, v, t);
  }
  draw_legend(v.img, v);
  return v.img;
}

void top_view(const std::string& path, const sim::NavEnv& env, const std::vector<DroneTrace>& traces,
              const std::string& title) {
  cv::imwrite(path, top_view_image(env, traces, title));
}

namespace {

// One frame of first_person.mp4: drone 0's RGB and depth side by side and under them a strip with the time, the
// waypoints reached and a bar of the progress along the reference (a tick per waypoint, green once reached).
cv::Mat first_person_frame(const VideoFrame& f, const std::vector<double>& waypoint_progress, double progress,
                           int num_waypoints, const std::string& ending) {
  const cv::Mat panel = side_by_side(f.rgb, f.depth, 256);
  const int strip = 46, W = panel.cols;
  cv::Mat img(panel.rows + strip, W, CV_8UC3, cv::Scalar(255, 255, 255));
  panel.copyTo(img(cv::Rect(0, 0, W, panel.rows)));
  char b[160];
  std::snprintf(b, sizeof b, "t %5.2f s   waypoints %d/%d%s%s", f.step * kPolicyDt, f.waypoints_reached, num_waypoints,
                ending.empty() ? "" : "   ", ending.c_str());
  const int y0 = panel.rows;
  cv::putText(img, b, cv::Point(8, y0 + 17), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  const int x0 = 8, x1 = W - 8, by = y0 + 28, bh = 10;
  cv::rectangle(img, cv::Point(x0, by), cv::Point(x1, by + bh), cv::Scalar(200, 200, 200), cv::FILLED);
  cv::rectangle(img, cv::Point(x0, by), cv::Point(x0 + int(progress * (x1 - x0)), by + bh), cv::Scalar(200, 80, 0),
                cv::FILLED);
  for (std::size_t w = 0; w < waypoint_progress.size(); ++w) {
    const int x = x0 + int(waypoint_progress[w] * (x1 - x0));
    const cv::Scalar c = int(w) < f.waypoints_reached ? cv::Scalar(0, 160, 0) : cv::Scalar(90, 90, 90);
    cv::line(img, cv::Point(x, by - 4), cv::Point(x, by + bh + 4), c, 3);
  }
  return img;
}

}  // namespace

std::vector<std::string> write_eval_videos(const std::string& out, const EvalResult& res, const sim::NavEnv& env) {
  std::vector<std::string> written;
  if (res.traces.empty()) return written;
  // Where each waypoint lies along the reference (its nearest sample), as a fraction of the route.
  const auto& ref = env.reference().samples;
  const double last = double(std::max<std::size_t>(1, ref.size() - 1));
  std::vector<double> wp_progress;
  for (const Eigen::Vector3d& w : env.waypoints()) {
    std::size_t best = 0;
    for (std::size_t i = 1; i < ref.size(); ++i)
      if ((ref[i].p_W - w).squaredNorm() < (ref[best].p_W - w).squaredNorm()) best = i;
    wp_progress.push_back(double(best) / last);
  }
  const int nw = int(env.waypoints().size());
  if (!res.video.empty()) {
    const DroneTrace& t0 = res.traces[0];
    const std::string ending = std::string("end: ") + sim::termination_name(t0.summary.reason) +
                               (t0.summary.success ? ", success" : ", failure");
    const std::string path = out + "/first_person.mp4";
    // Real time (one frame per 0.05 s step); the last frame, the state that ended the episode, held for 1 s.
    const int n = int(res.video.size()), hold = int(std::lround(1.0 / kPolicyDt));
    write_video(path, n + hold - 1, 1.0 / kPolicyDt, [&](int i) {
      const VideoFrame& f = res.video[std::size_t(std::min(i, n - 1))];
      return first_person_frame(f, wp_progress, double(f.reference_index) / last, nw,
                                t0.done && i >= n - 1 ? ending : std::string());
    });
    written.push_back(path);
  }
  // Every drone's path growing over the top view at twice real time (every 2nd step), at half size.
  TopView v = top_view_frame(env, res.traces, "");
  std::size_t steps = 0;
  for (const DroneTrace& t : res.traces) steps = std::max(steps, t.p_W.size());
  if (steps > 0) {
    const int stride = 2, n = int((steps - 1) / stride) + 1;
    std::size_t drawn = 1;  // path segments below this index are on v.img
    const std::string path = out + "/top_view.mp4";
    write_video(path, n, 1.0 / kPolicyDt, [&](int i) {
      const std::size_t k = std::min(steps - 1, std::size_t(i) * stride);
      for (const DroneTrace& t : res.traces) draw_path(v, t, drawn, k + 1);
      drawn = k + 1;
      cv::Mat img = v.img.clone();
      for (const DroneTrace& t : res.traces) {
        if (t.p_W.empty()) continue;
        if (k + 1 >= t.p_W.size()) draw_end(img, v, t);
        else cv::circle(img, v.px(t.p_W[k]), 4, cv::Scalar(0, 0, 0), cv::FILLED, cv::LINE_AA);
      }
      draw_legend(img, v);
      char b[64];
      std::snprintf(b, sizeof b, "t %.1f s", double(k) * kPolicyDt);
      cv::putText(img, b, cv::Point(img.cols - 85, 25), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0), 1,
                  cv::LINE_AA);
      cv::Mat half;
      cv::resize(img, half, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
      return half;
    });
    written.push_back(path);
  }
  return written;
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
  constexpr int kLegendW = 290;  // the legend's column at the right, where it covers no curve
  const int W = 900 + kLegendW, H = 450, L = 80, R = 30 + kLegendW, T = 40, B = 50;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  auto X = [&](double e) { return L + int((e - e0) / std::max(1e-9, e1 - e0) * (W - L - R)); };
  auto Y = [&](double r) { return H - B - int((r - r0) / std::max(1e-9, r1 - r0) * (H - T - B)); };
  const auto put = [&](const std::string& t, cv::Point p, cv::Scalar c, double scale = 0.45) {
    cv::putText(img, t, p, cv::FONT_HERSHEY_SIMPLEX, scale, c, 1, cv::LINE_AA);
  };
  cv::rectangle(img, cv::Point(L, T), cv::Point(W - R, H - B), cv::Scalar(0, 0, 0));
  // Ten distinguishable colours (BGR), so an experiment's runs (up to 7 in the ablation) never share one.
  const cv::Scalar colors[] = {{200, 80, 0},  {0, 140, 0},   {0, 0, 210},    {160, 0, 160}, {0, 140, 200},
                               {90, 90, 90},  {200, 200, 0}, {0, 90, 160},   {255, 120, 200}, {120, 200, 120}};
  constexpr std::size_t kColors = sizeof colors / sizeof colors[0];
  for (std::size_t k = 0; k < series.size(); ++k) {
    const Series& s = series[k];
    for (std::size_t i = 1; i < s.ep.size(); ++i)
      cv::line(img, {X(s.ep[i - 1]), Y(s.ret[i - 1])}, {X(s.ep[i]), Y(s.ret[i])}, colors[k % kColors], 2, cv::LINE_AA);
  }
  const int lh = 20 * int(series.size()) + 10, lx = W - kLegendW - 10, ly = T;
  cv::rectangle(img, {lx, ly}, {lx + kLegendW - 10, ly + lh}, cv::Scalar(255, 255, 255), cv::FILLED);
  cv::rectangle(img, {lx, ly}, {lx + kLegendW - 10, ly + lh}, cv::Scalar(120, 120, 120));
  for (std::size_t k = 0; k < series.size(); ++k) {
    const int y = ly + 18 + 20 * int(k);
    cv::line(img, {lx + 8, y - 4}, {lx + 38, y - 4}, colors[k % kColors], 3, cv::LINE_AA);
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
