// libFuzzer target: antimatter15 .splat reader (render/splat_io.h, read_antimatter_splat).
#include "fuzz/fuzz_common.h"
#include "render/splat_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return gradnav::fuzz::run_reader(data, size, ".splat", [](const std::string& path) {
    gradnav::SplatReadReport report;
    const gradnav::GaussianCloud cloud = gradnav::read_antimatter_splat(path, &report);
    // Every kept Gaussian is finite (non-finite rows are dropped, never passed on).
    for (std::size_t i = 0; i < cloud.size(); ++i)
      if (!cloud.means[i].allFinite() || !cloud.log_scales[i].allFinite() || !cloud.rotations[i].allFinite() ||
          !std::isfinite(cloud.opacity_logits[i])) {
        std::fprintf(stderr, "FINDING: read_antimatter_splat kept a non-finite Gaussian %zu\n", i);
        std::abort();
      }
  });
}
