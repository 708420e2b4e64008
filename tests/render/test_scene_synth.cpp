// Procedural scenes: the named scenes' geometry (clear route, free gate opening), determinism, the size knob,
// SH degrees, and writing/resolving scene files.
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <set>
#include <thread>

#include "core/conventions.h"
#include "core/error.h"
#include "core/file_io.h"
#include "render/image_io.h"
#include "render/rasterizer.h"
#include "render/scene_synth.h"
#include "render/splat_io.h"
#include "tests/temp_dir.h"
#include "tests/yaml_numbers.h"

using namespace gradnav;
namespace fs = std::filesystem;
using Eigen::Vector3d;
using Eigen::Vector3f;

namespace {

using gradnav::test::TempDir;

// The 3-sigma ellipsoid of Gaussian i lies in the half-space {x : u.(x - mu) <= 3 sqrt(u' Sigma u)} for any unit
// u, so |p - mu| - 3 sqrt(u' Sigma u) with u toward p is a lower bound on the distance from p to the ellipsoid.
double clearance(const GaussianCloud& c, std::size_t i, const Vector3d& p) {
  const Vector3d d = p - c.means[i].cast<double>();
  const double r = d.norm();
  if (r < 1e-12) return 0.0;
  const Eigen::Matrix3d R = c.rotation(i).toRotationMatrix().cast<double>();
  const Vector3d s = c.scale(i).cast<double>();
  const double support = 3.0 * (s.asDiagonal() * R.transpose() * (d / r)).norm();
  return r - support;
}

double min_clearance(const GaussianCloud& c, const Vector3d& p) {
  double m = 1e9;
  for (std::size_t i = 0; i < c.size(); ++i) m = std::min(m, clearance(c, i, p));
  return m;
}

double segment_distance(const Vector3d& a, const Vector3d& b, const Vector3d& p) {
  const Vector3d ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / std::max(ab.squaredNorm(), 1e-12), 0.0, 1.0);
  return (a + t * ab - p).norm();
}

bool same_cloud(const GaussianCloud& a, const GaussianCloud& b) {
  auto eq = [](const auto& x, const auto& y) {
    return x.size() == y.size() && (x.empty() || std::memcmp(x.data(), y.data(), x.size() * sizeof(x[0])) == 0);
  };
  return a.sh_degree == b.sh_degree && eq(a.means, b.means) && eq(a.log_scales, b.log_scales) &&
         eq(a.rotations, b.rotations) && eq(a.opacity_logits, b.opacity_logits) && eq(a.sh, b.sh) &&
         eq(a.normals, b.normals);
}

bool is_gate_orange(const Vector3f& c) { return c.x() > 0.6 && c.y() < 0.5 && c.z() < 0.2 && c.x() > 1.8 * c.y(); }

}  // namespace

TEST_CASE("the five named scenes of the paper, ten more training gates and three held-out gates exist",
          "[scene_synth]") {
  const auto names = named_scene_names();
  CHECK(std::set<std::string>(names.begin(), names.end()) ==
        std::set<std::string>{"gate_left", "gate_mid", "gate_right", "gate_y_m105", "gate_y_m095", "gate_y_m085",
                              "gate_y_m045", "gate_y_m035", "gate_y_p015", "gate_y_p030", "gate_y_p070",
                              "gate_y_p085", "gate_y_p135", "gate_heldout", "gate_between", "gate_outside",
                              "long_traj_mid", "long_traj_right"});
  for (const auto& n : names) CHECK(is_named_scene(n));
  CHECK_FALSE(is_named_scene("gate_middle"));
}

