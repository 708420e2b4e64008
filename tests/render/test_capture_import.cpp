// Importing a capture in its own frame and units (render/capture_import.h): a synthesized room written as a
// COLMAP-style capture (render/capture_synth.h: y down, 87.3 units per metre, far floaters) must come back as the
// room in W, up to where the import puts its origin.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "core/error.h"
#include "render/capture_import.h"
#include "render/capture_synth.h"
#include "render/rasterizer.h"
#include "render/scene_synth.h"

using Catch::Matchers::Contains;
using namespace gradnav;

namespace {

const SynthScene& room() {
  static const SynthScene s = [] {
    SynthOptions o;
    o.target_gaussians = 6000;
    o.sh_degree = 3;
    return synthesize_scene("long_traj_mid", o);
  }();
  return s;
}

const GaussianCloud& capture() {
  static const GaussianCloud c = make_capture_like(room().cloud);
  return c;
}

}  // namespace

TEST_CASE("a COLMAP-style capture with its scale given comes back as the room, shifted", "[capture_import]") {
  CaptureImportOptions o;
  o.up_F = -Eigen::Vector3d::UnitY();
  o.scale = 1.0 / CaptureStyle{}.units_per_metre;
  const CaptureFrame f = analyze_capture(capture(), o);
  CHECK(f.scale == Approx(1.0 / 87.3));
  // The rotation undoes the capture's exactly: R_WF R_FW = I.
  CHECK((f.q_WF.toRotationMatrix() * colmap_from_world()).isIdentity(1e-12));
  // So W' = W + constant: the room's own points map to themselves plus one offset.
  const Eigen::Vector3d offset = f.to_W(capture().means[0].cast<double>()) - room().cloud.means[0].cast<double>();
  for (std::size_t i = 0; i < room().cloud.size(); i += 97) {
    const Eigen::Vector3d p_W = f.to_W(capture().means[i].cast<double>());
    CHECK((p_W - room().cloud.means[i].cast<double>() - offset).norm() < 1e-3);
  }
  // The floaters (20-200 m away) are left out: the dense region is the room, floor at z = 0.
  CHECK(f.num_outside >= std::size_t(0.02 * double(room().cloud.size())));
  CHECK(f.dense_W.min().z() == Approx(0.0).margin(1e-9));
  CHECK(f.dense_W.sizes().x() == Approx(16.0).margin(0.5));  // room x in [-2, 14]
  CHECK(f.dense_W.sizes().y() == Approx(6.0).margin(0.5));   // y in [-3, 3]
  CHECK(f.dense_W.sizes().z() == Approx(3.0).margin(0.3));   // z in [0, 3]
  CHECK(f.dense_W.contains(f.bounds_W.min()));
  CHECK(f.dense_W.contains(f.bounds_W.max()));
  CHECK(f.to_F(f.to_W(Eigen::Vector3d(1, 2, 3))).isApprox(Eigen::Vector3d(1, 2, 3)));
}

TEST_CASE("without --up the thin axis is up (y: COLMAP's -y); --height-m sets the scale", "[capture_import]") {
  CaptureImportOptions o;
  o.height_m = 3.0;
  const CaptureFrame f = analyze_capture(capture(), o);
  CHECK(f.up_guessed);
  CHECK(f.up_F.isApprox(-Eigen::Vector3d::UnitY()));
  CHECK(f.scale * CaptureStyle{}.units_per_metre == Approx(1.0).margin(0.1));
  CHECK(f.dense_W.sizes().z() == Approx(3.0).margin(1e-6));
  bool says_guessed = false;
  for (const auto& n : f.notes) says_guessed |= n.find("guessed") != std::string::npos;
  CHECK(says_guessed);
}

