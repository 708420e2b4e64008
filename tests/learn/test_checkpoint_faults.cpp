// Corrupted checkpoints (issue 8, crash safety): a truncated, bit-flipped, foreign or incomplete checkpoint file
// is refused with a gradnav::Error naming the file -- never a crash, and never LibTorch's own c10::Error, which
// the CLI reports as an internal error. The archive is CRC-checked before LibTorch reads it
// (learn/archive_check.h).
#include "tests/sim/torch_catch.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>

#include <caffe2/serialize/inline_container.h>
#include <torch/torch.h>

#include "core/error.h"
#include "learn/hover_env.h"
#include "learn/shac.h"
#include "learn/train_config.h"
#include "tests/temp_dir.h"

using namespace gradnav;
using namespace gradnav::learn;
using gradnav::test::TempDir;
namespace fs = std::filesystem;

namespace {

TrainConfig tiny_hover_config() {
  return TrainConfig::parse(R"(
task: hover
seed: 3
num_threads: 1
horizon: 8
actor: {units: [16]}
critic: {units: [16], iterations: 1, num_batch: 1}
cenet: {encoder_units: [16], decoder_units: [16], latent: 4}
hover: {num_envs: 4, episode_length: 20, seed: 5}
)",
                            "tiny_hover.yaml");
}

std::string read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}
void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
}

// What load() threw: "gradnav::Error: <message>", "other: <message>" or "no error".
std::string load_outcome(ShacTrainer& t, const std::string& path) {
  try {
    t.load(path);
  } catch (const gradnav::Error& e) {
    return std::string("gradnav::Error: ") + e.what();
  } catch (const std::exception& e) {
    return std::string("other: ") + e.what();
  }
  return "no error";
}

std::size_t size_of(caffe2::serialize::PyTorchStreamReader& r, const std::string& record) {
  return std::get<1>(r.getRecord(record));
}

void check_refused(ShacTrainer& t, const std::string& path) {
  const std::string outcome = load_outcome(t, path);
  INFO(outcome.substr(0, 400));
  CHECK(outcome.rfind("gradnav::Error: " + path + ": ", 0) == 0);
}

}  // namespace