TEST_CASE("named scenes carry the reference waypoints and a gate at the gate waypoint", "[scene_synth]") {
  const SynthScene mid = synthesize_scene("gate_mid");
  CHECK(mid.spec.name == "gate_mid");
  CHECK(mid.spec.start_W.isApprox(Vector3d(0, 0, 1.35)));
  REQUIRE(mid.spec.waypoints_W.size() == 2);
  CHECK(mid.spec.waypoints_W[0].isApprox(Vector3d(4.0, 0.0, 1.35)));
  CHECK(mid.spec.waypoints_W[1].isApprox(Vector3d(5.8, -0.1, 1.45)));
  CHECK(mid.spec.goal_W.isApprox(Vector3d(8.0, 0.0, 1.3)));
  REQUIRE(mid.spec.gate);
  CHECK(mid.spec.gate->center_W.isApprox(mid.spec.waypoints_W[1]));
  CHECK(mid.spec.gate->yaw == 0.0);
  CHECK(mid.spec.camera.width == 64);
  CHECK(mid.spec.camera.height == 36);

  const SynthScene lr = synthesize_scene("long_traj_right");
  REQUIRE(lr.spec.waypoints_W.size() == 4);
  CHECK(lr.spec.start_W.isApprox(Vector3d(0, 0, 1.25)));
  CHECK(lr.spec.waypoints_W[2].isApprox(Vector3d(9.7, 1.4, 0.7)));
  CHECK(lr.spec.goal_W.isApprox(lr.spec.waypoints_W.back()));
  REQUIRE(lr.spec.gate);
  CHECK(lr.spec.gate->center_W.isApprox(Vector3d(6.0, -1.2, 1.5)));
}

TEST_CASE("every route point is at least 0.5 m from every Gaussian's 3-sigma ellipsoid", "[scene_synth]") {
  for (const auto& name : named_scene_names()) {
    const SynthScene s = synthesize_scene(name);
    for (const Vector3d& p : s.spec.route_W()) {
      INFO(name << " point " << p.transpose());
      CHECK(min_clearance(s.cloud, p) >= 0.5);
      CHECK(s.spec.bounds_W.contains(p));
    }
  }
  // Also at a denser size (same layout, smaller Gaussians).
  SynthOptions dense;
  dense.target_gaussians = 100000;
  const SynthScene s = synthesize_scene("long_traj_right", dense);
  for (const Vector3d& p : s.spec.route_W()) CHECK(min_clearance(s.cloud, p) >= 0.5);
}

TEST_CASE("props keep clear of the straight route segments", "[scene_synth]") {
  // The canonical layouts (seed 1) and other seeds' layouts: the clearance is a property of the placement, not
  // of one lucky draw.
  for (int seed = 1; seed <= 20; ++seed)
  for (const auto& name : named_scene_names()) {
    SynthOptions o;
    o.seed = seed;
    const SynthScene s = synthesize_scene(name, o);
    const auto route = s.spec.route_W();
    const bool long_course = name.rfind("long_traj", 0) == 0;
    const double required = long_course ? 0.5 : 0.6;
    const Vector3d g = s.spec.gate->center_W;
    const double gate_reach = s.spec.gate->opening / 2 + s.spec.gate->frame_width + 0.05;
    double closest = 1e9;
    std::size_t props = 0, worst = 0;
    for (std::size_t i = 0; i < s.cloud.size(); ++i) {
      const Vector3d m = s.cloud.means[i].cast<double>();
      // Skip the room shell and the gate: props are what remains.
      if (m.z() < 0.01 || m.z() > 2.99 || m.x() < -1.99 || m.x() > 13.99 || std::fabs(m.y()) > 2.99) continue;
      if (std::fabs(m.x() - g.x()) < 0.3 && std::fabs(m.y() - g.y()) < gate_reach + 0.2) continue;
      ++props;
      double d = 1e9;
      for (std::size_t k = 0; k + 1 < route.size(); ++k) d = std::min(d, segment_distance(route[k], route[k + 1], m));
      const double c = d - 3.0 * double(s.cloud.scale(i).maxCoeff());
      if (c < closest) closest = c, worst = i;
    }
    INFO(name << " seed " << seed << ": " << props << " prop Gaussians, closest " << closest << " m at Gaussian " << worst << " (" << s.cloud.means[worst].transpose() << ")");
    CHECK(props > 1000);
    CHECK(closest >= required);
    // The long courses' obstacles are near the route on purpose: the route weaves past them.
    if (long_course) CHECK(closest < (seed == 1 ? 0.8 : 1.0));
  }
}

