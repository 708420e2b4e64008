// libFuzzer target: scene YAML (render/scene.h, SceneSpec::load) and through it the strict YAML reader
// (render/yaml_util.h) and camera validation.
#include "fuzz/fuzz_common.h"
#include "render/scene.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  gradnav::fuzz::silence_std_streams();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return gradnav::fuzz::run_reader(data, size, ".yaml", [](const std::string& path) {
    const gradnav::SceneSpec s = gradnav::SceneSpec::load(path);
    // A loaded scene is usable: a non-empty box and a valid camera.
    if (!((s.bounds_W.max() - s.bounds_W.min()).minCoeff() > 0)) {
      std::fprintf(stderr, "FINDING: SceneSpec::load accepted empty bounds\n");
      std::abort();
    }
    try {
      s.camera.validate();
    } catch (const gradnav::Error& e) {  // the harness would take it for bad input: report it here
      std::fprintf(stderr, "FINDING: SceneSpec::load accepted an invalid camera: %s\n", e.what());
      std::abort();
    }
  });
}
