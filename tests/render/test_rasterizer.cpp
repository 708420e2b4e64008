// The rasterizer against a brute-force oracle and against closed forms.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include <catch2/catch.hpp>

#include "core/conventions.h"
#include "render/rasterizer.h"

using namespace gradnav;

namespace {

// A camera at the origin looking along +x_W (OpenCV axes: x_C = -y_W, y_C = -z_W, z_C = +x_W).
Eigen::Isometry3d camera_looking_along_x(const Eigen::Vector3d& p_W = Eigen::Vector3d::Zero()) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  T.translation() = p_W;
  return T;
}

// Every Gaussian at every pixel, one global depth sort, no tiles, no culling beyond the near plane: the
// definition of the 3DGS forward pass, in double precision.
ImageBatch brute_force(const GaussianCloud& cloud, const PinholeCamera& cam, const Eigen::Isometry3d& T_WC,
                       const Eigen::Vector3f& bg = Eigen::Vector3f::Zero()) {
  const Eigen::Matrix3d R = T_WC.linear().transpose();
  const Eigen::Vector3d t = -(R * T_WC.translation());
  struct G {
    double depth, u, v, ca, cb, cc, op;
    Eigen::Vector3d col;
  };
  std::vector<G> gs;
  const double lim_x = 1.3 * (0.5 * cam.width / cam.fx + std::abs(cam.cx - 0.5 * cam.width) / cam.fx);
  const double lim_y = 1.3 * (0.5 * cam.height / cam.fy + std::abs(cam.cy - 0.5 * cam.height) / cam.fy);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d pW = cloud.means[i].cast<double>();
    const Eigen::Vector3d p = R * pW + t;
    if (p.z() < 0.05) continue;
    const Eigen::Matrix3d Rg = cloud.rotation(i).cast<double>().toRotationMatrix();
    const Eigen::Matrix3d M = Rg * cloud.scale(i).cast<double>().asDiagonal();
    const Eigen::Matrix3d S = M * M.transpose();
    const double xz = std::clamp(p.x() / p.z(), -lim_x, lim_x), yz = std::clamp(p.y() / p.z(), -lim_y, lim_y);
    Eigen::Matrix<double, 2, 3> J;
    J << cam.fx / p.z(), 0, -cam.fx * xz / p.z(), 0, cam.fy / p.z(), -cam.fy * yz / p.z();
    Eigen::Matrix2d C = J * R * S * R.transpose() * J.transpose();
    C(0, 0) += 0.3;
    C(1, 1) += 0.3;
    const Eigen::Matrix2d Ci = C.inverse();
    const Eigen::Vector3f dir = (cloud.means[i] - T_WC.translation().cast<float>()).normalized();
    gs.push_back({p.z(), cam.fx * p.x() / p.z() + cam.cx, cam.fy * p.y() / p.z() + cam.cy, Ci(0, 0), Ci(0, 1),
                  Ci(1, 1), double(cloud.opacity(i)), eval_sh_color(cloud.sh_degree, cloud.sh_of(i), dir).cast<double>()});
  }
  std::stable_sort(gs.begin(), gs.end(), [](const G& a, const G& b) { return a.depth < b.depth; });
  ImageBatch out;
  out.num_images = 1;
  out.width = cam.width;
  out.height = cam.height;
  out.rgb.resize(out.pixels() * 3);
  out.depth.resize(out.pixels());
  out.alpha.resize(out.pixels());
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      double T = 1.0, D = 0.0;
      Eigen::Vector3d C = Eigen::Vector3d::Zero();
      for (const G& g : gs) {
        const double dx = x + 0.5 - g.u, dy = y + 0.5 - g.v;
        const double power = -0.5 * (g.ca * dx * dx + g.cc * dy * dy) - g.cb * dx * dy;
        if (power > 0) continue;
        const double a = std::min(0.99, g.op * std::exp(power));
        if (a < 1.0 / 255.0) continue;
        if (T * (1 - a) < 1e-4) break;
        C += g.col * a * T;
        D += g.depth * a * T;
        T *= 1 - a;
      }
      const std::size_t p = std::size_t(y) * cam.width + x;
      for (int c = 0; c < 3; ++c) out.rgb[3 * p + c] = float(C[c] + T * bg[c]);
      out.alpha[p] = float(1 - T);
      out.depth[p] = T < 1 ? float(D / (1 - T)) : 0.0f;
    }
  return out;
}