TEST_CASE("the gate opening is free and framed by orange bars", "[scene_synth]") {
  for (const auto& name : named_scene_names()) {
    const SynthScene s = synthesize_scene(name);
    const GateSpec& gate = *s.spec.gate;
    const Vector3d c = gate.center_W;
    INFO(name);
    CHECK(gate.opening >= 1.0);
    CHECK(gate.opening <= 1.2);
    CHECK(min_clearance(s.cloud, c) >= 0.5);
    int above = 0, below = 0, left = 0, right = 0;
    double min_to_axis = 1e9;
    for (std::size_t i = 0; i < s.cloud.size(); ++i) {
      const Vector3d d = s.cloud.means[i].cast<double>() - c;
      if (std::fabs(d.x()) > 1.0) continue;
      // Distance from the centre line (through the centre along the gate normal, +x) to the ellipsoid.
      const double radial = std::hypot(d.y(), d.z()) - 3.0 * double(s.cloud.scale(i).maxCoeff());
      min_to_axis = std::min(min_to_axis, radial);
      if (std::fabs(d.x()) > 0.1 || !is_gate_orange(s.cloud.base_color(i))) continue;
      const double half = gate.opening / 2;
      // Nothing orange inside the opening; bars on all four sides.
      CHECK_FALSE((std::fabs(d.y()) < half - 1e-6 && std::fabs(d.z()) < half - 1e-6));
      if (d.z() > half && std::fabs(d.y()) < half) ++above;
      if (d.z() < -half && d.z() > -half - gate.frame_width - 0.01 && std::fabs(d.y()) < half) ++below;
      if (d.y() > half && std::fabs(d.z()) < half) ++left;
      if (d.y() < -half && std::fabs(d.z()) < half) ++right;
    }
    CHECK(min_to_axis >= 0.3);
    CHECK(above > 50);
    CHECK(below > 50);
    CHECK(left > 50);
    CHECK(right > 50);
  }
}

TEST_CASE("the room is textured: varied floor, a distinct colour per wall", "[scene_synth]") {
  const SynthScene s = synthesize_scene("gate_mid");
  Eigen::Vector3d floor_sum = Vector3d::Zero(), floor_sq = Vector3d::Zero();
  std::size_t n_floor = 0;
  std::array<Vector3d, 4> wall_sum;
  std::array<std::size_t, 4> wall_n{};
  wall_sum.fill(Vector3d::Zero());
  for (std::size_t i = 0; i < s.cloud.size(); ++i) {
    const Vector3d m = s.cloud.means[i].cast<double>();
    const Vector3d col = s.cloud.base_color(i).cast<double>();
    if (m.z() < 0.001) {
      floor_sum += col;
      floor_sq += col.cwiseProduct(col);
      ++n_floor;
    }
    const int w = m.y() > 2.999 ? 0 : m.y() < -2.999 ? 1 : m.x() > 13.999 ? 2 : m.x() < -1.999 ? 3 : -1;
    if (w >= 0 && m.z() > 0.2 && m.z() < 2.8) {
      wall_sum[w] += col;
      ++wall_n[w];
    }
  }
  REQUIRE(n_floor > 5000);
  const Vector3d mean = floor_sum / double(n_floor);
  const Vector3d stddev = (floor_sq / double(n_floor) - mean.cwiseProduct(mean)).cwiseSqrt();
  CHECK(stddev.minCoeff() > 0.08);
  for (int a = 0; a < 4; ++a) {
    REQUIRE(wall_n[a] > 500);
    for (int b = a + 1; b < 4; ++b)
      CHECK((wall_sum[a] / double(wall_n[a]) - wall_sum[b] / double(wall_n[b])).norm() > 0.05);
  }
}

