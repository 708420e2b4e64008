// libFuzzer target: 3DGS PLY reader (render/splat_io.h, read_ply), binary and ASCII.
#include "fuzz/fuzz_common.h"
#include "render/splat_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return gradnav::fuzz::run_reader(data, size, ".ply", [](const std::string& path) {
    gradnav::SplatReadReport report;
    const gradnav::GaussianCloud cloud = gradnav::read_ply(path, &report);
    // Invariants of a successful read: consistent arrays, the dropped count accounts for the difference.
    const std::size_t n = cloud.size();
    if (cloud.log_scales.size() != n || cloud.rotations.size() != n || cloud.opacity_logits.size() != n ||
        cloud.sh.size() != n * std::size_t(cloud.num_sh_coeffs()) * 3 || (!cloud.normals.empty() && cloud.normals.size() != n) ||
        report.num_read != n + report.num_dropped_nonfinite) {
      std::fprintf(stderr, "FINDING: read_ply returned an inconsistent cloud\n");
      std::abort();
    }
  });
}