TEST_CASE("corrupted checkpoints are refused with a gradnav::Error naming the file", "[learn][faults]") {
  TempDir tmp("ckpt_faults");
  const TrainConfig cfg = tiny_hover_config();
  HoverEnv env(cfg.hover);
  ShacTrainer trainer(cfg, env);
  trainer.train_epoch();
  const std::string good = tmp.path("good.pt");
  trainer.save(good);
  const std::string bytes = read_bytes(good);
  REQUIRE(bytes.size() > 1000);
  REQUIRE(load_outcome(trainer, good) == "no error");

  SECTION("empty, foreign and random files") {
    write_bytes(tmp.path("empty.pt"), "");
    check_refused(trainer, tmp.path("empty.pt"));
    write_bytes(tmp.path("text.pt"), "task: hover\n");
    check_refused(trainer, tmp.path("text.pt"));
    std::mt19937 rng(1);
    std::string noise(bytes.size(), '\0');
    for (char& c : noise) c = char(rng());
    write_bytes(tmp.path("noise.pt"), noise);
    check_refused(trainer, tmp.path("noise.pt"));
  }
  SECTION("truncated at 1%, 50% and 99%, as a kill during a non-atomic write would leave it") {
    for (double f : {0.01, 0.5, 0.99}) {
      const std::string p = tmp.path("cut_" + std::to_string(int(f * 100)) + ".pt");
      write_bytes(p, bytes.substr(0, std::size_t(f * double(bytes.size()))));
      check_refused(trainer, p);
    }
  }
  SECTION("64 flipped bytes at 10 places") {
    for (int k = 1; k <= 10; ++k) {
      std::string b = bytes;
      const std::size_t at = b.size() * std::size_t(k) / 11;
      for (std::size_t i = at; i < std::min(b.size(), at + 64); ++i) b[i] = char(b[i] ^ 0xff);
      const std::string p = tmp.path("flip_" + std::to_string(k) + ".pt");
      write_bytes(p, b);
      const std::string outcome = load_outcome(trainer, p);
      INFO("flip at byte " << at << ": " << outcome.substr(0, 400));
      // Every record is CRC-checked (learn/archive_check.h), but flips in the zip headers' alignment padding or
      // timestamps can pass: then the load succeeds, which is not a crash. Anything but a gradnav::Error or
      // success is a finding.
      CHECK((outcome == "no error" || outcome.rfind("gradnav::Error: " + p + ": ", 0) == 0));
    }
  }
  SECTION("one flipped bit in a TorchScript code record is refused by the CRC check") {
    // LibTorch 1.13 reads the records without checking their CRC-32, and this very flip in a module's code
    // record made its script parser crash (SIGSEGV; found by fuzz/fuzz_checkpoint.cpp).
    std::string b = bytes;
    const std::size_t at = b.find("__parameters__");
    REQUIRE(at != std::string::npos);
    b[at + 5] = char(b[at + 5] ^ 0x20);  // "__parAmeters__"
    const std::string p = tmp.path("code_flip.pt");
    write_bytes(p, b);
    check_refused(trainer, p);
    CHECK_THROWS_WITH(trainer.load(p), Catch::Contains("CRC-32 mismatch"));
    CHECK_THROWS_WITH(ShacTrainer::read_config_text(p), Catch::Contains("CRC-32 mismatch"));
  }
  SECTION("every tensor record cut short, in an archive with valid CRCs") {
    // LibTorch 1.13 takes a tensor's size from the pickled table, not from its record, so a short record gave a
    // tensor reaching past its allocation (a heap overflow found by fuzz/fuzz_checkpoint.cpp).
    caffe2::serialize::PyTorchStreamReader reader(good);
    std::vector<std::string> names = reader.getAllRecords();
    int cut = 0, refused = 0;
    for (const std::string& victim : names) {
      if (victim.rfind("data/", 0) != 0) continue;
      const std::string p = tmp.path("short.pt");
      {
        caffe2::serialize::PyTorchStreamWriter w(p);
        for (const std::string& n : names) {
          if (n == "version" || n == ".data/version") continue;
          auto [data, size] = reader.getRecord(n);
          w.writeRecord(n, data.get(), n == victim ? size / 2 : size);
        }
        w.writeEndOfFile();
      }
      HoverEnv env2(cfg.hover);
      ShacTrainer fresh(cfg, env2);
      const std::string outcome = load_outcome(fresh, p);
      INFO("record " << victim << ": " << outcome.substr(0, 300));
      ++cut;
      if (outcome.rfind("gradnav::Error: " + p + ": ", 0) == 0) {
        ++refused;
        continue;
      }
      // Accepted only where the cut lies within the allocator's rounding of the record's allocation (glibc
      // rounds small 64-byte-aligned blocks up by tens of bytes): the tensor then stays inside memory it owns.
      // AddressSanitizer's allocator is exact, so there every cut is refused.
#if defined(__SANITIZE_ADDRESS__)
      FAIL_CHECK("accepted under AddressSanitizer");
#endif
      CHECK(outcome == "no error");
      CHECK(size_of(reader, victim) <= 128);
    }
    CHECK(cut > 20);
    CHECK(refused > cut / 2);
  }
  SECTION("a valid LibTorch archive that is not a gradnav checkpoint") {
    torch::serialize::OutputArchive ar;
    ar.write("weights", torch::ones({3}));
    ar.save_to(tmp.path("foreign.pt"));
    check_refused(trainer, tmp.path("foreign.pt"));
  }
  SECTION("a checkpoint with malformed bookkeeping tensors") {
    torch::serialize::OutputArchive ar;
    ar.write("dims", torch::tensor({int64_t(1)}));  // 1 entry instead of 5
    ar.save_to(tmp.path("short_dims.pt"));
    check_refused(trainer, tmp.path("short_dims.pt"));
  }
  SECTION("the stored config text of a corrupted file") {
    write_bytes(tmp.path("half.pt"), bytes.substr(0, bytes.size() / 2));
    CHECK_THROWS_AS(ShacTrainer::read_config_text(tmp.path("half.pt")), gradnav::Error);
  }
}
