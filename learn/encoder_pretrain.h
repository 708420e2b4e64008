// Pretraining the visual backbone on rendered images of a scene (`gradnav pretrain-encoder`), and the
// measurement the trainer issue asks for: does a backbone trained to see depth beat the default frozen random
// one? docs/learn/encoder_pretrain.md has the results.
//
// Data: RGB images and their privileged depth d_t (sim/nav_env.h: depth in metres clamped to render.depth_max,
// average-pooled to 4 x 6, row-major) rendered by sim::NavEnv, so camera, camera mount, resolution and depth
// conventions are exactly the training environment's. Poses are drawn like flight near the scene's reference
// trajectory: a time t uniform over the trajectory, position p_ref(t) + uniform in a cube of side
// position_range (m), yaw = heading of v_ref(t) (the scene's start yaw where the reference is at rest)
// + U(-yaw_range, yaw_range), roll and pitch U(-attitude_range, attitude_range) (rad). Poses closer than
// min_clearance (m) to an obstacle point are redrawn (a flight would have ended there). The held-out images come
// from independent poses.
// Model: VisualEncoder(backbone, 24): pooled features [N, 512] -> fc (Linear 512 -> 24) = predicted d_t (m).
// Trained: backbone + fc, Adam, mean squared error (m^2, over the 24 cells and the batch).
// Baseline (linear probe): the same encoder left at its random init (the default frozen random weights: the
// trainer draws them the same way after torch::manual_seed(seed), so --seed 1 probes exactly the default run's
// backbone; the trained model starts from the same draw) with fc fitted by ridge regression in closed form on
// the 512 pooled features, the ridge strength picked on the last 20 % of the training images, then refitted on
// all of them. Also the same readout of the default 24-d embedding e_t (random fc), what the policy gets.
// Deterministic for a seed and a thread count.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "learn/networks.h"

namespace gradnav::learn {

struct EncoderPretrainConfig {
  std::string scene = "long_traj_mid";  // a named scene or a scene YAML (sim/nav_env_config.h `scene`)
  std::string scene_cache_dir;          // "" = $GRADNAV_SCENE_DIR or ./scenes
  std::string backbone = "small_cnn";   // small_cnn | small_cnn_global | squeezenet (slow on a CPU)
  int train_images = 10000;
  int heldout_images = 2000;
  int epochs = 10;
  int batch_size = 64;
  double lr = 3e-3;
  std::uint64_t seed = 1;
  int num_threads = 1;   // renderer and LibTorch
  int render_batch = 200;  // images rendered per NavEnv call
  double position_range = 1.0;   // m, cube side around p_ref(t)
  double attitude_range = 0.25;  // rad, roll and pitch
  double yaw_range = 0.5;        // rad, around the reference heading
  double min_clearance = 0.15;   // m
};

struct EncoderPretrainEpoch {
  int epoch = 0;
  double train_mse = 0.0;    // m^2, mean over the epoch's batches (while training)
  double heldout_mse = 0.0;  // m^2, after the epoch
  double seconds = 0.0;
};

struct EncoderPretrainResult {
  // m^2 per depth cell. "trained": backbone + head after the last epoch (train_mse over all training images in
  // one pass after training); "probe": frozen random backbone + ridge head; "mean": predicting the mean d_t of
  // the training images everywhere.
  double trained_train_mse = 0.0, trained_heldout_mse = 0.0;
  double probe_train_mse = 0.0, probe_heldout_mse = 0.0;
  // The same random backbone through its random fc, i.e. the e_t [24] a default policy sees, read out by ridge:
  // what a linear layer on the default embedding can know about d_t.
  double probe_e_train_mse = 0.0, probe_e_heldout_mse = 0.0;
  double mean_train_mse = 0.0, mean_heldout_mse = 0.0;
  double probe_ridge = 0.0;  // the chosen ridge strength (absolute, on the centred 512 features)
  double mean_depth = 0.0;   // m, over the training targets
  std::vector<EncoderPretrainEpoch> epochs;
  double render_seconds = 0.0, train_seconds = 0.0;
};

struct EncoderPretrainProgress {
  enum class Phase { kRender, kProbe, kTrain } phase = Phase::kRender;
  int64_t done = 0, total = 0;  // images rendered, or batches trained (over all epochs)
  int epoch = 0;                // kTrain: 1-based
  double loss = 0.0;            // kTrain: running mean squared error of the epoch
};

// Renders the data, fits the probe, trains `encoder` (constructed here as VisualEncoder(cfg.backbone, 24) after
// torch::manual_seed(cfg.seed)) and returns the losses. `encoder` holds the trained backbone and head on return
// (its parameters frozen again); save it with encoder->save_backbone(path) for visual.weights.
// Throws gradnav::Error for bad settings (non-positive sizes, an unknown backbone or scene).
EncoderPretrainResult pretrain_encoder(const EncoderPretrainConfig& cfg, VisualEncoder& encoder,
                                       const std::function<void(const EncoderPretrainProgress&)>& progress = {});

}  // namespace gradnav::learn
