#include "learn/encoder_pretrain.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include "core/conventions.h"
#include "core/error.h"
#include "sim/nav_env.h"

namespace gradnav::learn {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

struct Dataset {
  torch::Tensor rgb;    // [N, H, W, 3] float32 in [0, 1]
  torch::Tensor depth;  // [N, 24] m
};

// Yaw of the reference's direction of travel at t (central difference over +-0.25 s); `fallback` at rest.
double reference_heading(const planning::ReferenceTrajectory& ref, double t, double fallback) {
  const Eigen::Vector3d d = ref.at(t + 0.25).p_W - ref.at(t - 0.25).p_W;
  return d.head<2>().norm() > 1e-3 ? std::atan2(d.y(), d.x()) : fallback;
}

// Renders n images from flight-like poses near the reference (encoder_pretrain.h has the distribution).
Dataset render_dataset(sim::NavEnv& env, int n, std::mt19937_64& rng, const EncoderPretrainConfig& cfg,
                       const std::function<void(int64_t)>& on_batch) {
  const planning::ReferenceTrajectory& ref = env.reference();
  const double t0 = ref.samples.front().t, duration = ref.duration();
  const int B = env.num_envs();
  std::uniform_real_distribution<double> U(-1.0, 1.0), U01(0.0, 1.0);
  std::vector<torch::Tensor> rgbs, depths;
  for (int start = 0; start < n; start += B) {
    std::vector<float> p(3 * B), q(4 * B);
    for (int j = 0; j < B; ++j) {
      Eigen::Vector3d pos;
      double yaw = 0.0;
      for (int tries = 0;; ++tries) {
        const double t = t0 + duration * U01(rng);
        pos = ref.at(t).p_W;
        for (int a = 0; a < 3; ++a) pos[a] += 0.5 * cfg.position_range * U(rng);
        yaw = reference_heading(ref, t, env.scene().start_yaw) + cfg.yaw_range * U(rng);
        float clearance = 0.0f;
        env.obstacles().nearest(pos.cast<float>(), &clearance);
        if (clearance >= cfg.min_clearance) break;
        if (tries == 1000)
          throw Error("pretrain-encoder: no pose with clearance >= " + std::to_string(cfg.min_clearance) +
                      " m near the reference of " + cfg.scene + " in 1000 draws (position_range too large?)");
      }
      const Eigen::Vector4d qq =
          quat_to_wxyz(quat_from_rpy(cfg.attitude_range * U(rng), cfg.attitude_range * U(rng), yaw));
      for (int a = 0; a < 3; ++a) p[3 * j + a] = float(pos[a]);
      for (int a = 0; a < 4; ++a) q[4 * j + a] = float(qq[a]);
    }
    const torch::Tensor P = torch::from_blob(p.data(), {B, 3}, torch::kFloat).clone();
    const torch::Tensor Q = torch::from_blob(q.data(), {B, 4}, torch::kFloat).clone();
    const sim::Observation& o = env.set_state(sim::hover_state(env.params(), P, Q));
    const int64_t keep = std::min(B, n - start);
    rgbs.push_back(o.rgb.slice(0, 0, keep).clone());
    depths.push_back(o.privileged.narrow(1, sim::obs_layout::kPrivDepth, sim::kDepthPriorDim)
                         .slice(0, 0, keep)
                         .to(torch::kFloat)
                         .clone());
    if (on_batch) on_batch(keep);
  }
  return {torch::cat(rgbs), torch::cat(depths)};
}

// Pooled backbone features [N, 512], or the embedding e = fc(features) [N, 24] when `embedding`; float64, in
// chunks, without gradient.
torch::Tensor features_of(VisualEncoder& enc, const torch::Tensor& rgb, bool embedding) {
  torch::NoGradGuard ng;
  std::vector<torch::Tensor> out;
  for (int64_t i = 0; i < rgb.size(0); i += 256) {
    const torch::Tensor x = rgb.slice(0, i, i + 256);
    out.push_back(embedding ? enc->forward(x) : enc->pooled(x));
  }
  return torch::cat(out).to(torch::kDouble);
}

struct Ridge {
  torch::Tensor W, b;  // [512, 24], [24] (float64)
};

Ridge fit_ridge(const torch::Tensor& F, const torch::Tensor& Y, double lambda) {
  const torch::Tensor fm = F.mean(0), ym = Y.mean(0);
  const torch::Tensor Fc = F - fm;
  const torch::Tensor A = Fc.t().mm(Fc) + lambda * torch::eye(F.size(1), F.options());
  const torch::Tensor W = at::linalg_solve(A, Fc.t().mm(Y - ym));
  return {W, ym - fm.matmul(W)};
}

double ridge_mse(const Ridge& r, const torch::Tensor& F, const torch::Tensor& Y) {
  return (F.mm(r.W) + r.b - Y).pow(2).mean().item<double>();
}

struct Probe {
  double train_mse, heldout_mse, lambda;
};

// Ridge readout of Y from F: the strength from a grid (relative to the mean feature variance times N) picked on
// the last 20 % of the training rows, then refitted on all of them.
Probe fit_probe(const torch::Tensor& Ftr, const torch::Tensor& Ytr, const torch::Tensor& Fho,
                const torch::Tensor& Yho) {
  const int64_t n_fit = Ftr.size(0) * 4 / 5;
  const torch::Tensor Fc = Ftr - Ftr.mean(0);
  const double scale = std::max(1e-12, (Fc * Fc).sum().item<double>() / double(Ftr.size(1)));
  Probe p{0.0, 0.0, scale};
  double best = std::numeric_limits<double>::infinity();
  for (int k = -6; k <= 2; ++k) {
    const double lambda = scale * std::pow(10.0, k);
    const double v = ridge_mse(fit_ridge(Ftr.slice(0, 0, n_fit), Ytr.slice(0, 0, n_fit), lambda),
                               Ftr.slice(0, n_fit), Ytr.slice(0, n_fit));
    if (v < best) {
      best = v;
      p.lambda = lambda;
    }
  }
  const Ridge r = fit_ridge(Ftr, Ytr, p.lambda);
  p.train_mse = ridge_mse(r, Ftr, Ytr);
  p.heldout_mse = ridge_mse(r, Fho, Yho);
  return p;
}

// MSE of encoder->fc(encoder->pooled(rgb)) against depth over a whole set, in chunks, without gradient.
double eval_mse(VisualEncoder& enc, const Dataset& d) {
  torch::NoGradGuard ng;
  double sum = 0.0;
  for (int64_t i = 0; i < d.rgb.size(0); i += 256) {
    const torch::Tensor pred = enc->fc->forward(enc->pooled(d.rgb.slice(0, i, i + 256)));
    sum += (pred - d.depth.slice(0, i, i + 256)).pow(2).sum().item<double>();
  }
  return sum / double(d.depth.numel());
}

}  // namespace

