// libFuzzer target: reference trajectory CSV (planning/trajectory.h, read_trajectory_csv).
#include <cmath>

#include "fuzz/fuzz_common.h"
#include "planning/trajectory.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return gradnav::fuzz::run_reader(data, size, ".csv", [](const std::string& path) {
    const gradnav::planning::ReferenceTrajectory tr = gradnav::planning::read_trajectory_csv(path);
    // The documented contract: at least one sample, finite values, strictly increasing times; at() works.
    for (std::size_t k = 0; k < tr.size(); ++k) {
      const auto& s = tr.samples[k];
      if (!std::isfinite(s.t) || !s.p_W.allFinite() || !s.v_W.allFinite() || !s.a_W.allFinite() ||
          (k > 0 && !(s.t > tr.samples[k - 1].t))) {
        std::fprintf(stderr, "FINDING: read_trajectory_csv broke its contract at sample %zu\n", k);
        std::abort();
      }
    }
    (void)tr.at(0.5 * (tr.samples.front().t + tr.samples.back().t));
  });
}
