#include "render/capture_import.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <tuple>
#include <utility>

#include "core/error.h"

namespace gradnav {
namespace {

std::string fmt(const char* f, double a, double b = 0, double c = 0, double d = 0, double e = 0, double g = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, f, a, b, c, d, e, g);
  return buf;
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const std::size_t k = std::min(v.size() - 1, std::size_t(q * double(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
  return v[k];
}

// The robust search range of one coordinate: its central 90 %, widened by half that on each side (far floaters fall
// outside it).
std::pair<double, double> search_range(const std::vector<double>& v) {
  const double q05 = quantile(v, 0.05), q95 = quantile(v, 0.95), w = std::max(q95 - q05, 1e-9);
  return {q05 - 0.5 * w, q95 + 0.5 * w};
}

const char* axis_name(const Eigen::Vector3d& u) {
  static const struct { Eigen::Vector3d v; const char* name; } kAxes[] = {
      {Eigen::Vector3d::UnitX(), "+x"}, {-Eigen::Vector3d::UnitX(), "-x"}, {Eigen::Vector3d::UnitY(), "+y"},
      {-Eigen::Vector3d::UnitY(), "-y"}, {Eigen::Vector3d::UnitZ(), "+z"}, {-Eigen::Vector3d::UnitZ(), "-z"}};
  for (const auto& a : kAxes)
    if ((a.v - u).norm() < 1e-9) return a.name;
  return nullptr;
}

std::string axis_text(const Eigen::Vector3d& u) {
  if (const char* n = axis_name(u)) return n;
  return fmt("(%.3f, %.3f, %.3f)", u.x(), u.y(), u.z());
}

}  // namespace

Eigen::Vector3d parse_axis(const std::string& text, const std::string& what) {
  std::string s;
  for (char c : text)
    if (!std::isspace(static_cast<unsigned char>(c))) s += char(std::tolower(static_cast<unsigned char>(c)));
  double sign = 1.0;
  std::string body = s;
  if (!body.empty() && (body[0] == '+' || body[0] == '-')) {
    sign = body[0] == '-' ? -1.0 : 1.0;
    body = body.substr(1);
  }
  if (body == "x") return sign * Eigen::Vector3d::UnitX();
  if (body == "y") return sign * Eigen::Vector3d::UnitY();
  if (body == "z") return sign * Eigen::Vector3d::UnitZ();
  std::replace(s.begin(), s.end(), ',', ' ');
  std::istringstream in(s);
  Eigen::Vector3d v;
  std::string rest;
  if ((in >> v.x() >> v.y() >> v.z()) && !(in >> rest) && v.allFinite() && v.norm() > 1e-12) return v.normalized();
  throw Error(what + ": '" + text + "' is not an axis (expected +x, -x, +y, -y, +z, -z or three components 'x,y,z')");
}

CaptureFrame analyze_capture(const GaussianCloud& cloud, const CaptureImportOptions& o, const std::string& what) {
  if (o.scale && o.height_m) throw Error(what + ": give either a scale or a height, not both");
  if (o.scale && !(*o.scale > 0 && std::isfinite(*o.scale)))
    throw Error(what + ": scale must be a positive number, got " + std::to_string(*o.scale));
  if (o.height_m && !(*o.height_m > 0 && std::isfinite(*o.height_m)))
    throw Error(what + ": height must be a positive number of metres, got " + std::to_string(*o.height_m));
  if (o.up_F && !(o.up_F->allFinite() && o.up_F->norm() > 1e-12)) throw Error(what + ": the up direction has zero length");
  CaptureFrame f;

  // 1. The Gaussians that count: inside the crop box, visible enough to be surfaces.
  std::vector<Eigen::Vector3d> p;
  p.reserve(cloud.size());
  std::size_t cropped = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d x = cloud.means[i].cast<double>();
    if (o.crop_F && !o.crop_F->contains(x)) {
      ++cropped;
      continue;
    }
    if (cloud.opacity(i) >= 0.05f) p.push_back(x);
  }
  if (p.size() < 10)
    throw Error(what + ": only " + std::to_string(p.size()) + " Gaussians with opacity >= 0.05" +
                (o.crop_F ? " inside the crop box" : "") + " (need at least 10 to find the scene)");
  if (o.crop_F) f.notes.push_back("crop: " + std::to_string(cropped) + " Gaussians outside the crop box ignored");

  // 2. Dense region in F: a robust search box, then quantiles inside it.
  auto dense_box = [&](const std::vector<Eigen::Vector3d>& pts, std::size_t* used) {
    Eigen::Vector3d lo, hi;
    std::vector<double> c(pts.size());
    for (int a = 0; a < 3; ++a) {
      for (std::size_t i = 0; i < pts.size(); ++i) c[i] = pts[i][a];
      std::tie(lo[a], hi[a]) = search_range(c);
    }
    const Eigen::AlignedBox3d search(lo, hi);
    std::vector<Eigen::Vector3d> in;
    for (const auto& x : pts)
      if (search.contains(x)) in.push_back(x);
    *used = in.size();
    Eigen::Vector3d dlo, dhi;
    c.resize(in.size());
    for (int a = 0; a < 3; ++a) {
      for (std::size_t i = 0; i < in.size(); ++i) c[i] = in[i][a];
      dlo[a] = quantile(c, 0.005);
      dhi[a] = quantile(c, 0.995);
    }
    return Eigen::AlignedBox3d(dlo, dhi);
  };
  std::size_t used = 0;
  const Eigen::AlignedBox3d dense_F = dense_box(p, &used);
  f.num_analysed = used;
  f.num_outside = cloud.size() - used;
  const Eigen::Vector3d ext_F = dense_F.sizes();
  f.notes.push_back(fmt("dense region: %.4g x %.4g x %.4g capture units along its x, y, z", ext_F.x(), ext_F.y(),
                        ext_F.z()) +
                    " (" + std::to_string(used) + " Gaussians; " + std::to_string(p.size() - used) +
                    " far floaters and " + std::to_string(cloud.size() - p.size() - cropped) +
                    " nearly transparent ones left out of the analysis)");

  // 3. Up.
  if (o.up_F) {
    f.up_F = o.up_F->normalized();
    f.notes.push_back("up: " + axis_text(f.up_F) + " of the capture (given)");
  } else {
    int thin = 0;
    ext_F.minCoeff(&thin);
    const double sign = thin == 1 ? -1.0 : 1.0;
    f.up_F = sign * Eigen::Vector3d::Unit(thin);
    f.up_guessed = true;
    f.notes.push_back("up: " + axis_text(f.up_F) + " of the capture (guessed: the dense region is thinnest along " +
                      std::string("xyz").substr(thin, 1) +
                      (thin == 1 ? ", and COLMAP-style captures are y-down" : "") +
                      "; pass --up to choose another)");
  }
  f.q_WF = Eigen::Quaterniond::FromTwoVectors(f.up_F, Eigen::Vector3d::UnitZ()).normalized();

  // 3b. Horizontal axes: the turn about up that gives the dense region its smallest footprint, so that a room's walls
  // run along x and y (its bounds then hug it). Searched in 1 degree steps over a quarter turn, on at most 100k of
  // the Gaussians; kept at zero unless it shrinks the footprint by more than 2 %.
  if (o.align_yaw) {
    const Eigen::Matrix3d R_up = f.q_WF.toRotationMatrix();
    const std::size_t stride = std::max<std::size_t>(1, p.size() / 100000);
    std::vector<Eigen::Vector3d> h;
    for (std::size_t i = 0; i < p.size(); i += stride) h.push_back(R_up * p[i]);
    // The footprint at a turn: the horizontal size of the dense region (dense_box) of the turned points.
    const auto extents = [&](double yaw) {
      const Eigen::Matrix3d R_z = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      std::vector<Eigen::Vector3d> r(h.size());
      for (std::size_t i = 0; i < h.size(); ++i) r[i] = R_z * h[i];
      std::size_t unused = 0;
      return Eigen::Vector2d(dense_box(r, &unused).sizes().head<2>());
    };
    const Eigen::Vector2d e0 = extents(0.0);
    double best_yaw = 0.0, best_area = e0.prod();
    for (int deg = 1; deg < 90; ++deg) {
      const double yaw = deg * M_PI / 180.0, area = extents(yaw).prod();
      if (area < best_area) best_area = area, best_yaw = yaw;
    }
    if (best_area < 0.98 * e0.prod()) {
      const Eigen::Vector2d e = extents(best_yaw);
      if (e.y() > e.x()) best_yaw += 0.5 * M_PI;  // the long side along x
      f.q_WF = (Eigen::Quaterniond(Eigen::AngleAxisd(best_yaw, Eigen::Vector3d::UnitZ())) * f.q_WF).normalized();
      f.notes.push_back(fmt("horizontal axes: turned %.0f deg about up, where the dense region's footprint is "
                            "smallest (%.0f %% of the capture's axes'); --keep-yaw keeps the capture's",
                            best_yaw * 180.0 / M_PI, 100.0 * best_area / e0.prod()));
    } else {
      f.notes.push_back("horizontal axes: the capture's (no turn about up shrinks the dense region's footprint by "
                        "more than 2 %)");
    }
  }
  const Eigen::Matrix3d R_WF = f.q_WF.toRotationMatrix();

  // The dense region again, in the rotated frame (axis-aligned there), before scaling.
  std::vector<Eigen::Vector3d> pr(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) pr[i] = R_WF * p[i];
  std::size_t used_r = 0;
  const Eigen::AlignedBox3d dense_R = dense_box(pr, &used_r);
  const double height_units = dense_R.sizes().z();

  // 4. Scale.
  if (o.scale) {
    f.scale = *o.scale;
    f.notes.push_back(fmt("scale: %.6g m per capture unit (given)", f.scale));
  } else if (o.height_m) {
    if (height_units <= 0) throw Error(what + ": the dense region has no height along up; cannot scale it to a height");
    f.scale = *o.height_m / height_units;
    f.notes.push_back(fmt("scale: %.6g m per capture unit (the dense region is %.4g units high along up; given "
                          "height %.3g m)",
                          f.scale, height_units, *o.height_m));
  } else {
    f.scale = 1.0;
    f.notes.push_back(fmt("scale: 1 (assumed metric: the dense region is %.4g units high along up; if that is not "
                          "metres, pass --scale or --height-m)",
                          height_units));
  }
  const Eigen::Vector3d dense_size_W = dense_R.sizes() * f.scale;
  if (dense_size_W.z() < 1.0 || dense_size_W.z() > 100.0)
    f.notes.push_back(fmt("warning: after scaling the dense region is %.3g m high, an unusual height for a flying "
                          "scene; check the scale",
                          dense_size_W.z()));

  // 5. Translation: floor at z = 0, horizontal centre at the origin.
  const Eigen::Vector3d c_R = dense_R.center();
  const Eigen::Vector3d anchor_R(c_R.x(), c_R.y(), dense_R.min().z());
  f.t_W = -f.scale * anchor_R;
  f.dense_W = Eigen::AlignedBox3d(f.scale * dense_R.min() + f.t_W, f.scale * dense_R.max() + f.t_W);
  f.notes.push_back(fmt("origin: the dense region's floor centre; it spans x [%.2f, %.2f], y [%.2f, %.2f] m and is "
                        "%.2f m high",
                        f.dense_W.min().x(), f.dense_W.max().x(), f.dense_W.min().y(), f.dense_W.max().y(),
                        f.dense_W.sizes().z()));

  // 6. Flyable bounds.
  const Eigen::Vector3d size = f.dense_W.sizes();
  const Eigen::Vector3d inset(std::min(0.5, 0.25 * size.x()), std::min(0.5, 0.25 * size.y()),
                              std::min(0.3, 0.25 * size.z()));
  f.bounds_W = Eigen::AlignedBox3d(f.dense_W.min() + inset, f.dense_W.max() - inset);
  f.notes.push_back(fmt("bounds: the dense region inset by %.2f m (horizontal) and %.2f m (floor, top)", inset.x(),
                        inset.z()));
  return f;
}

}  // namespace gradnav