EncoderPretrainResult pretrain_encoder(const EncoderPretrainConfig& cfg, VisualEncoder& encoder,
                                       const std::function<void(const EncoderPretrainProgress&)>& progress) {
  auto positive = [](const char* key, double v) {
    if (!(v > 0.0)) {
      std::ostringstream s;
      s << "pretrain-encoder: " << key << " must be positive, got " << v;
      throw Error(s.str());
    }
  };
  positive("train_images", cfg.train_images);
  positive("heldout_images", cfg.heldout_images);
  positive("epochs", cfg.epochs);
  positive("batch_size", cfg.batch_size);
  positive("lr", cfg.lr);
  positive("num_threads", cfg.num_threads);
  positive("render_batch", cfg.render_batch);
  if (cfg.train_images < 10) throw Error("pretrain-encoder: train_images must be at least 10 (the probe's split)");
  if (cfg.backbone == "none") throw Error("pretrain-encoder: backbone 'none' has nothing to train");
  torch::set_num_threads(cfg.num_threads);
  auto report = [&](EncoderPretrainProgress p) {
    if (progress) progress(p);
  };

  // ---- data
  EncoderPretrainResult res;
  const auto t_render = Clock::now();
  sim::NavEnvConfig ec;
  ec.scene = cfg.scene;
  ec.scene_cache_dir = cfg.scene_cache_dir;
  ec.num_envs = cfg.render_batch;
  ec.num_threads = cfg.num_threads;
  ec.seed = cfg.seed;
  sim::NavEnv env(ec);
  std::mt19937_64 rng(cfg.seed * 7919 + 11);
  const int64_t total_images = int64_t(cfg.train_images) + cfg.heldout_images;
  int64_t rendered = 0;
  auto on_batch = [&](int64_t k) {
    rendered += k;
    report({EncoderPretrainProgress::Phase::kRender, rendered, total_images, 0, 0.0});
  };
  const Dataset train = render_dataset(env, cfg.train_images, rng, cfg, on_batch);
  const Dataset held = render_dataset(env, cfg.heldout_images, rng, cfg, on_batch);
  res.render_seconds = seconds_since(t_render);

  // ---- baselines: the mean, and the linear probe on the frozen random init
  const auto t_train = Clock::now();
  report({EncoderPretrainProgress::Phase::kProbe, 0, 1, 0, 0.0});
  torch::manual_seed(int64_t(cfg.seed));
  encoder = VisualEncoder(cfg.backbone, sim::kDepthPriorDim);
  const torch::Tensor y_mean = train.depth.mean(0);
  res.mean_depth = y_mean.mean().item<double>();
  res.mean_train_mse = (train.depth - y_mean).pow(2).mean().item<double>();
  res.mean_heldout_mse = (held.depth - y_mean).pow(2).mean().item<double>();
  const torch::Tensor Ytr = train.depth.to(torch::kDouble), Yho = held.depth.to(torch::kDouble);
  const Probe probe =
      fit_probe(features_of(encoder, train.rgb, false), Ytr, features_of(encoder, held.rgb, false), Yho);
  res.probe_train_mse = probe.train_mse;
  res.probe_heldout_mse = probe.heldout_mse;
  res.probe_ridge = probe.lambda;
  const Probe probe_e =
      fit_probe(features_of(encoder, train.rgb, true), Ytr, features_of(encoder, held.rgb, true), Yho);
  res.probe_e_train_mse = probe_e.train_mse;
  res.probe_e_heldout_mse = probe_e.heldout_mse;
  // The trained model starts from the probe's random backbone with a fresh head predicting the mean (starting
  // from the probe's head diverged: its large ridge weights amplify every change of the features).
  {
    torch::NoGradGuard ng;
    encoder->fc->bias.copy_(y_mean);
  }

  // ---- training: backbone + head, Adam, cosine learning rate to 5 % of lr
  for (auto& p : encoder->parameters()) p.set_requires_grad(true);
  torch::optim::Adam opt(encoder->parameters(), torch::optim::AdamOptions(cfg.lr));
  auto gen = at::make_generator<at::CPUGeneratorImpl>(cfg.seed * 104729 + 7);
  const int64_t N = train.rgb.size(0);
  const int64_t batches_per_epoch = (N + cfg.batch_size - 1) / cfg.batch_size;
  const int64_t total_steps = batches_per_epoch * cfg.epochs;
  int64_t step = 0;
  for (int epoch = 1; epoch <= cfg.epochs; ++epoch) {
    const auto t_epoch = Clock::now();
    const torch::Tensor perm = torch::randperm(N, gen, torch::kLong);
    double sum = 0.0;
    int64_t count = 0;
    for (int64_t i = 0; i < N; i += cfg.batch_size) {
      const double lr = cfg.lr * (0.05 + 0.95 * 0.5 * (1.0 + std::cos(M_PI * double(step) / double(total_steps))));
      for (auto& g : opt.param_groups()) static_cast<torch::optim::AdamOptions&>(g.options()).lr(lr);
      const torch::Tensor idx = perm.slice(0, i, i + cfg.batch_size);
      const torch::Tensor pred = encoder->fc->forward(encoder->pooled(train.rgb.index_select(0, idx)));
      const torch::Tensor loss = (pred - train.depth.index_select(0, idx)).pow(2).mean();
      opt.zero_grad();
      loss.backward();
      opt.step();
      sum += loss.item<double>() * double(idx.size(0));
      count += idx.size(0);
      ++step;
      report({EncoderPretrainProgress::Phase::kTrain, step, total_steps, epoch, sum / double(count)});
    }
    EncoderPretrainEpoch e;
    e.epoch = epoch;
    e.train_mse = sum / double(count);
    e.heldout_mse = eval_mse(encoder, held);
    e.seconds = seconds_since(t_epoch);
    res.epochs.push_back(e);
  }
  for (auto& p : encoder->parameters()) p.set_requires_grad(false);
  res.trained_train_mse = eval_mse(encoder, train);
  res.trained_heldout_mse = res.epochs.back().heldout_mse;
  res.train_seconds = seconds_since(t_train);
  return res;
}

}  // namespace gradnav::learn