TEST_CASE("surfaces are flat discs with their thin axis along the surface normal", "[scene_synth]") {
  const SynthScene s = synthesize_scene("gate_left");
  REQUIRE(s.cloud.normals.size() == s.cloud.size());
  std::size_t checked = 0;
  for (std::size_t i = 0; i < s.cloud.size(); ++i) {
    const Vector3d m = s.cloud.means[i].cast<double>();
    Vector3d normal;
    if (m.z() < 0.001 || m.z() > 2.999)
      normal = Vector3d::UnitZ();
    else if (std::fabs(m.y()) > 2.999)
      normal = Vector3d::UnitY();
    else
      continue;
    const Vector3f sc = s.cloud.scale(i);
    const Vector3d thin_axis = s.cloud.rotation(i).toRotationMatrix().col(2).cast<double>();
    CHECK(sc.z() <= 0.0101f);
    CHECK(sc.z() < 0.5f * std::min(sc.x(), sc.y()));
    CHECK(std::fabs(thin_axis.dot(normal)) > 0.999);
    CHECK(std::fabs(s.cloud.normals[i].cast<double>().dot(normal)) > 0.999);  // written as nx ny nz
    CHECK(s.cloud.opacity(i) > 0.9f);
    ++checked;
  }
  CHECK(checked > 10000);
}

TEST_CASE("synthesis is deterministic from the seed", "[scene_synth]") {
  SynthOptions o;
  o.target_gaussians = 20000;
  const SynthScene a = synthesize_scene("long_traj_mid", o), b = synthesize_scene("long_traj_mid", o);
  CHECK(same_cloud(a.cloud, b.cloud));
  o.seed = 2;
  const SynthScene c = synthesize_scene("long_traj_mid", o);
  CHECK_FALSE(same_cloud(a.cloud, c.cloud));
  // Different named scenes have different distractors, even in the same room.
  const SynthScene l = synthesize_scene("gate_left", o), r = synthesize_scene("gate_right", o);
  CHECK_FALSE(same_cloud(l.cloud, r.cloud));
}

TEST_CASE("the size knob scales the number of Gaussians", "[scene_synth]") {
  for (int target : {10000, 40000, 100000}) {
    SynthOptions o;
    o.target_gaussians = target;
    const SynthScene s = synthesize_scene("gate_right", o);
    INFO("target " << target << " got " << s.cloud.size());
    CHECK(double(s.cloud.size()) >= 0.75 * target);
    CHECK(double(s.cloud.size()) <= 1.25 * target);
  }
  CHECK(double(synthesize_scene("gate_mid").cloud.size()) >= 0.75 * SynthOptions{}.target_gaussians);
  CHECK(synthesize_scene("gate_mid").cloud.size() >= 20000);  // default: tens of thousands
  SynthOptions bad;
  bad.target_gaussians = 10;
  CHECK_THROWS_AS(synthesize_scene("gate_mid", bad), Error);
  bad.target_gaussians = 100000000;
  CHECK_THROWS_AS(synthesize_scene("gate_mid", bad), Error);
}