GaussianCloud random_cloud(int n, int sh_degree, unsigned seed, float max_opacity = 0.99f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> U(0.0f, 1.0f);
  GaussianCloud c;
  c.sh_degree = sh_degree;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3f mean(1.0f + 5.0f * U(rng), -2.0f + 4.0f * U(rng), -1.2f + 2.4f * U(rng));
    const Eigen::Vector3f scale(0.02f + 0.3f * U(rng), 0.02f + 0.3f * U(rng), 0.005f + 0.1f * U(rng));
    const Eigen::Quaternionf q = Eigen::Quaternionf(U(rng) - 0.5f, U(rng) - 0.5f, U(rng) - 0.5f, U(rng) - 0.5f).normalized();
    c.add(mean, scale, q, 0.05f + (max_opacity - 0.05f) * U(rng), Eigen::Vector3f(U(rng), U(rng), U(rng)));
    for (int k = 1; k < c.num_sh_coeffs(); ++k)
      for (int ch = 0; ch < 3; ++ch) c.sh[(i * c.num_sh_coeffs() + k) * 3 + ch] = 0.4f * (U(rng) - 0.5f);
  }
  return c;
}

float max_abs_diff(const std::vector<float>& a, const std::vector<float>& b) {
  REQUIRE(a.size() == b.size());
  float m = 0.0f;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}


// A square camera of `size` pixels, focal length `f`, principal point at the image centre (odd size: pixel
// size / 2 is centred on the optical axis).
PinholeCamera square_camera(int size, double f) {
  PinholeCamera c;
  c.width = c.height = size;
  c.fx = c.fy = f;
  c.cx = c.cy = size / 2.0;
  return c;
}
}  // namespace

TEST_CASE("rasterizer matches the brute-force oracle on random scenes", "[rasterizer]") {
  // Image sizes that fill the blocks' columns exactly, leave a partial last block row (odd height) and a
  // partial last block column, and one smaller than a block.
  const auto [width, height] = GENERATE(std::pair{80, 45}, std::pair{61, 37}, std::pair{3, 1});
  const PinholeCamera cam = PinholeCamera::paper_drone(width, height);
  INFO("image " << width << "x" << height);
  for (int degree = 0; degree <= 3; ++degree) {
    const GaussianCloud cloud = random_cloud(400, degree, 7u + degree);
    const SplatRenderer renderer(cloud);
    const Eigen::Isometry3d T_WC = camera_looking_along_x(Eigen::Vector3d(0, 0.1, -0.05));
    RenderOptions opt;
    opt.background = Eigen::Vector3f(0.2f, 0.3f, 0.4f);
    const ImageBatch tiled = renderer.render(cam, {T_WC}, opt);
    const ImageBatch oracle = brute_force(cloud, cam, T_WC, opt.background);
    INFO("SH degree " << degree);
    CHECK(max_abs_diff(tiled.rgb, oracle.rgb) < 2e-3f);
    CHECK(max_abs_diff(tiled.alpha, oracle.alpha) < 2e-3f);
    // Depth is a ratio; compare where the pixel is covered.
    float dmax = 0.0f;
    for (std::size_t p = 0; p < oracle.depth.size(); ++p)
      if (oracle.alpha[p] > 0.05f) dmax = std::max(dmax, std::abs(tiled.depth[p] - oracle.depth[p]));
    CHECK(dmax < 5e-3f);
    // The scene is not trivially empty.
    if (width > 8) CHECK(*std::max_element(oracle.alpha.begin(), oracle.alpha.end()) > 0.9f);
  }
}

