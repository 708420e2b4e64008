// Procedural scenes (render/scene_synth.h).
//
// Geometry (world frame W, metres):
//   room interior  x in [-2, 14], y in [-3, 3], z in [0, 3]; the flyable box (SceneSpec::bounds_W) is the room
//                  shrunk by 0.5 m in x and y and 0.3 m in z: x in [-1.5, 13.5], y in [-2.5, 2.5], z in [0.3, 2.7]
//                  (the reward's out-of-map box of reference §6 is x in [-1.5, 13], |y| <= 2.5).
//   gate           square frame, clear opening kGateOpening, bars kGateBar wide and kGateDepth deep, normal +x,
//                  on two legs down to the floor; its centre is the gate waypoint.
//   props          distractors (gate scenes) kept >= 0.6 m from the route's straight segments; unstructured
//                  obstacles (long scenes) kept >= 0.5 m from them and mostly within ~1.3 m, so the route weaves
//                  past them. Clearances count each Gaussian's 3-sigma extent.
// Every surface is a jittered grid of flat, disc-like Gaussians (in-plane sigma 0.8x the grid spacing, normal
// sigma <= 1 cm, opacity 0.99) whose thin axis is the surface normal. Lighting is baked into the colours (no
// light transport in 3DGS): soft ambient occlusion in corners and a fixed key light on props.
//
// Determinism: two std::mt19937_64 streams, one for the layout (props) and one for the per-Gaussian jitter,
// mapped to [0, 1) by our own bit arithmetic (std::uniform_real_distribution differs across standard
// libraries); textures are hash-based value noise. The room's texture is the same in every named scene (the
// paper's three gate scenes are one room); the layout depends on the scene's seed. The layout does not depend
// on target_gaussians, so the size knob changes only the surface density.
#include "render/scene_synth.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <random>

#include "core/error.h"
#include "core/file_io.h"
#include "render/splat_io.h"

