// libFuzzer target: the checkpoint reader (learn/trainer.h Trainer::load, what `gradnav train --resume` uses,
// and Trainer::read_config_text, what `gradnav eval` reads first) on a tiny hover-task trainer. Any input must give a
// gradnav::Error or a trainer that then trains one epoch; anything else is a finding.
//
// A checkpoint is a zip archive (LibTorch's PyTorchStreamWriter) of records with CRCs, so mutated whole files
// mostly stop at the archive check (learn/archive_check.h). Two input forms:
//   "PK\x03\x04..."   the whole file, loaded as is (seed: a valid checkpoint)
//   <j0 j1> <bytes>   replaceable record j = j0 + 256 j1 (mod their count, ~115; see replaceable()) of a valid
//                     checkpoint built at start-up is replaced by <bytes> and the archive is rewritten with valid
//                     CRCs: mutations reach the pickled tensor tables and the raw tensor data and, through them,
//                     load()'s own checks and the epoch after an accepted load.
// GRADNAV_FUZZ_WRITE_SEEDS=<dir> makes the target write its seeds (scripts/fuzz.sh does, before each run: they
// follow this build's checkpoint layout). LibTorch itself is not coverage-instrumented: coverage feedback comes
// from gradnav's code (load, the env state checks, the epoch after an accepted load) only.
#include <caffe2/serialize/inline_container.h>
#include <torch/torch.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "fuzz/fuzz_common.h"
#include "learn/hover_env.h"
#include "learn/shac.h"
#include "learn/train_config.h"

namespace {

using gradnav::learn::HoverEnv;
using gradnav::learn::ShacTrainer;
using gradnav::learn::TrainConfig;

const TrainConfig& config() {
  static const TrainConfig c = TrainConfig::parse(R"(
task: hover
seed: 3
num_threads: 1
horizon: 1
actor: {units: [8]}
critic: {units: [8], iterations: 1, num_batch: 1}
cenet: {encoder_units: [8], decoder_units: [8], latent: 2, history: 2}
visual: {embedding: 1}
hover: {num_envs: 2, episode_length: 2, seed: 5}
)",
                                                  "fuzz_checkpoint.yaml");
  return c;
}

struct Record {
  std::string name;
  std::string bytes;
};

// The records of a valid checkpoint after 2 epochs (an episode ended, so every part of the state is non-empty),
// in name order; "version" is left out (the writer adds its own).
const std::vector<Record>& base_records() {
  static const std::vector<Record> records = [] {
    const std::string path = gradnav::fuzz::temp_path("_base.pt");
    HoverEnv env(config().hover);
    ShacTrainer t(config(), env);
    t.set_config_text("task: hover\n");
    t.train_epoch();
    t.train_epoch();
    t.save(path);
    caffe2::serialize::PyTorchStreamReader reader(path);
    std::vector<std::string> names = reader.getAllRecords();
    std::sort(names.begin(), names.end());
    std::vector<Record> out;
    for (const std::string& n : names) {
      if (n == "version" || n == ".data/version") continue;
      auto [data, size] = reader.getRecord(n);
      out.push_back({n, std::string(static_cast<const char*>(data.get()), size)});
    }
    std::remove(path.c_str());
    return out;
  }();
  return records;
}

// The records an input may replace: the pickled tables (data.pkl, constants.pkl) and the tensor data. Not the
// TorchScript code of the module archives (code/...): LibTorch 1.13 compiles it, and crafted code crashes its
// script parser (a LibTorch bug gradnav cannot fix; corrupted code is caught by the CRC check, which the
// whole-file inputs exercise).
const std::vector<std::size_t>& replaceable() {
  static const std::vector<std::size_t> idx = [] {
    std::vector<std::size_t> out;
    const std::vector<Record>& r = base_records();
    for (std::size_t k = 0; k < r.size(); ++k)
      if (r[k].name.rfind("code/", 0) != 0) out.push_back(k);
    return out;
  }();
  return idx;
}

void write_archive(const std::string& path, std::size_t replaced, const std::uint8_t* data, std::size_t size) {
  caffe2::serialize::PyTorchStreamWriter w(path);
  const std::vector<Record>& records = base_records();
  for (std::size_t k = 0; k < records.size(); ++k) {
    if (k == replaced) w.writeRecord(records[k].name, size ? static_cast<const void*>(data) : "", size);
    else w.writeRecord(records[k].name, records[k].bytes.data(), records[k].bytes.size());
  }
  w.writeEndOfFile();
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  gradnav::fuzz::silence_std_streams();
  torch::set_num_threads(1);
  replaceable();
  // GRADNAV_FUZZ_WRITE_SEEDS=<dir>: write the seeds (the whole valid file, one input per replaceable record), exit.
  if (const char* dir = std::getenv("GRADNAV_FUZZ_WRITE_SEEDS")) {
    const std::string whole = std::string(dir) + "/whole.pt";
    write_archive(whole, std::size_t(-1), nullptr, 0);
    const std::vector<Record>& records = base_records();
    for (std::size_t j = 0; j < replaceable().size(); ++j) {
      std::string name = records[replaceable()[j]].name;
      std::replace(name.begin(), name.end(), '/', '_');
      std::ofstream f(std::string(dir) + "/record_" + std::to_string(j) + "_" + name, std::ios::binary);
      f.put(char(j & 0xff));
      f.put(char(j >> 8));
      f << records[replaceable()[j]].bytes;
    }
    std::fprintf(stdout, "wrote %zu seeds to %s\n", replaceable().size() + 1, dir);
    std::exit(0);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const bool whole = size >= 4 && std::memcmp(data, "PK\x03\x04", 4) == 0;
  const std::string& path = gradnav::fuzz::temp_path(".pt");
  if (!whole) {
    if (size < 2) return 0;
    const std::size_t j = (std::size_t(data[0]) | std::size_t(data[1]) << 8) % replaceable().size();
    write_archive(path, replaceable()[j], data + 2, size - 2);
  }
  auto load = [&](const std::string& p) {
    try {
      (void)ShacTrainer::read_config_text(p);  // `gradnav eval` reads the stored config first
    } catch (const gradnav::Error&) {
    }
    HoverEnv env(config().hover);
    ShacTrainer t(config(), env);
    t.load(p);
    // Accepted: the trainer must be able to go on (one epoch of one step: an epoch costs ~0.1 s per step here).
    t.train_epoch();
  };
  if (whole) return gradnav::fuzz::run_reader(data, size, ".pt", load);
  return gradnav::fuzz::check_reader(path, load);  // the rebuilt archive is already at `path`
}
