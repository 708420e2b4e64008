// What `gradnav train` / `gradnav eval` (cli_learn.cpp) and the paper-experiment programs (exp_*.cpp) share on top
// of the library's training loop and evaluation protocol: the evaluation report (eval.md, eval.csv,
// trajectories.csv), figures (top view coloured by speed, first-person strip, reward curves) and videos.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "learn/evaluate.h"
#include "learn/train_loop.h"
#include "sim/nav_env.h"

namespace gradnav::cli {

// The training loop (learn/train_loop.h) and the evaluation protocol (learn/evaluate.h) are library code; the
// experiment programs use them under these names.
using learn::DroneTrace;
using learn::EvalOptions;
using learn::EvalResult;
using learn::kMetricsCsvHeader;
using learn::LoadedPolicy;
using learn::TrainOptions;
using learn::TrainSummary;
using learn::SeedResult;
using learn::VideoFrame;
using learn::eval_env_config;
using learn::evaluate_seeds;
using learn::make_eval_env;
using learn::per_seed_line;
using learn::seed_list;
using learn::wilson_interval;
using learn::eval_summary_line;
using learn::evaluate;
using learn::load_policy;
using learn::metrics_csv_row;
using learn::stage_breakdown;
using learn::train_epochs;
using learn::train_run;

// ------------------------------------------------------------------------------------------------ reports

// eval.md (success k/n, reward mean ± std, one row per drone: end reason, waypoints, clearance, closest approach
// to each waypoint), eval.csv and trajectories.csv (env, step, x, y, z, speed: every drone's path); with
// `figures` also top_view.png, first_person.png and, when metrics_csv exists, reward_curve.png. `what` names the policy in the title (e.g. the checkpoint path).
void write_eval_report(const std::string& out_dir, const EvalResult& result, const sim::NavEnv& env,
                       const std::string& what, const std::string& metrics_csv, bool figures);

// The evaluation protocol on `lp` (lp.evaluate(options)) with its report in `dir` (write_eval_report), or, when
// `dir` holds the report of an earlier call for the same checkpoint file (by content), scene, seeds and drone
// count, that evaluation read back instead of flown again: k, n, rewards and per-seed counts exactly, each drone's
// summary, closest approaches and path from eval.csv / trajectories.csv, no frames. The record is `evaluated.txt`,
// written last, so a run killed mid-report evaluates again. This is what makes a
// rerun of an experiment program cheap: finished trainings are not evaluated twice.
EvalResult evaluate_or_reuse(LoadedPolicy& lp, const EvalOptions& options, const std::string& dir,
                             const std::string& checkpoint, const std::string& metrics_csv, bool figures);

// The evaluation as videos (EvalOptions::video), returning the paths written: first_person.mp4, drone 0's RGB and
// depth side by side with its time, waypoints reached and progress along the reference, in real time; and
// top_view.mp4, every drone's path growing over the top view at twice real time.
std::vector<std::string> write_eval_videos(const std::string& out_dir, const EvalResult& result,
                                           const sim::NavEnv& env);

// ------------------------------------------------------------------------------------------------ figures

// Top view of a scene: obstacle points between knee and head height, the reference trajectory, waypoint circles
// of the success radius, each drone's path coloured by speed (JET, 0 .. the fastest), ● success / ✕ failure at
// its end, a colour bar. `title` "" = "<scene>: top view, speed-coloured, success k/n".
void top_view(const std::string& path, const sim::NavEnv& env, const std::vector<DroneTrace>& traces,
              const std::string& title = "");
cv::Mat top_view_image(const sim::NavEnv& env, const std::vector<DroneTrace>& traces, const std::string& title = "");
// Up to 8 frames of a first-person sequence, upscaled x4, 4 per row.
void frame_strip(const std::string& path, const std::vector<cv::Mat>& frames);
// Mean return and success rate per epoch from a metrics CSV (nothing written when it has < 2 rows).
void reward_curve(const std::string& metrics_csv, const std::string& path);
// Mean training return per epoch of several runs on one plot (label, metrics CSV), with a legend; runs without
// rows are left out; nothing is written when none has 2 rows.
void reward_curves(const std::string& path, const std::string& title,
                   const std::vector<std::pair<std::string, std::string>>& label_csv);
// Images stacked vertically (left-aligned on white, widths may differ), each resized by `scale`; writes nothing
// for none.
void write_stacked(const std::string& path, const std::vector<cv::Mat>& images, double scale = 1.0);

}  // namespace gradnav::cli
