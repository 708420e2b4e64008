// Reading and writing the trainers' checkpoint files (LibTorch archives: a zip of pickled records), the one place
// that guards against malformed files. Every error is a gradnav::Error that names the file: the archive's records
// are CRC-checked before LibTorch reads them (learn/archive_check.h), every tensor taken from the file is checked
// against its storage (LibTorch 1.13 trusts the pickled sizes), a module keeps its parameter shapes and an
// optimizer state matches its parameter. Used by learn/trainer.h (whole checkpoints) and learn/agent.h (weights).
//
// Layout: one sub-archive per module and optimizer under its key, plus
//   dims [5] int64       obs, privileged, embedding, latent, history
//   algorithm uint8[]    shac | bptt | ppo (absent in checkpoints written before BPTT and PPO had them: shac)
//   config_yaml uint8[]  the YAML the run was made from
// and the trainer's counters, statistics, RNG state and rollout carry-over (learn/trainer.cpp).
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include <torch/torch.h>

namespace gradnav::learn::checkpoint {

class Writer {
 public:
  void module(const std::string& key, const torch::nn::Module& m);
  void optimizer(const std::string& key, const torch::optim::Optimizer& opt);
  void tensor(const std::string& key, const torch::Tensor& t);
  void text(const std::string& key, const std::string& s);
  // Atomic (core/file_io.h write_file_atomic); parent folders are created.
  void save(const std::string& path);

 private:
  torch::serialize::OutputArchive ar_;
};

class Reader {
 public:
  // gradnav::Error "<path>: checkpoint not found" / "<path>: not a gradnav checkpoint (...)".
  explicit Reader(const std::string& path);
  const std::string& path() const { return path_; }
  // Checks `dims` against the expected sizes; privileged < 0 is not checked.
  void check_dims(int64_t obs, int64_t embedding, int64_t latent, int64_t history, int64_t privileged = -1);
  // Loads a module in place; its parameter and buffer shapes must not change.
  void module(const std::string& key, torch::nn::Module& m);
  void optimizer(const std::string& key, torch::optim::AdamW& opt);
  torch::Tensor tensor(const std::string& key);
  bool try_tensor(const std::string& key, torch::Tensor* out);  // false when the key is absent
  std::string text(const std::string& key);
  bool try_text(const std::string& key, std::string* out);

 private:
  // Reads the sub-archive `key` into `load`; LibTorch's errors become a gradnav::Error naming the file.
  void sub_archive(const std::string& key, const std::function<void(torch::serialize::InputArchive&)>& load);
  std::string path_;
  torch::serialize::InputArchive ar_;
};

// Runs `load` and turns anything but a gradnav::Error into one naming `path` ("not a valid gradnav checkpoint").
void guarded(const std::string& path, const std::function<void()>& load);

}  // namespace gradnav::learn::checkpoint