TEST_CASE("a scene of several batches of splats matches the oracle, where pixels stop early and where they do not",
          "[rasterizer]") {
  // The renderer bins and composites 2,048 splats at a time, front to back, and gathers no more once every pixel
  // has stopped: over 6,000 faint Gaussians in view are more than three batches, and some pixels reach the 1e-4
  // stop while others still take splats from the last batch.
  const PinholeCamera cam = PinholeCamera::paper_drone(48, 27);
  const GaussianCloud cloud = random_cloud(8000, 0, 21u, 0.25f);
  const SplatRenderer renderer(cloud);
  const Eigen::Isometry3d T_WC = camera_looking_along_x(Eigen::Vector3d(-0.5, 0.0, 0.0));
  RenderReport report;
  RenderOptions opt;
  opt.report = &report;
  const ImageBatch tiled = renderer.render(cam, {T_WC}, opt);
  const ImageBatch oracle = brute_force(cloud, cam, T_WC);
  REQUIRE(report.in_view > 3 * 2048);
  CHECK(max_abs_diff(tiled.rgb, oracle.rgb) < 2e-3f);
  CHECK(max_abs_diff(tiled.alpha, oracle.alpha) < 2e-3f);
  float dmax = 0.0f;
  for (std::size_t p = 0; p < oracle.depth.size(); ++p) dmax = std::max(dmax, std::abs(tiled.depth[p] - oracle.depth[p]));
  CHECK(dmax < 5e-3f);
  const auto stopped = std::count_if(oracle.alpha.begin(), oracle.alpha.end(), [](float a) { return a > 1.0f - 2e-4f; });
  INFO(stopped << " of " << oracle.alpha.size() << " pixels stopped");
  CHECK(stopped > 0);
  CHECK(stopped < long(oracle.alpha.size()));
}

TEST_CASE("a Gaussian just outside the image still reaches the edge pixels through the 0.3 px dilation",
          "[rasterizer]") {
  // A point-like Gaussian (1e-4 m) 3 m ahead whose centre projects 1 px beyond an image edge: its 3D ellipsoid
  // is outside the frustum, but the dilation gives it a support of 1.8 px, so the oracle draws it in the edge
  // pixels (alpha 0.9 exp(-1.5^2 / 0.6) = 0.021 at the nearest pixel centre). Frustum culling must keep it.
  const PinholeCamera cam = square_camera(33, 30.0);  // cx = cy = 16.5: pixel row/column 16 is centred
  const double z = 3.0, off = (16.5 + 1.0) * z / 30.0;  // 1 px beyond the edge, in metres at depth z
  // Camera axes in W: x_C = -y_W, y_C = -z_W, z_C = +x_W.
  const std::vector<std::pair<Eigen::Vector3f, std::size_t>> cases = {
      {Eigen::Vector3f(z, off, 0), 16 * 33 + 0},     // left of column 0
      {Eigen::Vector3f(z, -off, 0), 16 * 33 + 32},   // right of column 32
      {Eigen::Vector3f(z, 0, off), 0 * 33 + 16},     // above row 0
      {Eigen::Vector3f(z, 0, -off), 32 * 33 + 16}};  // below row 32
  for (const auto& [p_W, edge_pixel] : cases) {
    GaussianCloud cloud;
    cloud.add(p_W, Eigen::Vector3f::Constant(1e-4f), Eigen::Quaternionf::Identity(), 0.9f,
              Eigen::Vector3f(1.0f, 1.0f, 1.0f));
    const ImageBatch img = SplatRenderer(cloud).render(cam, {camera_looking_along_x()});
    const ImageBatch oracle = brute_force(cloud, cam, camera_looking_along_x());
    INFO("Gaussian at " << p_W.transpose());
    CHECK(oracle.alpha[edge_pixel] == Approx(0.9 * std::exp(-1.5 * 1.5 / 0.6)).epsilon(1e-3));
    CHECK(img.alpha[edge_pixel] == Approx(oracle.alpha[edge_pixel]).epsilon(1e-4));
    CHECK(max_abs_diff(img.alpha, oracle.alpha) < 1e-5f);
  }
}

