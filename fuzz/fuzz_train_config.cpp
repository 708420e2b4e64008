// libFuzzer target: the training config YAML (learn/train_config.h): TrainConfig::load (the file given to
// `gradnav train --config`) and TrainConfig::parse (the config text stored in a checkpoint, read back by
// `gradnav eval`), on the same bytes. It nests the environment config (fuzzed alone by fuzz_env_config) and the
// hover task's section. Besides "no crash, only gradnav::Error": where both accept, they read the same values.
#include <cstdlib>
#include <string>

#include "fuzz/fuzz_common.h"
#include "learn/train_config.h"

namespace {

void check_same(const gradnav::learn::TrainConfig& a, const gradnav::learn::TrainConfig& b) {
  const bool same = a.seed == b.seed && a.max_epochs == b.max_epochs && a.horizon == b.horizon &&
                    a.actor_units == b.actor_units && a.critic_units == b.critic_units && a.task == b.task &&
                    a.backbone == b.backbone && a.backbone_weights == b.backbone_weights &&
                    a.env.num_envs == b.env.num_envs && a.env.scene == b.env.scene &&
                    a.env.reference.csv == b.env.reference.csv && a.hover.num_envs == b.hover.num_envs &&
                    a.lr_schedule == b.lr_schedule;
  if (!same) {
    std::fprintf(stderr, "FINDING: TrainConfig::load and TrainConfig::parse read the same text differently\n");
    std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  return gradnav::fuzz::run_reader(data, size, ".yaml", [&](const std::string& path) {
    gradnav::learn::TrainConfig parsed;
    bool parse_ok = false;
    try {
      parsed = gradnav::learn::TrainConfig::parse(text, path);
      parse_ok = true;
    } catch (const gradnav::Error&) {
    }
    const gradnav::learn::TrainConfig loaded = gradnav::learn::TrainConfig::load(path);
    if (parse_ok) check_same(loaded, parsed);
  });
}
