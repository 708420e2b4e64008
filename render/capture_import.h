// From a capture in its own frame F (any axes, any units: COLMAP's y-down, nerfstudio's z-up, centimetres...) to a
// scene in W (metric, z up; core/conventions.h): the similarity transform x_W = scale * R_WF * x_F + t_W that the
// scene YAML's `transform` stores, and the flyable `bounds` box, decided from the Gaussians themselves.
//
//  - Up: given (`up_F`), or guessed from the dense region's shape: its thinnest axis, with the sign of the common
//    convention for that axis (y -> -y, as COLMAP/OpenCV cameras are y-down; z -> +z; x -> +x). The rotation is the
//    smallest one taking up_F to +z_W.
//  - Horizontal axes: then turned about up by the angle (1 degree steps) that gives the dense region the smallest
//    footprint, the long side along x, so a room's walls run along x and y; no turn unless it shrinks the footprint
//    by more than 2 % (`align_yaw` false keeps the capture's axes).
//  - Dense region: captures carry far floaters (background, sky, optimisation debris). The region is found in two
//    steps: the central 90% of the Gaussians per axis, widened by half its size on each side, bounds the search;
//    inside it, the 0.5% and 99.5% quantiles per axis (of Gaussians with opacity >= 0.05) give the dense box.
//  - Scale: `scale` (metres per capture unit), or `height_m` (what the dense region's height along up is in metres),
//    or 1 (the capture is taken to be metric; a note says so).
//  - Translation: the dense region's floor (lowest point along up) at z_W = 0, its horizontal centre at x = y = 0.
//  - Bounds: the dense box in W, inset by 0.5 m on each horizontal side and 0.3 m at floor and top (at most a
//    quarter of its size), so the flyable box keeps off walls, floor and ceiling.
// `notes` says, line by line, what was decided and why (`gradnav scene import` prints them).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "render/gaussian_cloud.h"

namespace gradnav {

struct CaptureImportOptions {
  std::optional<Eigen::Vector3d> up_F;           // the capture's up direction, in F (any length > 0)
  std::optional<double> scale;                   // metres per capture unit (> 0)
  std::optional<double> height_m;                // the dense region's height in metres (> 0); excludes `scale`
  std::optional<Eigen::AlignedBox3d> crop_F;     // only Gaussians inside this box of F are analysed
  bool align_yaw = true;                         // turn about up to the smallest footprint (see above)
};

struct CaptureFrame {
  double scale = 1.0;
  Eigen::Quaterniond q_WF = Eigen::Quaterniond::Identity();
  Eigen::Vector3d t_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d up_F = Eigen::Vector3d::UnitZ();  // unit
  bool up_guessed = false;
  Eigen::AlignedBox3d dense_W;   // the dense region in W
  Eigen::AlignedBox3d bounds_W;  // the flyable box
  std::size_t num_analysed = 0, num_outside = 0;  // Gaussians used; Gaussians left out as floaters or cropped
  std::vector<std::string> notes;

  Eigen::Vector3d to_W(const Eigen::Vector3d& p_F) const { return scale * (q_WF * p_F) + t_W; }
  Eigen::Vector3d to_F(const Eigen::Vector3d& p_W) const { return q_WF.conjugate() * (p_W - t_W) / scale; }
};

// Throws gradnav::Error (prefixed with `what`) when the options contradict each other or nothing is left to
// analyse (an empty cloud, a crop box that holds no Gaussian).
CaptureFrame analyze_capture(const GaussianCloud& cloud_F, const CaptureImportOptions& options,
                             const std::string& what = "capture");

// "+x" "-y" "z" ... or "x,y,z" components -> a direction; throws gradnav::Error naming `what` and the text.
Eigen::Vector3d parse_axis(const std::string& text, const std::string& what = "--up");

}  // namespace gradnav
