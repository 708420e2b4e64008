// libFuzzer target: scene YAML (render/scene.h, SceneSpec::load) and through it the strict YAML reader
// (core/yaml_reader.h) and camera validation.
#include "core/error.h"
#include "fuzz/fuzz_common.h"
#include "render/scene.h"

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
    // Round trip: what save() writes loads back to the same scene. Not for non-ASCII names and paths: yaml-cpp's
    // emitter replaces bytes that are not valid UTF-8 with U+FFFD in quoted strings (docs/reliability.md).
    auto ascii = [](const std::string& x) {
      for (unsigned char c : x)
        if (c >= 0x80) return false;
      return true;
    };
    if (!ascii(s.name) || !ascii(s.splat_path)) return;
    const std::string copy = gradnav::fuzz::temp_path(".copy.yaml");
    s.save(copy);
    const gradnav::SceneSpec t = gradnav::SceneSpec::load(copy);
    std::string differs;
    auto check = [&](bool same, const char* field) {
      if (!same) differs += std::string(" ") + field;
    };
    check(t.name == s.name, "name");
    check(t.splat_path == s.splat_path, "splat");
    check(t.transform_scale == s.transform_scale, "transform.scale");
    // load() normalizes the quaternion again: allow its last-bit change
    check((t.transform_rotation.coeffs() - s.transform_rotation.coeffs()).cwiseAbs().maxCoeff() <= 1e-15,
          "transform.rotation_wxyz");
    check(t.transform_translation == s.transform_translation, "transform.translation");
    check(t.bounds_W.min() == s.bounds_W.min() && t.bounds_W.max() == s.bounds_W.max(), "bounds");
    check(t.start_W == s.start_W, "start");
    check(t.start_yaw == s.start_yaw, "start_yaw");
    check(t.waypoints_W == s.waypoints_W, "waypoints");
    check(t.goal_W == s.goal_W, "goal");
    check(t.gate.has_value() == s.gate.has_value() &&
              (!t.gate || (t.gate->center_W == s.gate->center_W && t.gate->yaw == s.gate->yaw &&
                           t.gate->opening == s.gate->opening && t.gate->frame_width == s.gate->frame_width)),
          "gate");
    check(t.camera.width == s.camera.width && t.camera.height == s.camera.height && t.camera.fx == s.camera.fx &&
              t.camera.fy == s.camera.fy && t.camera.cx == s.camera.cx && t.camera.cy == s.camera.cy,
          "camera");
    check(t.seed == s.seed, "seed");
    if (!differs.empty()) {
      std::fprintf(stderr, "FINDING: SceneSpec save -> load changed:%s\n", differs.c_str());
      std::abort();
    }
  });
}