TEST_CASE("SH degree 0 by default; higher degrees add small view-dependent terms", "[scene_synth]") {
  SynthOptions o;
  o.target_gaussians = 10000;
  const SynthScene s0 = synthesize_scene("gate_mid", o);
  CHECK(s0.cloud.sh_degree == 0);
  CHECK(s0.cloud.sh.size() == s0.cloud.size() * 3);
  for (int degree : {1, 3}) {
    o.sh_degree = degree;
    const SynthScene s = synthesize_scene("gate_mid", o);
    CHECK(s.cloud.sh_degree == degree);
    const int K = s.cloud.num_sh_coeffs();
    REQUIRE(s.cloud.sh.size() == s.cloud.size() * K * 3);
    double max_rest = 0;
    std::size_t nonzero = 0;
    for (std::size_t i = 0; i < s.cloud.size(); ++i)
      for (int k = 1; k < K; ++k)
        for (int c = 0; c < 3; ++c) {
          const double v = std::fabs(s.cloud.sh[(i * K + k) * 3 + c]);
          max_rest = std::max(max_rest, v);
          nonzero += v > 0;
        }
    CHECK(nonzero > s.cloud.size());
    CHECK(max_rest < 0.5);  // small: the base colour dominates (f_dc spans +-1.77)
    // Same geometry and base colours as degree 0.
    CHECK(s.cloud.size() == s0.cloud.size());
    CHECK(s.cloud.base_color(100).isApprox(s0.cloud.base_color(100)));
  }
  o.sh_degree = 4;
  CHECK_THROWS_AS(synthesize_scene("gate_mid", o), Error);
}

TEST_CASE("unknown scene names are an error that lists the named scenes", "[scene_synth]") {
  try {
    synthesize_scene("gate_centre");
    FAIL("no error");
  } catch (const Error& e) {
    const std::string msg = e.what();
    CHECK(msg.find("gate_centre") != std::string::npos);
    for (const auto& n : named_scene_names()) CHECK(msg.find(n) != std::string::npos);
  }
  TempDir dir("synth_unknown");
  CHECK_THROWS_WITH(resolve_scene("no_such_scene", dir.dir.string()), Catch::Contains("long_traj_mid"));
  CHECK(fs::is_empty(dir.dir));
}

TEST_CASE("write_scene writes a PLY and a YAML that load back to the same scene", "[scene_synth]") {
  TempDir dir("synth_write");
  SynthOptions o;
  o.target_gaussians = 10000;
  const SynthScene s = synthesize_scene("long_traj_mid", o);
  const std::string yaml = write_scene(s, dir.dir.string());
  CHECK(fs::path(yaml).filename() == "long_traj_mid.yaml");
  CHECK(fs::exists(dir.dir / "long_traj_mid.ply"));
  // No temporary files are left behind.
  std::size_t entries = 0;
  for (auto it = fs::directory_iterator(dir.dir); it != fs::directory_iterator(); ++it) ++entries;
  CHECK(entries == 2);

  const SceneSpec back = SceneSpec::load(yaml);
  CHECK(back.name == s.spec.name);
  CHECK(fs::equivalent(back.splat_path, dir.dir / "long_traj_mid.ply"));
  CHECK(back.bounds_W.min().isApprox(s.spec.bounds_W.min()));
  CHECK(back.bounds_W.max().isApprox(s.spec.bounds_W.max()));
  CHECK(back.start_W.isApprox(s.spec.start_W));
  CHECK(back.start_yaw == s.spec.start_yaw);
  REQUIRE(back.waypoints_W.size() == s.spec.waypoints_W.size());
  for (std::size_t i = 0; i < back.waypoints_W.size(); ++i) CHECK(back.waypoints_W[i].isApprox(s.spec.waypoints_W[i]));
  CHECK(back.goal_W.isApprox(s.spec.goal_W));
  REQUIRE(back.gate);
  CHECK(back.gate->center_W.isApprox(s.spec.gate->center_W));
  CHECK(back.gate->opening == Approx(s.spec.gate->opening));
  CHECK(back.gate->frame_width == Approx(s.spec.gate->frame_width));
  CHECK(back.camera.width == s.spec.camera.width);
  CHECK(back.camera.fx == Approx(s.spec.camera.fx));
  CHECK(back.seed == s.spec.seed);
  CHECK_FALSE(back.has_transform());
  // Numbers are written as a person would write them (the catalogue's 5.8, not 5.7999999999999998) and still
  // read back exactly.
  const std::string text = gradnav::read_text(yaml);
  INFO(text);
  CHECK(text.find("[5.8, -0.1, 1.6]") != std::string::npos);
  CHECK(gradnav::yaml_check::long_number(YAML::Load(text)) == "");
  for (std::size_t i = 0; i < back.waypoints_W.size(); ++i) CHECK(back.waypoints_W[i] == s.spec.waypoints_W[i]);
  CHECK(back.bounds_W.max() == s.spec.bounds_W.max());

  const GaussianCloud cloud = read_ply(back.splat_path);
  CHECK(same_cloud(cloud, s.cloud));
}

