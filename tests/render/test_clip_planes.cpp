// The renderer's near and far planes: what they cut is counted (RenderReport) and said once per splat and planes on
// stderr, so a scene in the wrong units never renders black in silence; a scene's far plane follows its size.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "render/rasterizer.h"
#include "render/scene.h"
#include "tests/temp_dir.h"

using namespace gradnav;

namespace {

Eigen::Isometry3d looking_along_x() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return T;
}

// Runs f with stderr sent to a file; returns what it wrote.
template <class F>
std::string stderr_of(const test::TempDir& tmp, F&& f) {
  const std::string path = tmp.path("stderr.txt");
  std::fflush(stderr);
  const int saved = ::dup(2);
  std::FILE* file = std::fopen(path.c_str(), "w");
  ::dup2(::fileno(file), 2);
  f();
  std::fflush(stderr);
  ::dup2(saved, 2);
  ::close(saved);
  std::fclose(file);
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int count_of(const std::string& text, const std::string& what) {
  int n = 0;
  for (std::size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

}  // namespace

TEST_CASE("Gaussians cut by the far or near plane are counted and warned about once", "[clip_planes]") {
  test::TempDir tmp("clip_planes");
  GaussianCloud c;
  c.add({150, 0, 0}, {5, 5, 5}, Eigen::Quaternionf::Identity(), 0.9f, {1, 1, 1});      // 150 m ahead
  c.add({0.02f, 0, 0}, {0.01f, 0.01f, 0.01f}, Eigen::Quaternionf::Identity(), 0.9f, {1, 1, 1});  // 2 cm ahead
  c.add({-5, 0, 0}, {0.5f, 0.5f, 0.5f}, Eigen::Quaternionf::Identity(), 0.9f, {1, 1, 1});   // behind: not "lost"
  const SplatRenderer renderer(c);
  const PinholeCamera cam = PinholeCamera::paper_drone(32, 18);
  RenderReport report;
  RenderOptions o;  // far plane 100 m
  o.report = &report;
  ImageBatch img;
  const std::string err = stderr_of(tmp, [&] {
    renderer.render(cam, {looking_along_x(), looking_along_x()}, &img, o);
    renderer.render(cam, {looking_along_x()}, &img, o);
  });
  CHECK(report.lost_far == 1);
  CHECK(report.lost_near == 1);
  CHECK(*std::max_element(img.alpha.begin(), img.alpha.end()) == 0.0f);  // black, but not silently:
  CHECK(count_of(err, "warning: render:") == 1);
  CHECK(count_of(err, "\n") == 1);
  CHECK(err.find("beyond the far plane (100 m)") != std::string::npos);
  o.far_plane = 200.0f;
  renderer.render(cam, {looking_along_x()}, &img, o);
  CHECK(report.lost_far == 0);
  CHECK(*std::max_element(img.alpha.begin(), img.alpha.end()) > 0.5f);
  // Another renderer of the same splat with the same planes (a training's next validation env) says nothing new;
  // one of another splat does.
  o.far_plane = 100.0f;
  const std::string again = stderr_of(tmp, [&] { SplatRenderer(c).render(cam, {looking_along_x()}, &img, o); });
  CHECK(report.lost_far == 1);
  CHECK(again.empty());
  GaussianCloud other = c;
  other.add({160, 1, 0}, {5, 5, 5}, Eigen::Quaternionf::Identity(), 0.9f, {1, 1, 1});
  const std::string fresh = stderr_of(tmp, [&] { SplatRenderer(other).render(cam, {looking_along_x()}, &img, o); });
  CHECK(count_of(fresh, "warning: render:") == 1);
}

TEST_CASE("a few Gaussians nearer than the near plane are counted but not warned about", "[clip_planes]") {
  // A camera beside a wall of 200 Gaussians, one of them 2 cm from the lens: 1 of 201 in view (0.5 %) is cut.
  test::TempDir tmp("clip_planes_wall");
  GaussianCloud c;
  for (int i = 0; i < 200; ++i)
    c.add({3.0f, -1.0f + 0.01f * i, 0.0f}, {0.02f, 0.02f, 0.02f}, Eigen::Quaternionf::Identity(), 0.9f, {1, 1, 1});
  c.add({0.02f, 0, 0}, {0.01f, 0.01f, 0.01f}, Eigen::Quaternionf::Identity(), 0.9f, {1, 1, 1});
  const SplatRenderer renderer(c);
  RenderReport report;
  RenderOptions o;
  o.report = &report;
  const std::string err =
      stderr_of(tmp, [&] { renderer.render(PinholeCamera::paper_drone(32, 18), {looking_along_x()}, o); });
  CHECK(report.lost_near == 1);
  CHECK(report.lost_far == 0);
  CHECK(report.in_view == 201);
  CHECK(err.empty());
}

TEST_CASE("a scene's far plane is twice its bounds' diagonal unless the YAML sets far_plane", "[clip_planes]") {
  SceneSpec s;
  s.bounds_W = Eigen::AlignedBox3d(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(12, 4, 3));
  CHECK(s.render_far_plane() == Approx(2.0 * 13.0));
  test::TempDir tmp("clip_planes_yaml");
  std::ofstream(tmp.path("s.yaml")) << "splat: s.ply\nbounds: {min: [0, 0, 0], max: [1, 1, 1]}\nstart: [0.5, 0.5, 0.5]\n"
                                       "goal: [0.6, 0.5, 0.5]\nfar_plane: 250\n";
  CHECK(SceneSpec::load(tmp.path("s.yaml")).render_far_plane() == 250.0);
}
