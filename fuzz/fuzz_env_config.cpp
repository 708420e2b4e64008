// libFuzzer target: the environment config YAML (sim/nav_env_config.h, NavEnvConfig::load), which includes the
// quadrotor dynamics and domain-randomization sections (sim/quad_config.h). Reading only: no LibTorch here.
#include "fuzz/fuzz_common.h"
#include "sim/nav_env_config.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return gradnav::fuzz::run_reader(data, size, ".yaml",
                                   [](const std::string& path) { (void)gradnav::sim::NavEnvConfig::load(path); });
}