TEST_CASE("a capture turned about its up axis is turned back, so the bounds hug the room", "[capture_import]") {
  // The room turned 30 degrees about the vertical before it is written as a capture.
  GaussianCloud turned = room().cloud;
  turned.transform(1.0, Eigen::AngleAxisd(30.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
                   Eigen::Vector3d::Zero());
  const GaussianCloud cap = make_capture_like(turned);
  CaptureImportOptions o;
  o.up_F = -Eigen::Vector3d::UnitY();
  o.scale = 1.0 / CaptureStyle{}.units_per_metre;
  const CaptureFrame f = analyze_capture(cap, o);
  // W' = R_z(yaw) W up to a shift, with yaw 0 or 180 degrees within the 1 degree search step: the room's x along x.
  const Eigen::Matrix3d R = f.q_WF.toRotationMatrix() * colmap_from_world() *
                            Eigen::AngleAxisd(30.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  CHECK(std::abs(R(0, 0)) > std::cos(1.0 * M_PI / 180.0));
  CHECK(R.col(2).isApprox(Eigen::Vector3d::UnitZ(), 1e-9));
  CHECK(f.dense_W.sizes().x() == Approx(16.0).margin(0.5));
  CHECK(f.dense_W.sizes().y() == Approx(6.0).margin(0.5));
  bool says_turned = false;
  for (const auto& n : f.notes) says_turned |= n.find("turned 150 deg") != std::string::npos ||
                                               n.find("turned 330 deg") != std::string::npos ||
                                               n.find("turned 330") != std::string::npos;
  CHECK(says_turned);
  // Keeping the capture's axes leaves the room diagonal in its box: a footprint far larger than 16 m x 6 m.
  o.align_yaw = false;
  const CaptureFrame kept = analyze_capture(cap, o);
  CHECK(kept.dense_W.sizes().x() * kept.dense_W.sizes().y() > 1.5 * 16.0 * 6.0);
}

TEST_CASE("capture import refuses contradictory options and empty crops", "[capture_import]") {
  CaptureImportOptions o;
  o.scale = 1.0;
  o.height_m = 3.0;
  CHECK_THROWS_WITH(analyze_capture(capture(), o, "cap.spz"), Contains("cap.spz") && Contains("not both"));
  CaptureImportOptions crop;
  crop.crop_F = Eigen::AlignedBox3d(Eigen::Vector3d::Constant(1e6), Eigen::Vector3d::Constant(1e6 + 1));
  CHECK_THROWS_WITH(analyze_capture(capture(), crop, "cap.spz"), Contains("inside the crop box"));
  CHECK(parse_axis("-y").isApprox(-Eigen::Vector3d::UnitY()));
  CHECK(parse_axis("+Z").isApprox(Eigen::Vector3d::UnitZ()));
  CHECK(parse_axis("0, 0, 2").isApprox(Eigen::Vector3d::UnitZ()));
  CHECK_THROWS_WITH(parse_axis("up"), Contains("--up") && Contains("'up' is not an axis"));
  CHECK_THROWS_WITH(parse_axis("0,0,0"), Contains("not an axis"));
}

TEST_CASE("the imported capture renders what the room renders, from the same place", "[capture_import]") {
  CaptureImportOptions o;
  o.up_F = -Eigen::Vector3d::UnitY();
  o.scale = 1.0 / CaptureStyle{}.units_per_metre;
  const CaptureFrame f = analyze_capture(capture(), o);
  GaussianCloud imported = capture();
  imported.transform(f.scale, f.q_WF.toRotationMatrix(), f.t_W);
  // The room as the capture has it: fully opaque where it was above 0.95 (SH degree 3 throughout).
  GaussianCloud expected = room().cloud;
  for (float& logit : expected.opacity_logits)
    if (logit > opacity_to_logit(0.95f)) logit = std::numeric_limits<float>::infinity();
  const Eigen::Vector3d offset = f.to_W(capture().means[0].cast<double>()) - room().cloud.means[0].cast<double>();
  // Cameras at the start, looking along the course, to a side wall and back; the far plane at 10 m keeps the
  // capture's floaters (>= 14 m from these cameras) out of both pictures.
  std::vector<Eigen::Isometry3d> T_room, T_imported;
  for (double yaw : {0.0, 1.2, 3.0}) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                 (Eigen::Matrix3d() << 0, 0, 1, -1, 0, 0, 0, -1, 0).finished();
    T.translation() = Eigen::Vector3d(0, 0, 1.25);
    T_room.push_back(T);
    T.translation() += offset;
    T_imported.push_back(T);
  }
  RenderOptions ro;
  ro.far_plane = 10.0f;
  const PinholeCamera cam = PinholeCamera::paper_drone(64, 36);
  const ImageBatch a = SplatRenderer(expected).render(cam, T_room, ro);
  const ImageBatch b = SplatRenderer(imported).render(cam, T_imported, ro);
  // Equal up to float rounding: the imported Gaussians sit at other coordinates, so near-ties in depth may sort
  // the other way and a value at the 1/255 cut may fall on the other side; such pixels are few.
  double sum = 0.0, lit = 0.0;
  std::size_t off = 0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) {
    const double d = std::abs(a.rgb[i] - b.rgb[i]);
    sum += d;
    off += d > 0.01;
    lit += a.rgb[i];
  }
  CAPTURE(sum / double(a.rgb.size()), off);
  CHECK(lit / double(a.rgb.size()) > 0.2);  // a real picture, not black
  CHECK(sum / double(a.rgb.size()) < 1e-3);
  CHECK(off <= a.rgb.size() / 100);
}
