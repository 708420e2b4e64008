// gradnav pretrain-encoder: trains the visual backbone to predict the 4 x 6 pooled depth from rendered images of a
// scene (learn/encoder_pretrain.h), compares it with the default frozen random backbone under a fitted linear head,
// and writes the weights for visual.weights.
//   <out>            TorchScript module with features.* (the backbone) and fc.* (the depth head, 512 -> 24)
//   <out stem>.csv   per epoch: epoch, train_mse, heldout_mse (m^2), seconds
//   <out stem>.md    the comparison table and the command
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>

#include "core/error.h"
#include "experiments/cli_learn_util.h"
#include "experiments/commands.h"
#include "learn/encoder_pretrain.h"

namespace gradnav::cli {

namespace {

namespace fs = std::filesystem;
using learn::EncoderPretrainProgress;

std::string table(const learn::EncoderPretrainResult& r) {
  char b[2048];
  std::snprintf(b, sizeof b,
                "| model | train MSE (m^2) | held-out MSE (m^2) | held-out RMSE (m) |\n"
                "|---|---|---|---|\n"
                "| mean d_t of the training images | %.4f | %.4f | %.3f |\n"
                "| frozen random backbone, its random fc (the default e_t, 24-d) + ridge readout "
                "| %.4f | %.4f | %.3f |\n"
                "| frozen random backbone (512 features) + ridge head (linear probe) | %.4f | %.4f | %.3f |\n"
                "| pretrained backbone + head | %.4f | %.4f | %.3f |\n",
                r.mean_train_mse, r.mean_heldout_mse, std::sqrt(r.mean_heldout_mse), r.probe_e_train_mse,
                r.probe_e_heldout_mse, std::sqrt(r.probe_e_heldout_mse), r.probe_train_mse, r.probe_heldout_mse,
                std::sqrt(r.probe_heldout_mse), r.trained_train_mse, r.trained_heldout_mse,
                std::sqrt(r.trained_heldout_mse));
  return b;
}

void register_pretrain_encoder(CLI::App& app) {
  struct Args {
    learn::EncoderPretrainConfig cfg;
    std::string out;
    bool quiet = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand(
      "pretrain-encoder",
      "Pretrain the visual backbone on rendered images (predict the 4x6 pooled depth); compare with frozen random");
  learn::EncoderPretrainConfig& c = a->cfg;
  cmd->add_option("--scene", c.scene, "Named scene or scene YAML")->capture_default_str();
  cmd->add_option("-o,--out", a->out, "Weights file to write (TorchScript, for visual.weights)")->required();
  cmd->add_option("--backbone", c.backbone, "small_cnn | small_cnn_global | squeezenet")->capture_default_str();
  cmd->add_option("--images", c.train_images, "Training images")->capture_default_str();
  cmd->add_option("--heldout", c.heldout_images, "Held-out images (independent poses)")->capture_default_str();
  cmd->add_option("--epochs", c.epochs, "Passes over the training images")->capture_default_str();
  cmd->add_option("--batch", c.batch_size, "Minibatch size")->capture_default_str();
  cmd->add_option("--lr", c.lr, "Adam learning rate (cosine decay to 5 %)")->capture_default_str();
  cmd->add_option("--seed", c.seed, "Poses, initialization and shuffling")->capture_default_str();
  cmd->add_option("--threads", c.num_threads, "Renderer and LibTorch threads")->capture_default_str();
  cmd->add_option("--position-range", c.position_range, "Cube side (m) of the position noise around the reference")
      ->capture_default_str();
  cmd->add_option("--attitude-range", c.attitude_range, "Roll/pitch noise (rad, uniform +-)")->capture_default_str();
  cmd->add_option("--yaw-range", c.yaw_range, "Yaw noise around the reference heading (rad, uniform +-)")
      ->capture_default_str();
  cmd->add_flag("-q,--quiet", a->quiet, "No progress output");
  cmd->callback([a] {
    const learn::EncoderPretrainConfig& cfg = a->cfg;
    const fs::path out(a->out);
    if (out.has_parent_path()) fs::create_directories(out.parent_path());
    const std::string stem = (out.parent_path() / out.stem()).string();
    const bool tty = isatty(fileno(stdout)) && !a->quiet;
    const auto t0 = std::chrono::steady_clock::now();
    auto phase_start = t0;
    EncoderPretrainProgress::Phase phase = EncoderPretrainProgress::Phase::kRender;
    const int64_t batches_per_epoch = (int64_t(cfg.train_images) + cfg.batch_size - 1) / std::max(1, cfg.batch_size);
    auto progress = [&](const EncoderPretrainProgress& p) {
      const auto now = std::chrono::steady_clock::now();
      if (p.phase != phase) {
        phase = p.phase;
        phase_start = now;
      }
      if (a->quiet) return;
      const double el = std::chrono::duration<double>(now - phase_start).count();
      const double eta = p.done > 0 ? el / double(p.done) * double(p.total - p.done) : -1.0;
      const int width = 24, filled = p.total > 0 ? int(width * double(p.done) / double(p.total)) : 0;
      const std::string bar = "[" + std::string(filled, '#') + std::string(width - filled, '.') + "] ";
      char line[256];
      if (p.phase == EncoderPretrainProgress::Phase::kRender)
        std::snprintf(line, sizeof line, "%srender %lld/%lld images | ETA %s", bar.c_str(), (long long)p.done,
                      (long long)p.total, fmt_duration(eta).c_str());
      else if (p.phase == EncoderPretrainProgress::Phase::kProbe)
        std::snprintf(line, sizeof line, "fitting the linear probe on the frozen random backbone");
      else
        std::snprintf(line, sizeof line, "%sepoch %d/%d | train MSE %.4f m^2 | ETA %s", bar.c_str(), p.epoch,
                      cfg.epochs, p.loss, fmt_duration(eta).c_str());
      if (tty) {
        std::printf("\r%s\x1b[K", line);
      } else if (p.phase == EncoderPretrainProgress::Phase::kTrain ? p.done % batches_per_epoch == 0
                                                                     : p.done == p.total) {
        std::printf("%s\n", line);  // a log: one line per epoch or phase
      }
      std::fflush(stdout);
    };
    learn::VisualEncoder encoder{nullptr};
    const learn::EncoderPretrainResult r = learn::pretrain_encoder(cfg, encoder, progress);
    if (tty) std::printf("\n");
    encoder->save_backbone(a->out);

    std::string csv = "epoch,train_mse,heldout_mse,seconds\n";
    for (const auto& e : r.epochs) {
      char b[128];
      std::snprintf(b, sizeof b, "%d,%.6g,%.6g,%.3f\n", e.epoch, e.train_mse, e.heldout_mse, e.seconds);
      csv += b;
    }
    write_text_atomic(stem + ".csv", csv);
    std::ostringstream md;
    md << "# pretrain-encoder: " << cfg.backbone << " on " << cfg.scene << "\n\n"
       << "`gradnav pretrain-encoder --scene " << cfg.scene << " --backbone " << cfg.backbone << " --images "
       << cfg.train_images << " --heldout " << cfg.heldout_images << " --epochs " << cfg.epochs << " --batch "
       << cfg.batch_size << " --lr " << cfg.lr << " --seed " << cfg.seed << " --threads " << cfg.num_threads
       << " -o " << a->out << "`\n\n"
       << "Target: d_t, the 4x6 average-pooled depth (m, clamped to 10 m); mean " << r.mean_depth << " m. "
       << "Ridge strength of the probe " << r.probe_ridge << ".\n\n"
       << table(r) << "\n"
       << "Rendering " << fmt_duration(r.render_seconds) << ", probe + training " << fmt_duration(r.train_seconds)
       << ".\n";
    write_text_atomic(stem + ".md", md.str());
    if (!a->quiet) {
      std::printf("\n%s\n", table(r).c_str());
      std::printf("weights %s (features.* + fc.*; use as visual.weights with backbone %s), per-epoch losses %s.csv, "
                  "summary %s.md; rendering %s, probe + training %s\n",
                  a->out.c_str(), cfg.backbone.c_str(), stem.c_str(), stem.c_str(),
                  fmt_duration(r.render_seconds).c_str(), fmt_duration(r.train_seconds).c_str());
    }
  });
}

}  // namespace

void register_encoder_commands(CLI::App& app) { register_pretrain_encoder(app); }

}  // namespace gradnav::cli