TEST_CASE("one isotropic Gaussian on the optical axis: centre colour, depth and falloff", "[rasterizer]") {
  GaussianCloud cloud;
  const float sigma = 0.1f, opacity = 0.8f, dist = 3.0f;
  cloud.add(Eigen::Vector3f(dist, 0, 0), Eigen::Vector3f::Constant(sigma), Eigen::Quaternionf::Identity(), opacity,
            Eigen::Vector3f(0.9f, 0.4f, 0.1f));
  // Odd size, principal point at the centre: pixel (32, 32) is centred on the axis.
  const PinholeCamera cam = square_camera(65, 60.0);
  const SplatRenderer renderer(cloud);
  const ImageBatch img = renderer.render(cam, {camera_looking_along_x()});
  const std::size_t centre = 32 * 65 + 32;
  CHECK(img.alpha[centre] == Approx(opacity).epsilon(1e-5));
  CHECK(img.rgb[3 * centre + 0] == Approx(0.9f * opacity).epsilon(1e-4));
  CHECK(img.rgb[3 * centre + 1] == Approx(0.4f * opacity).epsilon(1e-4));
  CHECK(img.depth[centre] == Approx(dist).epsilon(1e-5));
  // EWA: the image-space variance is (f sigma / z)^2 + 0.3 pixels^2, so k pixels off-centre alpha falls by
  // exp(-k^2 / (2 var)).
  const double var = std::pow(60.0 * sigma / dist, 2) + 0.3;
  for (int k : {1, 2, 3}) {
    CHECK(img.alpha[32 * 65 + 32 + k] == Approx(opacity * std::exp(-k * k / (2 * var))).epsilon(1e-4));
    CHECK(img.alpha[(32 + k) * 65 + 32] == Approx(opacity * std::exp(-k * k / (2 * var))).epsilon(1e-4));
  }
  // Far from the splat nothing is drawn and depth is 0 (no coverage).
  CHECK(img.alpha[0] == 0.0f);
  CHECK(img.depth[0] == 0.0f);
}

TEST_CASE("two overlapping Gaussians composite front to back", "[rasterizer]") {
  GaussianCloud cloud;
  // Listed back first: the order in the file must not matter, only depth.
  cloud.add(Eigen::Vector3f(4, 0, 0), Eigen::Vector3f::Constant(0.5f), Eigen::Quaternionf::Identity(), 0.9f,
            Eigen::Vector3f(0, 0, 1));
  cloud.add(Eigen::Vector3f(2, 0, 0), Eigen::Vector3f::Constant(0.25f), Eigen::Quaternionf::Identity(), 0.6f,
            Eigen::Vector3f(1, 0, 0));
  const PinholeCamera cam = square_camera(33, 30.0);
  const SplatRenderer renderer(cloud);
  const ImageBatch img = renderer.render(cam, {camera_looking_along_x()});
  const std::size_t c = 16 * 33 + 16;
  const double a_front = 0.6, a_back = 0.9;
  CHECK(img.rgb[3 * c + 0] == Approx(a_front).epsilon(1e-4));               // red, weight alpha_front
  CHECK(img.rgb[3 * c + 2] == Approx((1 - a_front) * a_back).epsilon(1e-4)); // blue, weight T * alpha_back
  const double acc = a_front + (1 - a_front) * a_back;
  CHECK(img.alpha[c] == Approx(acc).epsilon(1e-4));
  CHECK(img.depth[c] == Approx((a_front * 2 + (1 - a_front) * a_back * 4) / acc).epsilon(1e-4));
}