TEST_CASE("resolve_scene passes YAML paths through and synthesizes named scenes once", "[scene_synth]") {
  TempDir dir("synth_resolve");
  CHECK(resolve_scene("some/where/scene.yaml", dir.dir.string()) == "some/where/scene.yaml");
  CHECK(resolve_scene("other.yml", dir.dir.string()) == "other.yml");

  const std::string yaml = resolve_scene("gate_left", dir.dir.string());
  CHECK(fs::equivalent(yaml, dir.dir / "gate_left.yaml"));
  const SceneSpec spec = SceneSpec::load(yaml);
  CHECK(spec.name == "gate_left");
  CHECK(fs::exists(spec.splat_path));
  const auto written = fs::last_write_time(spec.splat_path);
  // A second call finds the cached files and does not rewrite them.
  CHECK(fs::equivalent(resolve_scene("gate_left", dir.dir.string()), yaml));
  CHECK(fs::last_write_time(spec.splat_path) == written);
  // An existing file is returned as-is whatever its extension.
  CHECK(resolve_scene(spec.splat_path, dir.dir.string()) == spec.splat_path);
}

// Not a test: regenerates the figures in docs/scenes/ (run `test_render "[.figures]"`). First-person views from
// each scene's start with the default camera mount, and top views of the Gaussians with the route drawn in.
TEST_CASE("scene figures for docs/scenes", "[.figures]") {
  const fs::path out = fs::path(GRADNAV_TEST_DATA_DIR) / ".." / ".." / "docs" / "scenes";
  fs::create_directories(out);
  for (const auto& name : named_scene_names()) {
    const SynthScene s = synthesize_scene(name);
    const SplatRenderer renderer(s.cloud);
    const Eigen::Isometry3d T_WC =
        pose_T_WB(s.spec.start_W, quat_from_rpy(0, 0, s.spec.start_yaw)) * default_camera_mount_T_BC();
    for (int width : {64, 256}) {
      const PinholeCamera cam = PinholeCamera::paper_drone(width, width * 9 / 16);
      const ImageBatch b = renderer.render(cam, {T_WC});
      cv::Mat img = rgb_to_mat(b.rgb_of(0), b.width, b.height);
      if (width == 64) cv::resize(img, img, cv::Size(256, 144), 0, 0, cv::INTER_NEAREST);
      write_image((out / (name + "_" + std::to_string(b.width) + "x" + std::to_string(b.height) + ".png")).string(),
                  img);
    }
    // Top view: everything below the ceiling, seen from 30 m above (image right = +x, image up = +y).
    GaussianCloud below;
    below.sh_degree = s.cloud.sh_degree;
    for (std::size_t i = 0; i < s.cloud.size(); ++i)
      if (s.cloud.means[i].z() < 2.9f)
        below.add(s.cloud.means[i], s.cloud.scale(i), s.cloud.rotation(i), s.cloud.opacity(i), s.cloud.base_color(i));
    const PinholeCamera top = PinholeCamera::from_fov(800, 300, 2 * std::atan(8.5 / 30) * 180 / M_PI,
                                                      2 * std::atan(3.1875 / 30) * 180 / M_PI);
    Eigen::Isometry3d T_WT = Eigen::Isometry3d::Identity();
    T_WT.linear().col(0) = Vector3d::UnitX();
    T_WT.linear().col(1) = -Vector3d::UnitY();
    T_WT.linear().col(2) = -Vector3d::UnitZ();
    T_WT.translation() = Vector3d(6, 0, 30);
    const ImageBatch tb = SplatRenderer(below).render(top, {T_WT});
    cv::Mat img = rgb_to_mat(tb.rgb_of(0), tb.width, tb.height);
    auto px = [&](const Vector3d& p_W) {
      const Vector3d p_C = T_WT.inverse() * p_W;
      return cv::Point(int(top.fx * p_C.x() / p_C.z() + top.cx), int(top.fy * p_C.y() / p_C.z() + top.cy));
    };
    const auto route = s.spec.route_W();
    for (std::size_t k = 0; k + 1 < route.size(); ++k)
      cv::line(img, px(route[k]), px(route[k + 1]), cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
    for (const auto& p : route) cv::circle(img, px(p), 5, cv::Scalar(0, 0, 0), -1, cv::LINE_AA);
    cv::circle(img, px(s.spec.start_W), 6, cv::Scalar(0, 200, 0), -1, cv::LINE_AA);
    write_image((out / (name + "_top.png")).string(), img);
  }
}

TEST_CASE("concurrent resolve_scene calls all see complete files", "[scene_synth]") {
  TempDir dir("synth_concurrent");
  std::vector<std::string> results(4);
  std::vector<std::size_t> counts(4, 0);
  std::vector<std::string> errors(4);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      try {
        results[t] = resolve_scene("gate_right", dir.dir.string());
        counts[t] = read_ply(SceneSpec::load(results[t]).splat_path).size();
      } catch (const std::exception& e) {
        errors[t] = e.what();
      }
    });
  for (auto& th : threads) th.join();
  const std::size_t expected = synthesize_scene("gate_right").cloud.size();
  for (int t = 0; t < 4; ++t) {
    INFO("thread " << t << ": " << errors[t]);
    CHECK(errors[t].empty());
    CHECK(counts[t] == expected);
  }
  std::size_t entries = 0;
  for (auto it = fs::directory_iterator(dir.dir); it != fs::directory_iterator(); ++it) ++entries;
  CHECK(entries == 2);  // the PLY and the YAML, no leftovers
}