namespace gradnav {

namespace fs = std::filesystem;
using Eigen::Matrix3d;
using Eigen::Vector3d;
using Eigen::Vector3f;

namespace {

constexpr double kRoomMinX = -2.0, kRoomMaxX = 14.0, kRoomMinY = -3.0, kRoomMaxY = 3.0, kRoomH = 3.0;
// The clear opening is a little over 1 m so that the gate waypoint (the opening's centre) keeps the 0.5 m
// clearance every route point has, counting the bars' Gaussian extents.
constexpr double kGateOpening = 1.1;
constexpr double kGateBar = 0.15;
constexpr double kGateDepth = 0.10;
constexpr std::uint64_t kRoomSeed = 0x5eed0f600d400dULL;  // the shared room texture

constexpr int kMinTarget = 1000, kMaxTarget = 5000000;

// ---------------------------------------------------------------------------------------------------------
// Random numbers and noise.

struct Rng {
  std::mt19937_64 engine;
  explicit Rng(std::uint64_t seed) : engine(seed) {}
  double uniform() { return double(engine() >> 11) * 0x1.0p-53; }  // [0, 1), 53 random bits
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  int integer(int lo, int hi) { return lo + int(uniform() * (hi - lo + 1)); }  // [lo, hi]
};

std::uint64_t mix64(std::uint64_t z) {  // splitmix64 finalizer
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

double hash01(std::int64_t a, std::int64_t b, std::uint64_t seed) {
  const std::uint64_t h = mix64(seed ^ mix64(std::uint64_t(a) ^ mix64(std::uint64_t(b) + 0x632be59bd9b4e019ULL)));
  return double(h >> 11) * 0x1.0p-53;
}

// Smooth 2D value noise in [0, 1) with unit lattice spacing.
double value_noise(double x, double y, std::uint64_t seed) {
  const double fx = std::floor(x), fy = std::floor(y);
  const auto ix = std::int64_t(fx), iy = std::int64_t(fy);
  const double tx = x - fx, ty = y - fy;
  const double sx = tx * tx * (3 - 2 * tx), sy = ty * ty * (3 - 2 * ty);
  const double a = hash01(ix, iy, seed), b = hash01(ix + 1, iy, seed);
  const double c = hash01(ix, iy + 1, seed), d = hash01(ix + 1, iy + 1, seed);
  return (a + (b - a) * sx) * (1 - sy) + (c + (d - c) * sx) * sy;
}

// Two octaves, in [0, 1).
double fbm(double x, double y, std::uint64_t seed) {
  return 0.65 * value_noise(x, y, seed) + 0.35 * value_noise(2.3 * x + 17.1, 2.3 * y - 5.3, seed + 1);
}

Vector3d hsv(double h, double s, double v) {
  h = h - std::floor(h);
  const double c = v * s, hp = h * 6.0, x = c * (1 - std::fabs(std::fmod(hp, 2.0) - 1));
  Vector3d rgb;
  if (hp < 1)
    rgb = {c, x, 0};
  else if (hp < 2)
    rgb = {x, c, 0};
  else if (hp < 3)
    rgb = {0, c, x};
  else if (hp < 4)
    rgb = {0, x, c};
  else if (hp < 5)
    rgb = {x, 0, c};
  else
    rgb = {c, 0, x};
  return rgb + Vector3d::Constant(v - c);
}

// A saturated colour whose hue avoids the gate's red-orange band, so the gate stays the one orange thing.
Vector3d prop_color(Rng& rng) {
  const double h = rng.uniform(0.14, 0.93);
  return hsv(h, rng.uniform(0.45, 0.85), rng.uniform(0.45, 0.9));
}

double frac(double x) { return x - std::floor(x); }

// ---------------------------------------------------------------------------------------------------------
// Emitting Gaussians.

// Appends flat Gaussians; in counting mode only counts them (used to size the grid spacing to the target).
class Builder {
 public:
  Builder(GaussianCloud* cloud, std::uint64_t jitter_seed) : cloud_(cloud), jitter_(jitter_seed) {}

  std::size_t count() const { return count_; }
  // Offset in cells for a jittered grid position, in [-amp/2, amp/2).
  double jitter() { return jitter_amp_ * (jitter_.uniform() - 0.5); }
  // In-plane sigma / grid spacing, and the jitter range in cells: 0.7 and 0.5 cover a surface without holes; the
  // gate uses tighter values so its bars' Gaussians stay out of the opening.
  void set_footprint(double sigma_factor, double jitter_amp) {
    sigma_ = sigma_factor;
    jitter_amp_ = jitter_amp;
  }
  double sigma() const { return sigma_; }

  // One disc in the plane of the orthonormal tangents t1, t2 (sigmas s1, s2); the thin axis is t1 x t2.
  // `gloss` > 0 adds a view-dependent SH degree-1 term (a sheen that brightens steep views of the surface).
  void splat(const Vector3d& p, const Vector3d& t1, const Vector3d& t2, double s1, double s2, Vector3d color,
             double gloss = 0.0, double opacity = 0.99) {
    ++count_;
    if (!cloud_) return;
    const Vector3d n = t1.cross(t2).normalized();
    Matrix3d R;
    R.col(0) = t1;
    R.col(1) = n.cross(t1);
    R.col(2) = n;
    const double thin = std::min(0.01, 0.3 * std::min(s1, s2));
    color = color.cwiseMax(0.02).cwiseMin(0.98);
    cloud_->add(p.cast<float>(), Vector3f(float(s1), float(s2), float(thin)),
                Eigen::Quaternionf(Eigen::Quaterniond(R).normalized().cast<float>()), float(opacity),
                color.cast<float>());
    // The disc's normal goes into the PLY's nx ny nz (viewers expect the INRIA layout; tools can use it).
    if (cloud_->normals.size() == cloud_->size())
      cloud_->normals.back() = n.cast<float>();
    else
      cloud_->normals.push_back(n.cast<float>());
    const int K = cloud_->num_sh_coeffs();
    if (K > 1) {
      float* sh = cloud_->sh.data() + (cloud_->size() - 1) * std::size_t(K) * 3;
      // Y_1^0 ~ z of the viewing direction (camera -> Gaussian); looking down at a floor, z < 0.
      for (int c = 0; c < 3; ++c) sh[2 * 3 + c] = float(-gloss);
      // Small deterministic variation on every coefficient, so every SH band is exercised.
      for (int k = 1; k < K; ++k)
        for (int c = 0; c < 3; ++c)
          sh[k * 3 + c] += float(0.06 * (hash01(std::int64_t(cloud_->size()), k * 3 + c, 77) - 0.5));
    }
  }

  using ColorFn = std::function<Vector3d(double, double, const Vector3d&)>;

  // A rectangle o + a U + b V, a in [0, Lu], b in [0, Lv], on a jittered grid of about `spacing`.
  void rect(const Vector3d& o, const Vector3d& U, const Vector3d& V, double Lu, double Lv, double spacing,
            const ColorFn& color, double gloss = 0.0) {
    const int nu = std::max(1, int(std::lround(Lu / spacing))), nv = std::max(1, int(std::lround(Lv / spacing)));
    const double du = Lu / nu, dv = Lv / nv;
    for (int j = 0; j < nv; ++j)
      for (int i = 0; i < nu; ++i) {
        const double a = std::clamp((i + 0.5 + jitter()) * du, 0.0, Lu);
        const double b = std::clamp((j + 0.5 + jitter()) * dv, 0.0, Lv);
        const Vector3d p = o + a * U + b * V;
        // The colour is the texture averaged over the Gaussian's cell (3 x 3 samples), so features thinner
        // than the spacing (grout, seams, rails) blend in instead of aliasing into dotted lines.
        Vector3d c = Vector3d::Zero();
        if (cloud_)
          for (int sj = -1; sj <= 1; ++sj)
            for (int si = -1; si <= 1; ++si) {
              const double aa = std::clamp(a + si * du / 3, 0.0, Lu), bb = std::clamp(b + sj * dv / 3, 0.0, Lv);
              c += color(aa, bb, o + aa * U + bb * V) / 9.0;
            }
        splat(p, U, V, sigma_ * du, sigma_ * dv, c, gloss);
      }
  }

 private:
  GaussianCloud* cloud_;
  Rng jitter_;
  std::size_t count_ = 0;
  double sigma_ = 0.8, jitter_amp_ = 0.4;
};

// A fixed key light for props (from above, slightly toward the start so camera-facing faces are lit).
double key_light(const Vector3d& n) {
  static const Vector3d L = Vector3d(-0.45, 0.3, 1.0).normalized();
  return 0.55 + 0.45 * std::max(0.0, n.dot(L));
}

// ---------------------------------------------------------------------------------------------------------
// Props: boxes, cylinders, cones and spheres, possibly composed (a hanging box on a rod).

enum class Shape { kBox, kCylinder, kCone, kSphere };
enum class Pattern { kPlain, kCrate, kBands, kStripes, kSegments };

struct Part {
  Shape shape = Shape::kBox;
  Vector3d center = Vector3d::Zero();  // box/sphere: centre; cylinder/cone: centre of the base disc
  Matrix3d R = Matrix3d::Identity();   // cylinder/cone axis = R.col(2)
  Vector3d half = Vector3d::Ones();    // box: half extents; cylinder/cone: (radius, radius, height); sphere: r
  Vector3d color = Vector3d::Ones();
  Pattern pattern = Pattern::kPlain;
  bool bottom = true;  // emit the bottom face/cap (false when it rests on the floor)
  bool top = true;

  Eigen::AlignedBox3d aabb() const {
    Eigen::AlignedBox3d b;
    if (shape == Shape::kSphere)
      return Eigen::AlignedBox3d(center - Vector3d::Constant(half.x()), center + Vector3d::Constant(half.x()));
    if (shape == Shape::kBox) {
      for (int c = 0; c < 8; ++c) {
        const Vector3d s((c & 1) ? 1 : -1, (c & 2) ? 1 : -1, (c & 4) ? 1 : -1);
        b.extend(center + R * s.cwiseProduct(half));
      }
      return b;
    }
    // Cylinder / cone: the base disc and the top disc (or apex), bounded by their circles' boxes.
    const Vector3d a = R.col(2);
    for (double h : {0.0, half.z()}) {
      const Vector3d c = center + h * a;
      const double r = half.x();
      const Vector3d ext(r * std::sqrt(std::max(0.0, 1 - a.x() * a.x())),
                         r * std::sqrt(std::max(0.0, 1 - a.y() * a.y())),
                         r * std::sqrt(std::max(0.0, 1 - a.z() * a.z())));
      b.extend(c - ext);
      b.extend(c + ext);
    }
    return b;
  }
};

struct Prop {
  std::vector<Part> parts;
  // Least distance (m) from the route to any of the prop's Gaussians' 3-sigma extents; 0 = no requirement.
  double route_clearance = 0.0;
  Eigen::AlignedBox3d aabb() const {
    Eigen::AlignedBox3d b;
    for (const auto& p : parts) b.extend(p.aabb());
    return b;
  }
};

// Colour of a prop's surface at p_local (the part's frame); `plank` is the coordinate across crate planks.
Vector3d pattern_color(const Part& part, double plank, const Vector3d& p_local, std::uint64_t seed) {
  Vector3d c = part.color;
  switch (part.pattern) {
    case Pattern::kPlain:
      break;
    case Pattern::kCrate: {  // planks with dark gaps and a darker border
      if (frac(plank / 0.15) < 0.12) c *= 0.55;
      break;
    }
    case Pattern::kBands:  // barrel / pillar rings
      if (frac(p_local.z() / 0.4) < 0.18) c = 0.35 * c;
      break;
    case Pattern::kStripes:  // traffic-cone style white bands
      if (frac(p_local.z() / 0.22) < 0.4) c = Vector3d(0.92, 0.92, 0.9);
      break;
    case Pattern::kSegments: {  // beach-ball style: alternate two colours by azimuth
      const double az = std::atan2(p_local.y(), p_local.x());
      if (int(std::floor(az / (M_PI / 3))) % 2 == 0) c = Vector3d(0.95, 0.95, 0.92);
      break;
    }
  }
  return c * (0.9 + 0.2 * value_noise(5 * p_local.x() + 3 * p_local.z(), 5 * p_local.y() - 2 * p_local.z(), seed));
}

void emit_box(Builder& B, const Part& part, double sp, std::uint64_t seed) {
  for (int k = 0; k < 3; ++k)
    for (int sgn : {-1, 1}) {
      const Vector3d n = sgn * part.R.col(k);
      if (!part.bottom && n.z() < -0.99) continue;
      if (!part.top && n.z() > 0.99) continue;
      const int iu = (k + 1) % 3, iv = (k + 2) % 3;
      const Vector3d U = part.R.col(iu), V = part.R.col(iv);
      const double Lu = 2 * part.half[iu], Lv = 2 * part.half[iv];
      const Vector3d o = part.center + sgn * part.half[k] * part.R.col(k) - part.half[iu] * U - part.half[iv] * V;
      const double shade = key_light(n);
      B.rect(o, U, V, Lu, Lv, sp, [&](double a, double b, const Vector3d& p) -> Vector3d {
        const Vector3d pl = part.R.transpose() * (p - part.center) + part.half;  // local, from a corner
        Vector3d c = pattern_color(part, k == 2 ? b : pl.z(), pl, seed) * shade;
        const double edge = std::min({a, Lu - a, b, Lv - b});
        if (part.pattern == Pattern::kCrate && edge < 0.05)
          c *= 0.6;
        else if (edge < 0.02)
          c *= 0.8;
        return c;
      });
    }
}

// Cylinder (cone if `cone`): side surface, plus caps.
void emit_round(Builder& B, const Part& part, double sp, bool cone, std::uint64_t seed) {
  const Vector3d e1 = part.R.col(0), e2 = part.R.col(1), ax = part.R.col(2);
  const double r = part.half.x(), h = part.half.z();
  if (!cone) {
    const int nt = std::max(6, int(std::lround(2 * M_PI * r / sp))), nz = std::max(1, int(std::lround(h / sp)));
    const double dt = 2 * M_PI / nt, dz = h / nz;
    for (int j = 0; j < nz; ++j)
      for (int i = 0; i < nt; ++i) {
        const double th = (i + 0.5 + B.jitter()) * dt, z = std::clamp((j + 0.5 + B.jitter()) * dz, 0.0, h);
        const Vector3d n = std::cos(th) * e1 + std::sin(th) * e2, t = -std::sin(th) * e1 + std::cos(th) * e2;
        const Vector3d pl(r * std::cos(th), r * std::sin(th), z);
        B.splat(part.center + r * n + z * ax, t, ax, B.sigma() * r * dt, B.sigma() * dz,
                pattern_color(part, z, pl, seed) * key_light(n));
      }
  } else {
    const double L = std::sqrt(r * r + h * h);
    const int nl = std::max(1, int(std::lround(L / sp)));
    const double dl = L / nl;
    for (int j = 0; j < nl; ++j) {
      const double l = (j + 0.5) * dl, rho = r * l / L, z = h - h * l / L;
      const int nt = std::max(3, int(std::lround(2 * M_PI * rho / sp)));
      const double dt = 2 * M_PI / nt;
      for (int i = 0; i < nt; ++i) {
        const double th = (i + 0.5 + B.jitter()) * dt;
        const Vector3d radial = std::cos(th) * e1 + std::sin(th) * e2, t = -std::sin(th) * e1 + std::cos(th) * e2;
        const Vector3d s = (r / L) * radial - (h / L) * ax, n = (h / L) * radial + (r / L) * ax;
        const Vector3d pl(rho * std::cos(th), rho * std::sin(th), z);
        B.splat(part.center + rho * radial + z * ax, s, t, B.sigma() * dl, B.sigma() * std::max(rho * dt, 0.3 * dl),
                pattern_color(part, z, pl, seed) * key_light(n));
      }
    }
  }
  // Caps: concentric rings.
  auto cap = [&](double z, bool up) {
    const int nr = std::max(1, int(std::lround(r / sp)));
    const double dr = r / nr;
    for (int k = 0; k < nr; ++k) {
      const double rho = (k + 0.5) * dr;
      const int nt = std::max(3, int(std::lround(2 * M_PI * rho / sp)));
      const double dt = 2 * M_PI / nt;
      for (int i = 0; i < nt; ++i) {
        const double th = (i + 0.5 + B.jitter()) * dt;
        const Vector3d radial = std::cos(th) * e1 + std::sin(th) * e2, t = -std::sin(th) * e1 + std::cos(th) * e2;
        const Vector3d pl(rho * std::cos(th), rho * std::sin(th), z);
        B.splat(part.center + rho * radial + z * ax, radial, t, B.sigma() * dr, B.sigma() * rho * dt,
                pattern_color(part, rho, pl, seed) * key_light(up ? ax : Vector3d(-ax)));
      }
    }
  };
  if (part.bottom) cap(0.0, false);
  if (part.top && !cone) cap(h, true);
}

void emit_sphere(Builder& B, const Part& part, double sp, std::uint64_t seed) {
  const double r = part.half.x();
  const int np = std::max(2, int(std::lround(M_PI * r / sp)));
  const double dp = M_PI / np;
  for (int j = 0; j < np; ++j) {
    const double ph = (j + 0.5) * dp;
    const int nt = std::max(3, int(std::lround(2 * M_PI * r * std::sin(ph) / sp)));
    const double dt = 2 * M_PI / nt;
    for (int i = 0; i < nt; ++i) {
      const double th = (i + 0.5 + B.jitter()) * dt;
      const Vector3d n_l(std::sin(ph) * std::cos(th), std::sin(ph) * std::sin(th), std::cos(ph));
      const Vector3d eph_l(std::cos(ph) * std::cos(th), std::cos(ph) * std::sin(th), -std::sin(ph));
      const Vector3d eth_l(-std::sin(th), std::cos(th), 0);
      const Vector3d n = part.R * n_l;
      B.splat(part.center + r * n, part.R * eph_l, part.R * eth_l, B.sigma() * r * dp,
              B.sigma() * std::max(r * std::sin(ph) * dt, 0.3 * r * dp),
              pattern_color(part, ph, r * n_l, seed) * key_light(n));
    }
  }
}

void emit_prop(Builder& B, const Prop& prop, double sp, std::uint64_t seed) {
  for (const auto& part : prop.parts) {
    switch (part.shape) {
      case Shape::kBox:
        emit_box(B, part, sp, seed);
        break;
      case Shape::kCylinder:
        emit_round(B, part, sp, false, seed);
        break;
      case Shape::kCone:
        emit_round(B, part, sp, true, seed);
        break;
      case Shape::kSphere:
        emit_sphere(B, part, sp, seed);
        break;
    }
  }
}

Matrix3d rot_z(double yaw) { return Eigen::AngleAxisd(yaw, Vector3d::UnitZ()).toRotationMatrix(); }

// A random floor-standing prop, a few tens of centimetres to ~1.6 m tall, at (x, y).
Prop random_distractor(Rng& rng, double x, double y) {
  Prop prop;
  Part p;
  p.color = prop_color(rng);
  const int kind = rng.integer(0, 5);
  const double yaw = rng.uniform(0, M_PI);
  p.R = rot_z(yaw);
  p.bottom = false;
  if (kind <= 1) {  // box or crate, sometimes with a second box on top
    p.shape = Shape::kBox;
    p.half = Vector3d(rng.uniform(0.18, 0.45), rng.uniform(0.18, 0.45), rng.uniform(0.2, 0.6));
    p.center = Vector3d(x, y, p.half.z());
    p.pattern = kind == 0 ? Pattern::kCrate : Pattern::kPlain;
    if (p.pattern == Pattern::kCrate) p.color = Vector3d(0.62, 0.45, 0.26) * rng.uniform(0.8, 1.1);
    prop.parts.push_back(p);
    if (rng.uniform() < 0.5) {
      Part q = p;
      q.R = rot_z(yaw + rng.uniform(-0.5, 0.5));
      q.half = Vector3d(p.half.x() * rng.uniform(0.5, 0.8), p.half.y() * rng.uniform(0.5, 0.8), rng.uniform(0.12, 0.3));
      q.center = Vector3d(x, y, 2 * p.half.z() + q.half.z());
      q.color = prop_color(rng);
      q.pattern = Pattern::kPlain;
      prop.parts.push_back(q);
    }
  } else if (kind == 2) {  // barrel / drum
    p.shape = Shape::kCylinder;
    const double r = rng.uniform(0.2, 0.35);
    p.half = Vector3d(r, r, rng.uniform(0.5, 1.1));
    p.center = Vector3d(x, y, 0);
    p.pattern = Pattern::kBands;
    prop.parts.push_back(p);
  } else if (kind == 3) {  // traffic cone on a square base
    p.shape = Shape::kCone;
    const double r = rng.uniform(0.18, 0.3);
    p.half = Vector3d(r, r, rng.uniform(0.5, 0.9));
    p.center = Vector3d(x, y, 0.03);
    p.pattern = Pattern::kStripes;
    p.color = hsv(rng.uniform(0.15, 0.9), 0.8, 0.85);
    Part base;
    base.shape = Shape::kBox;
    base.R = p.R;
    base.half = Vector3d(r + 0.05, r + 0.05, 0.015);
    base.center = Vector3d(x, y, 0.015);
    base.color = Vector3d(0.12, 0.12, 0.13);
    base.bottom = false;
    prop.parts.push_back(base);
    prop.parts.push_back(p);
  } else if (kind == 4) {  // ball on a pedestal
    const double r = rng.uniform(0.2, 0.35), hp = rng.uniform(0.3, 0.8);
    Part ped;
    ped.shape = Shape::kCylinder;
    ped.R = p.R;
    ped.half = Vector3d(0.12, 0.12, hp);
    ped.center = Vector3d(x, y, 0);
    ped.color = Vector3d(0.3, 0.3, 0.32);
    ped.bottom = false;
    ped.top = false;
    p.shape = Shape::kSphere;
    p.half = Vector3d::Constant(r);
    p.center = Vector3d(x, y, hp + r);
    p.pattern = Pattern::kSegments;
    prop.parts.push_back(ped);
    prop.parts.push_back(p);
  } else {  // plant-like: a pot (cylinder) with a green sphere on top
    const double r = rng.uniform(0.16, 0.26), hp = rng.uniform(0.3, 0.5);
    Part pot;
    pot.shape = Shape::kCylinder;
    pot.R = p.R;
    pot.half = Vector3d(r, r, hp);
    pot.center = Vector3d(x, y, 0);
    pot.color = hsv(rng.uniform(0.05, 0.1), 0.6, 0.55);  // terracotta, dim: not gate-like
    pot.bottom = false;
    pot.pattern = Pattern::kBands;
    p.shape = Shape::kSphere;
    p.half = Vector3d::Constant(r * rng.uniform(1.5, 2.0));
    p.center = Vector3d(x, y, hp + 0.8 * p.half.x());
    p.color = hsv(rng.uniform(0.25, 0.38), 0.7, rng.uniform(0.35, 0.6));
    prop.parts.push_back(pot);
    prop.parts.push_back(p);
  }
  return prop;
}

// A random obstacle of the long courses: pillars, boxes, hanging and leaning shapes.
Prop random_obstacle(Rng& rng, double x, double y) {
  Prop prop;
  Part p;
  p.color = prop_color(rng);
  p.bottom = false;
  const int kind = rng.integer(0, 5);
  const double yaw = rng.uniform(0, M_PI);
  p.R = rot_z(yaw);
  if (kind <= 1) {  // floor-to-ceiling pillar, round or square
    if (kind == 0) {
      p.shape = Shape::kCylinder;
      const double r = rng.uniform(0.12, 0.22);
      p.half = Vector3d(r, r, kRoomH);
      p.center = Vector3d(x, y, 0);
      p.pattern = Pattern::kBands;
    } else {
      p.shape = Shape::kBox;
      const double a = rng.uniform(0.12, 0.22);
      p.half = Vector3d(a, a, kRoomH / 2);
      p.center = Vector3d(x, y, kRoomH / 2);
    }
    p.top = false;
    prop.parts.push_back(p);
  } else if (kind == 2) {  // stack of boxes
    p.shape = Shape::kBox;
    p.half = Vector3d(rng.uniform(0.2, 0.4), rng.uniform(0.2, 0.4), rng.uniform(0.25, 0.45));
    p.center = Vector3d(x, y, p.half.z());
    p.pattern = Pattern::kCrate;
    p.color = Vector3d(0.6, 0.44, 0.25) * rng.uniform(0.8, 1.1);
    prop.parts.push_back(p);
    Part q = p;
    q.R = rot_z(yaw + rng.uniform(-0.6, 0.6));
    q.half = Vector3d(p.half.x() * 0.8, p.half.y() * 0.8, rng.uniform(0.2, 0.35));
    q.center = Vector3d(x, y, 2 * p.half.z() + q.half.z());
    q.color = prop_color(rng);
    q.pattern = Pattern::kPlain;
    prop.parts.push_back(q);
  } else if (kind == 3) {  // hanging box or ball on a rod from the ceiling
    const double bottom = rng.uniform(2.0, 2.4);
    Part rod;
    rod.shape = Shape::kCylinder;
    rod.R = p.R;
    rod.color = Vector3d(0.2, 0.2, 0.22);
    rod.bottom = rod.top = false;
    if (rng.uniform() < 0.5) {
      p.shape = Shape::kBox;
      p.half = Vector3d(rng.uniform(0.2, 0.4), rng.uniform(0.2, 0.4), rng.uniform(0.12, 0.25));
      p.center = Vector3d(x, y, bottom + p.half.z());
    } else {
      p.shape = Shape::kSphere;
      p.half = Vector3d::Constant(rng.uniform(0.18, 0.3));
      p.center = Vector3d(x, y, bottom + p.half.x());
      p.pattern = Pattern::kSegments;
    }
    p.bottom = true;
    const double top = p.shape == Shape::kBox ? p.center.z() + p.half.z() : p.center.z() + 0.9 * p.half.x();
    rod.half = Vector3d(0.02, 0.02, kRoomH - top);
    rod.center = Vector3d(x, y, top);
    prop.parts.push_back(p);
    prop.parts.push_back(rod);
  } else if (kind == 4) {  // leaning slab: a board tilted about a horizontal axis
    p.shape = Shape::kBox;
    p.half = Vector3d(0.04, rng.uniform(0.3, 0.5), rng.uniform(0.8, 1.1));
    p.R =
        rot_z(yaw) *
        Eigen::AngleAxisd(rng.uniform(0.2, 0.4) * (rng.uniform() < 0.5 ? -1 : 1), Vector3d::UnitY()).toRotationMatrix();
    p.bottom = true;
    p.center = Vector3d(x, y, 0);
    p.center.z() -= p.aabb().min().z() - 0.005;  // lowest corner on the floor
    prop.parts.push_back(p);
  } else {  // tall cone or ball on a pedestal
    Prop d = random_distractor(rng, x, y);
    return d;
  }
  return prop;
}

// ---------------------------------------------------------------------------------------------------------
// Clearance between the route and props (geometry, not Gaussians).

double point_box_distance(const Vector3d& p, const Eigen::AlignedBox3d& b) {
  return (p - p.cwiseMax(b.min()).cwiseMin(b.max())).norm();
}

// Distance from segment [a, b] to a box: convex in the segment parameter, so a ternary search finds it.
double segment_box_distance(const Vector3d& a, const Vector3d& b, const Eigen::AlignedBox3d& box) {
  double lo = 0, hi = 1;
  for (int it = 0; it < 60; ++it) {
    const double m1 = lo + (hi - lo) / 3, m2 = hi - (hi - lo) / 3;
    if (point_box_distance(a + m1 * (b - a), box) < point_box_distance(a + m2 * (b - a), box))
      hi = m2;
    else
      lo = m1;
  }
  return point_box_distance(a + 0.5 * (lo + hi) * (b - a), box);
}

double route_box_distance(const std::vector<Vector3d>& route, const Eigen::AlignedBox3d& box) {
  double d = 1e9;
  for (std::size_t i = 0; i + 1 < route.size(); ++i) d = std::min(d, segment_box_distance(route[i], route[i + 1], box));
  if (route.size() == 1) d = point_box_distance(route[0], box);
  return d;
}

// Whether every Gaussian from index `first` on keeps its 3-sigma extent `clearance` away from the route.
bool gaussians_clear(const GaussianCloud& c, std::size_t first, const std::vector<Vector3d>& route, double clearance) {
  if (clearance <= 0) return true;
  for (std::size_t i = first; i < c.size(); ++i) {
    const Vector3d m = c.means[i].cast<double>();
    const double reach = 3.0 * double(c.scale(i).maxCoeff());
    if (route_box_distance(route, Eigen::AlignedBox3d(m, m)) - reach < clearance) return false;
  }
  return true;
}

// Drops the Gaussians from index `first` on.
void truncate(GaussianCloud* c, std::size_t first) {
  c->means.resize(first);
  c->log_scales.resize(first);
  c->rotations.resize(first);
  c->opacity_logits.resize(first);
  c->normals.resize(std::min(c->normals.size(), first));
  c->sh.resize(first * std::size_t(c->num_sh_coeffs()) * 3);
}

double box_box_gap(const Eigen::AlignedBox3d& a, const Eigen::AlignedBox3d& b) {
  const Vector3d gap = (a.min() - b.max()).cwiseMax(b.min() - a.max()).cwiseMax(0.0);
  return gap.norm();
}

// The gate as props: four bars and two legs with feet, in the gate's frame (normal = R.col(0)).
Prop make_gate(const GateSpec& g) {
  Prop prop;
  const Matrix3d R = rot_z(g.yaw);
  const double o = g.opening, w = g.frame_width, d = kGateDepth;
  const Vector3d c = g.center_W;
  const Vector3d orange(1.0, 0.42, 0.05), dark(0.15, 0.15, 0.16);
  auto add = [&](const Vector3d& local_center, const Vector3d& half, const Vector3d& color, bool top, bool bottom) {
    Part p;
    p.shape = Shape::kBox;
    p.R = R;
    p.center = c + R * local_center;
    p.half = half;
    p.color = color;
    p.top = top;
    p.bottom = bottom;
    prop.parts.push_back(p);
  };
  const double zb = c.z() - o / 2 - w;  // underside of the bottom bar
  add({0, 0, o / 2 + w / 2}, {d / 2, o / 2 + w, w / 2}, orange, true, true);
  add({0, 0, -(o / 2 + w / 2)}, {d / 2, o / 2 + w, w / 2}, orange, true, true);
  for (int s : {-1, 1}) {
    add({0, s * (o / 2 + w / 2), 0}, {d / 2, w / 2, o / 2}, orange, false, false);
    if (zb > 0.05) {
      add({0, s * (o / 2 + w / 2), -(o / 2 + w) - (zb - 0.03) / 2}, {0.04, 0.04, (zb - 0.03) / 2}, orange * 0.8, false,
          false);
      Part foot;
      foot.shape = Shape::kBox;
      foot.R = R;
      foot.center = Vector3d(c.x(), c.y(), 0.015) + R * Vector3d(0, s * (o / 2 + w / 2), 0);
      foot.half = Vector3d(0.2, 0.08, 0.015);
      foot.color = dark;
      foot.bottom = false;
      prop.parts.push_back(foot);
    }
  }
  return prop;
}

// ---------------------------------------------------------------------------------------------------------
// The room's textures.

struct Rect2 {
  double u0, u1, v0, v1;
  Vector3d color;
  int pattern;  // 0 plain, 1 horizontal bands, 2 disc, 3 window
  bool contains(double u, double v) const { return u >= u0 && u <= u1 && v >= v0 && v <= v1; }
};

struct RoomTexture {
  std::array<std::vector<Rect2>, 4> wall_art;  // walls: 0 = +y, 1 = -y, 2 = +x (far), 3 = -x (back)
  std::vector<Rect2> floor_marks;
  std::array<Vector3d, 4> wall_color, accent;

  explicit RoomTexture(std::uint64_t seed) {
    Rng rng(seed);
    wall_color = {Vector3d(0.50, 0.60, 0.74), Vector3d(0.55, 0.68, 0.52), Vector3d(0.80, 0.68, 0.45),
                  Vector3d(0.66, 0.56, 0.68)};
    accent = {Vector3d(0.15, 0.25, 0.55), Vector3d(0.15, 0.4, 0.2), Vector3d(0.5, 0.3, 0.12), Vector3d(0.4, 0.2, 0.45)};
    // Long walls: posters every ~2.2 m with random sizes and colours; u runs along +x.
    for (int w = 0; w < 2; ++w) {
      for (double u = kRoomMinX + 0.6 + rng.uniform(0, 0.8); u < kRoomMaxX - 1.2; u += rng.uniform(1.8, 2.8)) {
        const double width = rng.uniform(0.5, 1.3), height = rng.uniform(0.5, 0.95), zc = rng.uniform(1.55, 2.05);
        wall_art[w].push_back(
            {u, u + width, zc - height / 2, zc + height / 2, hsv(rng.uniform(), 0.75, 0.85), rng.integer(0, 2)});
      }
    }
    // Far wall (u = y): a wide window and a poster; back wall: a door and a poster.
    wall_art[2].push_back({-1.6, 1.4, 1.1, 2.4, Vector3d(0.62, 0.78, 0.95), 3});
    wall_art[2].push_back({1.9, 2.6, 1.4, 2.1, hsv(rng.uniform(), 0.7, 0.85), 1});
    wall_art[2].push_back({-2.7, -2.0, 0.0, 2.05, Vector3d(0.38, 0.25, 0.16), 0});  // door
    wall_art[3].push_back({1.2, 2.1, 0.0, 2.05, Vector3d(0.38, 0.25, 0.16), 0});    // door
    wall_art[3].push_back({-2.2, -0.8, 1.3, 2.1, hsv(rng.uniform(), 0.7, 0.85), 2});
    // Floor: a few coloured mats and the two safety lines along the long walls (u = x, v = y).
    for (int i = 0; i < 4; ++i) {
      const double x = rng.uniform(-1.0, 12.0), y = rng.uniform(-2.4, 1.4);
      floor_marks.push_back(
          {x, x + rng.uniform(0.8, 1.6), y, y + rng.uniform(0.6, 1.0), hsv(rng.uniform(), 0.5, 0.55), 0});
    }
    floor_marks.push_back({kRoomMinX + 0.3, kRoomMaxX - 0.3, 2.55, 2.63, Vector3d(0.9, 0.8, 0.1), 0});
    floor_marks.push_back({kRoomMinX + 0.3, kRoomMaxX - 0.3, -2.63, -2.55, Vector3d(0.9, 0.8, 0.1), 0});
  }

  static Vector3d art_color(const Rect2& r, double u, double v) {
    const double border = 0.04;
    if (r.pattern == 3) {  // window: sky gradient behind mullions
      const double fu = (u - r.u0) / (r.u1 - r.u0), fv = (v - r.v0) / (r.v1 - r.v0);
      if (std::min({u - r.u0, r.u1 - u, v - r.v0, r.v1 - v}) < 0.06 || std::fabs(frac(fu * 3) - 0.5) > 0.47 ||
          std::fabs(fv - 0.5) < 0.015)
        return Vector3d(0.92, 0.92, 0.9);
      return r.color * (0.85 + 0.25 * fv) + Vector3d(0.05, 0.05, 0.0) * (1 - fu);
    }
    if (r.pattern == 0) return r.color;
    if (std::min({u - r.u0, r.u1 - u, v - r.v0, r.v1 - v}) < border) return Vector3d(0.95, 0.95, 0.93);
    if (r.pattern == 1)
      return frac((v - r.v0) / 0.12) < 0.5 ? r.color : Vector3d(r.color.z(), r.color.x(), r.color.y());
    const double cu = 0.5 * (r.u0 + r.u1), cv = 0.5 * (r.v0 + r.v1);
    const double rad = 0.35 * std::min(r.u1 - r.u0, r.v1 - r.v0);
    return std::hypot(u - cu, v - cv) < rad ? Vector3d(0.95, 0.9, 0.3) : r.color;
  }

  // Corner darkening, from distances to the room's edges.
  static double occlusion(double d) { return 1.0 - 0.3 * std::exp(-d / 0.25); }

  Vector3d floor(double x, double y) const {
    const double tile = 0.6;
    const double ix = std::floor(x / tile), iy = std::floor(y / tile);
    const bool dark = (std::int64_t(ix) + std::int64_t(iy)) & 1;
    Vector3d c = dark ? Vector3d(0.42, 0.40, 0.38) : Vector3d(0.68, 0.64, 0.57);
    c *= 0.9 + 0.2 * hash01(std::int64_t(ix), std::int64_t(iy), kRoomSeed + 5);
    for (const auto& m : floor_marks)
      if (m.contains(x, y)) c = m.color * (dark ? 0.85 : 1.0);
    const double gu = frac(x / tile), gv = frac(y / tile);
    if (std::min({gu, 1 - gu, gv, 1 - gv}) * tile < 0.02) c = Vector3d(0.28, 0.28, 0.27);
    c *= 0.85 + 0.3 * fbm(2.5 * x, 2.5 * y, kRoomSeed + 7);
    const double d = std::min({x - kRoomMinX, kRoomMaxX - x, y - kRoomMinY, kRoomMaxY - y});
    return c * occlusion(d);
  }

  // u along the wall, z up; d_edge = distance to the nearest vertical corner.
  Vector3d wall(int w, double u, double z, double d_edge) const {
    Vector3d c = wall_color[w];
    if (z < 0.15)
      c = Vector3d(0.17, 0.15, 0.14);
    else if (z < 0.92) {
      c *= 0.75;
      if (frac(u / 0.3) < 0.08) c *= 0.8;  // boards
    } else if (z < 1.0) {
      c = Vector3d(0.9, 0.9, 0.87);  // rail
    } else if (frac(u / 1.2) < 0.03) {
      c *= 0.8;  // panel seams
    }
    if (z > 2.35 && z < 2.5) c = accent[w];                                        // a band along every wall
    if (w < 2 && z >= 0.15 && frac((u - kRoomMinX) / 4.0) * 4.0 < 0.3) c *= 0.72;  // pilasters every 4 m
    for (const auto& r : wall_art[w])
      if (r.contains(u, z)) c = art_color(r, u, z);
    c *= 0.88 + 0.24 * fbm(3.0 * u + 31.0 * w, 3.0 * z, kRoomSeed + 11);
    return c * occlusion(std::min({d_edge, z, kRoomH - z}));
  }

  Vector3d ceiling(double x, double y) const {
    Vector3d c(0.84, 0.84, 0.82);
    const double gu = frac(x / 0.6), gv = frac(y / 0.6);
    if (std::min({gu, 1 - gu, gv, 1 - gv}) < 0.05) c = Vector3d(0.68, 0.68, 0.67);
    // Light panels on a 3 m x 2.4 m grid.
    const double lx = frac((x - kRoomMinX - 0.9) / 3.0) * 3.0, ly = frac((y + 1.5) / 2.4) * 2.4;
    if (lx < 1.2 && ly < 0.6) c = Vector3d(1.0, 0.98, 0.92);
    c *= 0.92 + 0.16 * fbm(2.0 * x, 2.0 * y, kRoomSeed + 13);
    const double d = std::min({x - kRoomMinX, kRoomMaxX - x, y - kRoomMinY, kRoomMaxY - y});
    return c * occlusion(d);
  }
};

void emit_room(Builder& B, const RoomTexture& tex, double sp) {
  const double Lx = kRoomMaxX - kRoomMinX, Ly = kRoomMaxY - kRoomMinY;
  const Vector3d X = Vector3d::UnitX(), Y = Vector3d::UnitY(), Z = Vector3d::UnitZ();
  B.rect(
      {kRoomMinX, kRoomMinY, 0}, X, Y, Lx, Ly, sp,
      [&](double, double, const Vector3d& p) -> Vector3d { return tex.floor(p.x(), p.y()); }, 0.3);
  B.rect({kRoomMinX, kRoomMinY, kRoomH}, X, Y, Lx, Ly, sp,
         [&](double, double, const Vector3d& p) -> Vector3d { return tex.ceiling(p.x(), p.y()); });
  // Long walls (u = x), then the end walls (u = y); each wall its own shade of the key light.
  B.rect({kRoomMinX, kRoomMaxY, 0}, X, Z, Lx, kRoomH, sp, [&](double, double, const Vector3d& p) -> Vector3d {
    return 0.95 * tex.wall(0, p.x(), p.z(), std::min(p.x() - kRoomMinX, kRoomMaxX - p.x()));
  });
  B.rect({kRoomMinX, kRoomMinY, 0}, X, Z, Lx, kRoomH, sp, [&](double, double, const Vector3d& p) -> Vector3d {
    return 0.85 * tex.wall(1, p.x(), p.z(), std::min(p.x() - kRoomMinX, kRoomMaxX - p.x()));
  });
  B.rect({kRoomMaxX, kRoomMinY, 0}, Y, Z, Ly, kRoomH, sp, [&](double, double, const Vector3d& p) -> Vector3d {
    return tex.wall(2, p.y(), p.z(), std::min(p.y() - kRoomMinY, kRoomMaxY - p.y()));
  });
  B.rect({kRoomMinX, kRoomMinY, 0}, Y, Z, Ly, kRoomH, sp, [&](double, double, const Vector3d& p) -> Vector3d {
    return 0.9 * tex.wall(3, p.y(), p.z(), std::min(p.y() - kRoomMinY, kRoomMaxY - p.y()));
  });
}

// Margin for the props' Gaussian extents beyond their geometric surfaces (~2.1 spacings at the edges). It covers
// the canonical layouts (seed 1) at the default size; where a coarser spacing reaches farther, emit_props_clear
// drops the prop.
constexpr double kExtentMargin = 0.15;

// Places props by rejection sampling: inside the room, clear of the route by `min_clear` (and, when
// max_clear > 0, no farther than it), of the gate by 0.4 m and of each other by 0.15 m.
void place_props(Rng& rng, int count, double x0, double x1, double min_clear, double max_clear,
                 const std::vector<Vector3d>& route, const std::vector<Eigen::AlignedBox3d>& keep_out,
                 const std::function<Prop(Rng&, double, double)>& make, std::vector<Prop>* props) {
  const Eigen::AlignedBox3d room(Vector3d(kRoomMinX + 0.05, kRoomMinY + 0.05, -0.01),
                                 Vector3d(kRoomMaxX - 0.05, kRoomMaxY - 0.05, kRoomH + 0.01));
  for (int placed = 0, attempts = 0; placed < count && attempts < 400 * count; ++attempts) {
    const double x = rng.uniform(x0, x1), y = rng.uniform(kRoomMinY + 0.3, kRoomMaxY - 0.3);
    Prop prop = make(rng, x, y);
    const Eigen::AlignedBox3d box = prop.aabb();
    if (!room.contains(box)) continue;
    const double d = route_box_distance(route, box);
    if (d < min_clear || (max_clear > 0 && d > max_clear)) continue;
    bool ok = true;
    for (const auto& k : keep_out) ok = ok && box_box_gap(box, k) >= 0.4;
    for (const auto& q : *props) ok = ok && box_box_gap(box, q.aabb()) >= 0.15;
    if (!ok) continue;
    prop.route_clearance = min_clear - kExtentMargin;
    props->push_back(std::move(prop));
    ++placed;
  }
}

}  // namespace

SynthScene synthesize_scene(const std::string& name, const SynthOptions& options) {
  const SceneRecipe& recipe = named_scene(name);
  if (options.target_gaussians < kMinTarget || options.target_gaussians > kMaxTarget)
    throw Error("scene synthesis: target_gaussians must be in [" + std::to_string(kMinTarget) + ", " +
                std::to_string(kMaxTarget) + "], got " + std::to_string(options.target_gaussians));
  if (options.sh_degree < 0 || options.sh_degree > 3)
    throw Error("scene synthesis: sh_degree must be 0..3, got " + std::to_string(options.sh_degree));

  SynthScene out;
  SceneSpec& spec = out.spec;
  spec.name = recipe.name;
  spec.splat_path = recipe.name + ".ply";
  spec.bounds_W = Eigen::AlignedBox3d(Vector3d(kRoomMinX + 0.5, kRoomMinY + 0.5, 0.3),
                                      Vector3d(kRoomMaxX - 0.5, kRoomMaxY - 0.5, kRoomH - 0.3));
  spec.start_W = recipe.start_W;
  spec.start_yaw = 0.0;
  spec.waypoints_W = recipe.waypoints_W;
  spec.goal_W = recipe.goal_W;
  GateSpec gate;
  gate.center_W = recipe.gate_W;
  gate.yaw = 0.0;
  gate.opening = kGateOpening;
  gate.frame_width = kGateBar;
  spec.gate = gate;
  spec.camera = PinholeCamera::paper_drone(64, 36);
  // Each named scene has its own layout; the option's seed varies it (seed 1, the default, is the canonical one).
  const std::uint64_t seed = std::uint64_t(recipe.layout_seed) * 1000003ULL + std::uint64_t(options.seed);
  spec.seed = options.seed;

  // Layout (independent of the Gaussian count).
  const std::vector<Vector3d> spec_route = spec.route_W();  // start, waypoints, goal: what the clearance promises
  std::vector<Vector3d> route = spec_route;
  route.insert(route.end(), recipe.keep_clear_W.begin(), recipe.keep_clear_W.end());
  const Prop gate_prop = make_gate(gate);
  const std::vector<Eigen::AlignedBox3d> keep_out{gate_prop.aabb()};
  std::vector<Prop> props;
  Rng layout(mix64(seed));
  if (!recipe.long_course) {
    place_props(layout, 12, kRoomMinX + 0.3, kRoomMaxX - 0.3, 0.6 + kExtentMargin, 0.0, route, keep_out,
                random_distractor, &props);
  } else {
    const double x0 = recipe.gate_W.x() + 0.8;
    // Obstacles close to the route (it weaves past them), then a few farther ones.
    place_props(layout, 9, x0, kRoomMaxX - 0.5, 0.5 + kExtentMargin + 0.05, 1.3, route, keep_out, random_obstacle,
                &props);
    place_props(layout, 4, x0, kRoomMaxX - 0.3, 0.5 + kExtentMargin + 0.05, 0.0, route, keep_out, random_obstacle,
                &props);
    // A few distractors before the gate, away from the approach.
    place_props(layout, 5, kRoomMinX + 0.3, recipe.gate_W.x() - 0.5, 0.6 + kExtentMargin, 0.0, route, keep_out,
                random_distractor, &props);
  }

  const RoomTexture tex(kRoomSeed);
  auto build = [&](double sp, GaussianCloud* cloud) {
    Builder B(cloud, mix64(seed ^ 0xa11ce));
    emit_room(B, tex, sp);
    // Props are denser than the walls (they are small and near); the gate densest, at most 2.5 cm at any size
    // (its bars are 0.55 m from the gate centre, so their 3-sigma extent must stay small).
    const double sp_gate = std::min(0.025, sp / 2);
    B.set_footprint(0.6, 0.3);
    emit_prop(B, gate_prop, sp_gate, seed + 3);
    B.set_footprint(0.8, 0.4);
    for (std::size_t i = 0; i < props.size(); ++i) {
      const std::size_t first = cloud ? cloud->size() : 0;
      emit_prop(B, props[i], sp / 1.5, seed + 100 + i);
      // The clearance promised to the route holds for the Gaussians themselves, whatever the spacing: a prop
      // whose 3-sigma extent reaches closer is dropped (other seeds' layouts at the default size, coarse sizes).
      if (cloud && !gaussians_clear(*cloud, first, spec_route, props[i].route_clearance)) truncate(cloud, first);
    }
    return B.count();
  };
  // Size the surface spacing to the target: counts scale ~ 1 / spacing^2.
  double sp = std::sqrt(330.0 / options.target_gaussians);
  for (int it = 0; it < 3; ++it) sp *= std::sqrt(double(build(sp, nullptr)) / options.target_gaussians);

  out.cloud.sh_degree = options.sh_degree;
  const std::size_t n = build(sp, nullptr);
  out.cloud.means.reserve(n);
  out.cloud.log_scales.reserve(n);
  out.cloud.rotations.reserve(n);
  out.cloud.opacity_logits.reserve(n);
  out.cloud.normals.reserve(n);
  out.cloud.sh.reserve(n * out.cloud.num_sh_coeffs() * 3);
  build(sp, &out.cloud);
  return out;
}

std::string write_scene(const SynthScene& scene, const std::string& dir) {
  if (scene.spec.name.empty()) throw Error("write_scene: the scene has no name");
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error("write_scene: cannot create directory '" + dir + "': " + ec.message());
  const fs::path final_dir = fs::absolute(dir);
  // Write both files into a private folder beside the targets, then rename them into place, PLY first: a
  // reader that finds the YAML also finds its complete PLY, and concurrent writers never share a temp file.
  const fs::path tmp_dir = temp_path_beside((final_dir / scene.spec.name).string());
  fs::create_directories(tmp_dir, ec);
  if (ec) throw Error("write_scene: cannot create directory '" + tmp_dir.string() + "': " + ec.message());
  const std::string ply_name = scene.spec.name + ".ply", yaml_name = scene.spec.name + ".yaml";
  try {
    write_ply((tmp_dir / ply_name).string(), scene.cloud);
    SceneSpec spec = scene.spec;
    spec.splat_path = (tmp_dir / ply_name).string();  // saved relative to the YAML: "<name>.ply"
    spec.save((tmp_dir / yaml_name).string());
    fs::rename(tmp_dir / ply_name, final_dir / ply_name);
    fs::rename(tmp_dir / yaml_name, final_dir / yaml_name);
  } catch (const fs::filesystem_error& e) {
    fs::remove_all(tmp_dir, ec);
    throw Error("write_scene: " + std::string(e.what()));
  } catch (...) {
    fs::remove_all(tmp_dir, ec);
    throw;
  }
  fs::remove_all(tmp_dir, ec);
  return (final_dir / yaml_name).string();
}

std::string resolve_scene(const std::string& name_or_yaml, const std::string& cache_dir) {
  auto ends_with = [&](const std::string& suffix) {
    return name_or_yaml.size() >= suffix.size() &&
           name_or_yaml.compare(name_or_yaml.size() - suffix.size(), suffix.size(), suffix) == 0;
  };
  std::error_code ec;
  if (ends_with(".yaml") || ends_with(".yml") || fs::is_regular_file(name_or_yaml, ec)) return name_or_yaml;
  named_scene(name_or_yaml);  // throws for an unknown name, listing the names
  std::string dir = cache_dir;
  if (dir.empty()) {
    const char* env = std::getenv("GRADNAV_SCENE_DIR");
    dir = (env && *env) ? env : "scenes";
  }
  const fs::path yaml = fs::path(dir) / (name_or_yaml + ".yaml");
  if (fs::is_regular_file(yaml, ec) && fs::is_regular_file(fs::path(dir) / (name_or_yaml + ".ply"), ec))
    return yaml.string();
  write_scene(synthesize_scene(name_or_yaml), dir);
  return yaml.string();
}

}  // namespace gradnav