TEST_CASE("SH degree 1 colour changes with the viewing direction", "[rasterizer]") {
  // A Gaussian whose red channel has a +x-facing degree-1 lobe: basis Y_1,1 = -C1 x, so coefficient -c makes red
  // brighter when viewed along +x (dir = +x from camera to Gaussian) and darker when viewed along -x.
  GaussianCloud cloud;
  cloud.sh_degree = 1;
  cloud.add(Eigen::Vector3f(0, 0, 0), Eigen::Vector3f::Constant(0.2f), Eigen::Quaternionf::Identity(), 0.99f,
            Eigen::Vector3f(0.5f, 0.5f, 0.5f));
  cloud.sh[3 * 3 + 0] = -0.5f;  // coefficient k = 3 (Y_1,1), red
  const float expected_plus = 0.5f + 0.4886025f * 0.5f, expected_minus = 0.5f - 0.4886025f * 0.5f;
  CHECK(eval_sh_color(1, cloud.sh_of(0), Eigen::Vector3f::UnitX()).x() == Approx(expected_plus));
  CHECK(eval_sh_color(1, cloud.sh_of(0), -Eigen::Vector3f::UnitX()).x() == Approx(expected_minus));

  const PinholeCamera cam = square_camera(17, 20.0);
  const SplatRenderer renderer(cloud);
  Eigen::Isometry3d from_minus_x = camera_looking_along_x(Eigen::Vector3d(-3, 0, 0));  // looks along +x
  Eigen::Isometry3d from_plus_x = from_minus_x;
  from_plus_x.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix() * from_minus_x.linear();
  from_plus_x.translation() = Eigen::Vector3d(3, 0, 0);  // looks along -x
  const ImageBatch img = renderer.render(cam, {from_minus_x, from_plus_x});
  const std::size_t c = 8 * 17 + 8;
  const float a = img.alpha_of(0)[c];
  CHECK(img.rgb_of(0)[3 * c] == Approx(expected_plus * a).epsilon(1e-4));
  CHECK(img.rgb_of(1)[3 * c] == Approx(expected_minus * a).epsilon(1e-4));
  CHECK(img.rgb_of(0)[3 * c + 1] == Approx(img.rgb_of(1)[3 * c + 1]));  // green has no lobe
}

TEST_CASE("batched rendering is bit-identical for any thread count and equals single renders", "[rasterizer]") {
  const GaussianCloud cloud = random_cloud(3000, 2, 11u);
  const SplatRenderer renderer(cloud);
  std::vector<Eigen::Isometry3d> poses;
  for (int i = 0; i < 12; ++i) {
    Eigen::Isometry3d T = camera_looking_along_x(Eigen::Vector3d(0.1 * i, 0.05 * i, 0));
    T.linear() = Eigen::AngleAxisd(0.05 * i, Eigen::Vector3d::UnitZ()).toRotationMatrix() * T.linear();
    poses.push_back(T);
  }
  const PinholeCamera cam = PinholeCamera::paper_drone(64, 36);
  RenderOptions one, many;
  one.num_threads = 1;
  many.num_threads = 4;
  const ImageBatch a = renderer.render(cam, poses, one), b = renderer.render(cam, poses, many);
  CHECK(a.rgb == b.rgb);
  CHECK(a.depth == b.depth);
  CHECK(a.alpha == b.alpha);
  const ImageBatch single = renderer.render(cam, {poses[5]}, one);
  CHECK(std::equal(single.rgb.begin(), single.rgb.end(), a.rgb_of(5)));
}

TEST_CASE("empty scenes and Gaussians behind the camera render the background", "[rasterizer]") {
  GaussianCloud cloud;
  cloud.add(Eigen::Vector3f(-2, 0, 0), Eigen::Vector3f::Constant(0.3f), Eigen::Quaternionf::Identity(), 0.9f,
            Eigen::Vector3f(1, 1, 1));
  RenderOptions opt;
  opt.background = Eigen::Vector3f(0.1f, 0.2f, 0.3f);
  const PinholeCamera cam = PinholeCamera::paper_drone(32, 18);
  for (const GaussianCloud& c : {GaussianCloud{}, cloud}) {
    const ImageBatch img = SplatRenderer(c).render(cam, {camera_looking_along_x()}, opt);
    CHECK(*std::max_element(img.alpha.begin(), img.alpha.end()) == 0.0f);
    CHECK(img.rgb[0] == Approx(0.1f));
    CHECK(img.rgb[2] == Approx(0.3f));
  }
}