TEST_CASE("surfaces have no holes seen from 1 m or more inside the room", "[scene_synth]") {
  const SynthScene s = synthesize_scene("long_traj_mid");
  const SplatRenderer renderer(s.cloud);
  // Body poses (position, roll/pitch/yaw) looking at each wall, the floor and the ceiling from 1-3 m.
  const std::vector<std::pair<Vector3d, Vector3d>> poses = {
      {{13.0, 0.5, 1.5}, {0, 0, 0}},            // far wall (+x) at 1 m
      {{-1.0, -1.0, 1.5}, {0, 0, M_PI}},        // back wall (-x) at 1 m
      {{3.0, 2.0, 1.2}, {0, 0, M_PI / 2}},      // left wall (+y) at 1 m
      {{9.0, -1.0, 2.0}, {0, 0.3, -M_PI / 2}},  // right wall (-y) at 2 m, tilted down
      {{2.0, 0.0, 1.0}, {0, 1.4, 0.5}},         // floor from 1 m
      {{8.0, 1.0, 1.5}, {0, -1.3, 2.0}},        // ceiling from 1.5 m
      {{12.5, -2.0, 2.0}, {0, 0.4, -2.4}},      // a corner
  };
  std::vector<Eigen::Isometry3d> T_WC;
  for (const auto& [p, rpy] : poses)
    T_WC.push_back(pose_T_WB(p, quat_from_rpy(rpy.x(), rpy.y(), rpy.z())) * default_camera_mount_T_BC());
  for (int width : {64, 256}) {
    const ImageBatch b = renderer.render(PinholeCamera::paper_drone(width, width * 9 / 16), T_WC);
    for (int i = 0; i < b.num_images; ++i) {
      const float* a = b.alpha_of(i);
      INFO("view " << i << " at " << width << " px");
      CHECK(*std::min_element(a, a + b.pixels()) > 0.95f);
    }
  }
}
