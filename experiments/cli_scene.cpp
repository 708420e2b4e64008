// gradnav scene make | info | convert | import | to-world  (scene validate is registered by cli_plan.cpp).
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <memory>
#include <optional>

#include "core/error.h"
#include "core/file_io.h"
#include "experiments/commands.h"
#ifdef GRADNAV_HAVE_PLANNING  // the suggested start and goal are checked against planning/'s obstacle geometry
#include "planning/collision_world.h"
#include "planning/obstacles.h"
#include "planning/planner.h"
#include "planning/validate.h"
#endif
#include "render/capture_import.h"
#include "render/capture_synth.h"
#include "render/scene_synth.h"
#include "render/splat_io.h"

namespace gradnav::cli {
namespace {

namespace fs = std::filesystem;

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", std::abs(v) < 1e-12 ? 0.0 : v);
  return buf;
}
std::string vec(const Eigen::Vector3d& v) { return "[" + num(v.x()) + ", " + num(v.y()) + ", " + num(v.z()) + "]"; }
std::string vec2(const Eigen::Vector3d& v) {  // rounded to centimetres: what a user types
  char buf[96];
  auto c = [](double x) { return std::abs(x) < 0.005 ? 0.0 : x; };  // no "-0.00"
  std::snprintf(buf, sizeof buf, "[%.2f, %.2f, %.2f]", c(v.x()), c(v.y()), c(v.z()));
  return buf;
}

bool is_yaml(const std::string& path) {
  const std::string e = fs::path(path).extension().string();
  return e == ".yaml" || e == ".yml";
}

void register_make(CLI::App* scene) {
  struct MakeArgs {
    std::vector<std::string> names;
    std::string out_dir = "scenes";
    int seed = 1;
    int gaussians = SynthOptions{}.target_gaussians;
    int sh_degree = 0;
    std::string capture;
    double units = CaptureStyle{}.units_per_metre;
  };
  auto make = std::make_shared<MakeArgs>();
  CLI::App* mk = scene->add_subcommand("make", "Synthesize named scenes (PLY + scene YAML)");
  mk->add_option("names", make->names, "Scene names, or 'all'")->required();
  mk->add_option("-o,--out", make->out_dir, "Output folder")->capture_default_str();
  mk->add_option("--seed", make->seed, "Synthesis seed")->capture_default_str();
  mk->add_option("--gaussians", make->gaussians, "Approximate number of Gaussians")
      ->check(CLI::Range(1000, 5000000))
      ->capture_default_str();
  mk->add_option("--sh-degree", make->sh_degree, "SH degree of the written scene")->check(CLI::Range(0, 3));
  mk->add_option("--capture", make->capture,
                 "Instead, write only a capture-like splat file <name>_capture.<ext> (ext: ply, compressed.ply, spz, "
                 "splat): the scene in a COLMAP-style y-down frame at an arbitrary scale, with far floaters and "
                 "saturated opacities (render/capture_synth.h), for trying `scene import`");
  mk->add_option("--capture-units", make->units, "Capture units per metre")->check(CLI::Range(1e-3, 1e6))->capture_default_str();
  mk->callback([make] {
    std::vector<std::string> names = make->names;
    if (names.size() == 1 && names[0] == "all") names = named_scene_names();
    for (const auto& name : names) {
      SynthOptions o;
      o.seed = make->seed;
      o.target_gaussians = make->gaussians;
      o.sh_degree = make->sh_degree;
      const SynthScene s = synthesize_scene(name, o);
      if (make->capture.empty()) {
        const std::string yaml = write_scene(s, make->out_dir);
        std::printf("%s: %zu Gaussians -> %s\n", name.c_str(), s.cloud.size(), yaml.c_str());
        continue;
      }
      CaptureStyle style;
      style.units_per_metre = make->units;
      const GaussianCloud cap = make_capture_like(s.cloud, style);
      fs::create_directories(make->out_dir);
      const std::string path = (fs::path(make->out_dir) / (name + "_capture." + make->capture)).string();
      write_splats(path, cap);
      std::printf("%s: capture-like %s, %zu Gaussians (SH degree %d), %.4g units per metre, y down -> %s\n",
                  name.c_str(), splat_format_name(splat_format_for_path(path)), cap.size(), cap.sh_degree,
                  style.units_per_metre, path.c_str());
    }
  });
}

void register_info(CLI::App* scene) {
  auto info_file = std::make_shared<std::string>();
  CLI::App* info = scene->add_subcommand("info", "Statistics of a splat file (PLY, compressed PLY, SPZ, .splat) or scene YAML");
  info->add_option("file", *info_file, "Splat file or scene YAML")->required();
  info->callback([info_file] {
    std::string path = *info_file;
    if (is_yaml(path)) {
      const SceneSpec spec = SceneSpec::load(path);
      std::printf("scene %s: splat %s, %zu waypoints%s\n", spec.name.c_str(), spec.splat_path.c_str(),
                  spec.waypoints_W.size(), spec.gate ? ", gate" : "");
      path = spec.splat_path;
    }
    SplatReadReport report;
    const GaussianCloud cloud = read_splats(path, &report);
    std::printf("%s (%s)\n%s", path.c_str(), splat_format_name(report.format), format_stats(compute_stats(cloud)).c_str());
    if (report.num_dropped_nonfinite) std::printf("dropped (non-finite): %zu\n", report.num_dropped_nonfinite);
  });
}

void register_convert(CLI::App* scene) {
  struct Args {
    std::string in, out;
    int spz_version = 4;
    bool ascii = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = scene->add_subcommand(
      "convert", "Convert a splat file between formats; IN by content, OUT by name: .ply (INRIA), .compressed.ply, .spz, .splat");
  cmd->add_option("in", a->in, "Input splat file (any supported format)")->required();
  cmd->add_option("out", a->out, "Output splat file")->required();
  cmd->add_option("--spz-version", a->spz_version, "SPZ version to write")->check(CLI::Range(2, 4))->capture_default_str();
  cmd->add_flag("--ascii", a->ascii, "Write an INRIA PLY as ASCII");
  cmd->callback([a] {
    SplatReadReport report;
    const GaussianCloud cloud = read_splats(a->in, &report);
    SplatWriteOptions o;
    o.spz_version = a->spz_version;
    o.ply_format = a->ascii ? PlyFormat::kAscii : PlyFormat::kBinaryLittleEndian;
    const SplatFormat out_format = splat_format_for_path(a->out);
    if (cloud.sh_degree > 0 && out_format == SplatFormat::kAntimatterSplat)
      std::fprintf(stderr, "warning: %s: .splat stores no view-dependent colour; SH degree %d dropped to 0\n",
                   a->out.c_str(), cloud.sh_degree);
    write_splats(a->out, cloud, o);
    std::printf("%s (%s, %zu Gaussians, SH degree %d) -> %s (%s)\n", a->in.c_str(), splat_format_name(report.format),
                cloud.size(), cloud.sh_degree, a->out.c_str(), splat_format_name(out_format));
  });
}

void register_import(CLI::App* scene) {
  struct Args {
    std::string capture, out, up, name;
    double scale = 0, height = 0;
    std::vector<double> crop;
    bool keep_yaw = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = scene->add_subcommand(
      "import", "Make a scene YAML for a capture in its own frame and units: transform to W (z up, metres), bounds, "
                "a suggested start and goal, and a template for the route");
  cmd->add_option("capture", a->capture, "Splat file (any supported format)")->required();
  cmd->add_option("-o,--out", a->out, "Scene YAML to write")->required();
  cmd->add_option("--up", a->up, "The capture's up axis: +x -x +y -y +z -z or 'x,y,z' (default: guessed; COLMAP: -y)");
  auto* scale = cmd->add_option("--scale", a->scale, "Metres per capture unit")->check(CLI::PositiveNumber);
  cmd->add_option("--height-m", a->height, "Height of the capture's dense region (floor to top), metres: sets the scale")
      ->check(CLI::PositiveNumber)
      ->excludes(scale);
  cmd->add_option("--crop", a->crop, "xmin ymin zmin xmax ymax zmax: analyse only this box, in the capture's own "
                                     "coordinates (as `scene info CAPTURE` prints them)")
      ->expected(6);
  cmd->add_flag("--keep-yaw", a->keep_yaw, "Keep the capture's horizontal axes (default: turn about up to the dense "
                                           "region's smallest footprint, so a room's walls run along x and y)");
  cmd->add_option("--name", a->name, "Scene name (default: the YAML's file name)");
  cmd->callback([a] {
    SplatReadReport report;
    const GaussianCloud cloud_F = read_splats(a->capture, &report);
    CaptureImportOptions o;
    if (!a->up.empty()) o.up_F = parse_axis(a->up, "--up");
    if (a->scale > 0) o.scale = a->scale;
    if (a->height > 0) o.height_m = a->height;
    o.align_yaw = !a->keep_yaw;
    if (!a->crop.empty()) {
      const Eigen::Vector3d lo(a->crop[0], a->crop[1], a->crop[2]), hi(a->crop[3], a->crop[4], a->crop[5]);
      if ((hi - lo).minCoeff() <= 0) throw Error("--crop: max must exceed min on every axis");
      o.crop_F = Eigen::AlignedBox3d(lo, hi);
    }
    const CaptureFrame f = analyze_capture(cloud_F, o, a->capture);
    std::printf("%s: %s, %zu Gaussians (SH degree %d)\n", a->capture.c_str(), splat_format_name(report.format),
                cloud_F.size(), cloud_F.sh_degree);
    for (const auto& n : f.notes) std::printf("  %s\n", n.c_str());

    // Suggested start and goal: free points near the two ends of the long horizontal axis at 1.25 m.
    const Eigen::AlignedBox3d& b = f.bounds_W;
    const Eigen::Vector3d size = b.sizes();
    const int axis = size.x() >= size.y() ? 0 : 1;
    const double z = std::clamp(1.25, b.min().z(), b.max().z());
    const double end = std::min(1.5, 0.2 * size[axis]);
    Eigen::Vector3d wish_start(b.center().x(), b.center().y(), z), wish_goal = wish_start;
    wish_start[axis] = b.min()[axis] + end;
    wish_goal[axis] = b.max()[axis] - end;
    double c_start = 0, c_goal = 0;
#ifdef GRADNAV_HAVE_PLANNING
    GaussianCloud cloud_W = cloud_F;
    cloud_W.transform(f.scale, f.q_WF.toRotationMatrix(), f.t_W);
    const planning::ObstacleSet obstacles = planning::extract_obstacles(cloud_W, planning::PlanOptions{}.obstacles);
    const planning::CollisionWorld world(obstacles);
    const double need = planning::kPlanDroneRadius + planning::kPlanMargin + 0.3;
    const auto start = planning::free_point_near(world, b, wish_start, need, 0.25, 4000, &c_start);
    const auto goal = planning::free_point_near(world, b, wish_goal, need, 0.25, 4000, &c_goal);
    if (!start || !goal)
      std::printf("  warning: no free point with %.2f m clearance near the %s end; start/goal are placeholders to edit\n",
                  need, !start ? "start" : "goal");
#else
    const std::optional<Eigen::Vector3d> start, goal;
    std::printf("  warning: built without planning/: start and goal are not checked for free space\n");
#endif
    const Eigen::Vector3d p_start = start.value_or(wish_start), p_goal = goal.value_or(wish_goal);
    const double yaw = axis == 0 ? 0.0 : M_PI / 2;
    std::printf("  start: %s m (free space near the low-%c end, clearance %.2f m); goal: %s m (clearance %.2f m)\n",
                vec2(p_start).c_str(), "xy"[axis], c_start, vec2(p_goal).c_str(), c_goal);

    // The YAML, with comments: written as text, then read back so that what we wrote is what load() accepts.
    const fs::path out(a->out);
    std::string splat = fs::absolute(a->capture).lexically_normal().string();
    const fs::path rel = fs::relative(splat, fs::absolute(out).parent_path());
    if (!rel.empty() && rel.native().rfind("..", 0) != 0) splat = rel.string();
    const std::string name = a->name.empty() ? out.stem().string() : a->name;
    const Eigen::Quaterniond& q = f.q_WF;
    std::string y;
    y += "# Scene imported by `gradnav scene import` from " + a->capture + ". What it decided:\n";
    for (const auto& n : f.notes) y += "#   " + n + "\n";
    y += "# Coordinates below are in W: metres, z up, origin at the dense region's floor centre.\n";
    y += "# Next: fill in the route (waypoints, in order; a gate if the course has one), then\n";
    y += "#   gradnav scene validate --scene " + a->out + "     # every route point in free space?\n";
    y += "# `gradnav scene to-world --scene " + a->out + " X Y Z` maps a point picked in the capture's own frame\n";
    y += "# (e.g. in a splat viewer) into W; `gradnav render --scene " + a->out + " --pose x y z 1 0 0 0` shows a view.\n";
    y += "name: " + name + "\n";
    y += "splat: " + splat + "\n";
    y += "transform: {scale: " + num(f.scale) + ", rotation_wxyz: [" + num(q.w()) + ", " + num(q.x()) + ", " +
         num(q.y()) + ", " + num(q.z()) + "], translation: " + vec(f.t_W) + "}\n";
    y += "bounds: {min: " + vec2(f.bounds_W.min()) + ", max: " + vec2(f.bounds_W.max()) + "}   # the flyable box\n";
    y += "start: " + vec2(p_start) + "   # suggested: free space near one end\n";
    y += "start_yaw: " + num(yaw) + "   # rad about z; 0 faces +x\n";
    y += "waypoints: []   # replace with the route, e.g.\n";
    y += "# waypoints:\n#   - [x, y, z]   # 1: e.g. the gate centre\n#   - [x, y, z]   # 2\n";
    y += "goal: " + vec2(p_goal) + "   # suggested: free space near the other end; usually the last waypoint\n";
    y += "# gate: {center: [x, y, z], yaw: 0, opening: 1.0, frame_width: 0.15}   # optional: a gate to fly through\n";
    y += "camera: {width: 64, height: 36}\n";
    write_text_atomic(a->out, y);
    const SceneSpec check = SceneSpec::load(a->out);
    std::printf("-> %s (far plane %.1f m: twice the bounds' diagonal)\n", a->out.c_str(), check.render_far_plane());
  });
}

void register_to_world(CLI::App* scene) {
  struct Args {
    std::string scene;
    std::vector<double> p;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = scene->add_subcommand("to-world", "Map points from a scene's splat frame (the capture's own) into W");
  cmd->add_option("--scene", a->scene, "Scene YAML")->required();
  cmd->add_option("xyz", a->p, "x y z [x y z ...] in the splat file's coordinates")->required();
  cmd->callback([a] {
    if (a->p.size() % 3 != 0) throw Error("to-world: give coordinates in threes (x y z), got " + std::to_string(a->p.size()));
    const SceneSpec s = SceneSpec::load(a->scene);
    for (std::size_t i = 0; i < a->p.size(); i += 3) {
      const Eigen::Vector3d p_F(a->p[i], a->p[i + 1], a->p[i + 2]);
      const Eigen::Vector3d p_W = s.transform_scale * (s.transform_rotation * p_F) + s.transform_translation;
      std::printf("%s\n", vec2(p_W).c_str());
    }
  });
}

}  // namespace

void register_scene_commands(CLI::App& app) {
  CLI::App* scene = app.add_subcommand("scene", "Make, inspect, convert, import and validate scenes");
  scene->require_subcommand(1);
  register_make(scene);
  register_info(scene);
  register_convert(scene);
  register_import(scene);
  register_to_world(scene);
}

}  // namespace gradnav::cli
