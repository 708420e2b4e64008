#include "render/rasterizer.h"

#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numeric>

#include "render/error.h"

namespace gradnav {

namespace {

constexpr int kTile = 16;                  // tile side, pixels (3DGS)
constexpr float kLowPass = 0.3f;           // EWA dilation, pixels^2 (3DGS)
constexpr float kAlphaMax = 0.99f;         // alpha clamp (3DGS)
constexpr float kAlphaMin = 1.0f / 255.0f; // contributions below are skipped (3DGS)
constexpr float kTransmittanceMin = 1e-4f; // early stop (3DGS)
constexpr int kChunk = 128;                // Gaussians per spatial chunk for frustum culling

// Real SH basis constants (Kerbl et al. 2023, as in the reference CUDA rasterizer).
constexpr float kC1 = 0.4886025119029199f;
constexpr float kC2[5] = {1.0925484305920792f, -1.0925484305920792f, 0.31539156525252005f, -1.0925484305920792f,
                          0.5462742152960396f};
constexpr float kC3[7] = {-0.5900435899266435f, 2.890611442640554f,  -0.4570457994644658f, 0.3731763325901154f,
                          -0.4570457994644658f, 1.445305721320277f, -0.5900435899266435f};

// Spreads the low 21 bits of v to every third bit (Morton code helper).
std::uint64_t spread3(std::uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}

// One Gaussian after projection into a camera.
struct Splat2D {
  float u, v;           // centre, continuous pixel coordinates
  float ca, cb, cc;     // conic (inverse 2D covariance): power = -0.5 (ca dx^2 + cc dy^2) - cb dx dy
  float opacity;
  float depth;          // z_C, m
  float r, g, b;
  std::int16_t x0, y0, x1, y1;  // pixel rectangle [x0, x1) x [y0, y1) where alpha can reach 1/255
};

// N floats / ints in one value: GCC's vector extensions, compiled to AVX-512/AVX2/SSE registers as the target
// allows, so the kernels below need no intrinsics.
template <int N>
struct Lanes {
  typedef float f __attribute__((vector_size(4 * N)));
  typedef std::int32_t i __attribute__((vector_size(4 * N)));
};
static_assert(kTile % 8 == 0, "tiles are composited in half rows of 8 pixels");

// exp(x) on N lanes, branch-free: 2^(x log2 e) split into integer and fraction, a degree-6 polynomial for
// 2^f (relative error < 1e-5), the exponent assembled in the float's bits (floor by truncation and a
// correction, valid for any sign). Inputs are clamped at -30: exp(-30) * opacity is far below the 1/255
// cut, so results are unchanged, and no lane ever produces a denormal (denormal arithmetic in masked-off
// lanes cost ~8x the whole kernel).
template <int N>
inline typename Lanes<N>::f fast_exp_lanes(typename Lanes<N>::f x) {
  using vf = typename Lanes<N>::f;
  using vi = typename Lanes<N>::i;
  x = x < -30.0f ? vf{} - 30.0f : x;
  const vf t = x * 1.44269504088896341f;
  vi i = __builtin_convertvector(t, vi);
  i += (__builtin_convertvector(i, vf) > t);  // comparisons give -1 where true: truncation rounded up
  const vf f = t - __builtin_convertvector(i, vf);
  vf p = f * 1.535336188319500e-4f + 1.339887440266574e-3f;
  p = p * f + 9.618437357674640e-3f;
  p = p * f + 5.550332471162809e-2f;
  p = p * f + 2.402264791363012e-1f;
  p = p * f + 6.931472028550421e-1f;
  p = p * f + 1.0f;
  vi bits;
  std::memcpy(&bits, &p, sizeof bits);
  bits += i << 23;
  vf r;
  std::memcpy(&r, &bits, sizeof r);
  return r;
}

template <typename V>
inline V load_lanes(const float* p) {
  V v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
template <typename V>
inline void store_lanes(float* p, const V& v) {
  std::memcpy(p, &v, sizeof v);
}

// Composites the splats items[0..n) (depth order) into 8 consecutive pixels of one row, whose first pixel
// centre is (x_first, y_centre), with the 3DGS rules; the transmittance and the sums stay in registers.
// Outputs the final transmittance T and the weighted sums of r, g, b and depth per pixel.
inline void composite_half_row(const Splat2D* splats, const std::uint32_t* items, std::uint32_t n, float x_first,
                        float y_centre, float* T_out, float* R_out, float* G_out, float* B_out, float* D_out) {
  using vf = Lanes<8>::f;
  using vi = Lanes<8>::i;
  const vf xs = x_first + vf{0, 1, 2, 3, 4, 5, 6, 7};
  vf T = vf{} + 1.0f, R{}, G{}, B{}, D{};
  vi done{};  // -1 where the pixel stopped
  for (std::uint32_t k = 0; k < n; ++k) {
    const Splat2D& g = splats[items[k]];
    const float dy = y_centre - g.v;
    const vf dx = xs - g.u;
    const vf power = (-0.5f * g.cc * dy * dy) - (0.5f * g.ca) * dx * dx - (g.cb * dy) * dx;
    vf a = g.opacity * fast_exp_lanes<8>(power);
    a = a < kAlphaMax ? a : vf{} + kAlphaMax;
    const vi valid = ~done & (a >= kAlphaMin);  // power <= 0 always: the conic is positive definite
    const vf test_T = T * (1.0f - a);
    const vi stop = valid & (test_T < kTransmittanceMin);
    const vi add = valid & ~stop;
    const vf w = add ? a * T : vf{};
    R += g.r * w;
    G += g.g * w;
    B += g.b * w;
    D += g.depth * w;
    T = add ? test_T : T;
    done |= stop;
    if ((k & 7) == 7) {  // every 8 splats: stop when all 8 pixels have
      int all = -1;
      for (int l = 0; l < 8; ++l) all &= done[l];
      if (all) break;
    }
  }
  store_lanes(T_out, T);
  store_lanes(R_out, R);
  store_lanes(G_out, G);
  store_lanes(B_out, B);
  store_lanes(D_out, D);
}

// Per-thread scratch, reused across cameras.
struct Scratch {
  std::vector<Splat2D> splats, sorted;
  std::vector<std::uint32_t> keys, order, tmp_keys, tmp_order;
  std::vector<std::uint32_t> tile_count, tile_offset, tile_items, half_items;
};

}  // namespace

Eigen::Vector3f eval_sh_color(int degree, const float* sh, const Eigen::Vector3f& dir) {
  const float x = dir.x(), y = dir.y(), z = dir.z();
  float basis[16];
  basis[0] = float(kSH_C0);
  int K = 1;
  if (degree >= 1) {
    basis[1] = -kC1 * y;
    basis[2] = kC1 * z;
    basis[3] = -kC1 * x;
    K = 4;
  }
  if (degree >= 2) {
    const float xx = x * x, yy = y * y, zz = z * z, xy = x * y, yz = y * z, xz = x * z;
    basis[4] = kC2[0] * xy;
    basis[5] = kC2[1] * yz;
    basis[6] = kC2[2] * (2.0f * zz - xx - yy);
    basis[7] = kC2[3] * xz;
    basis[8] = kC2[4] * (xx - yy);
    K = 9;
    if (degree >= 3) {
      basis[9] = kC3[0] * y * (3.0f * xx - yy);
      basis[10] = kC3[1] * xy * z;
      basis[11] = kC3[2] * y * (4.0f * zz - xx - yy);
      basis[12] = kC3[3] * z * (2.0f * zz - 3.0f * xx - 3.0f * yy);
      basis[13] = kC3[4] * x * (4.0f * zz - xx - yy);
      basis[14] = kC3[5] * z * (xx - yy);
      basis[15] = kC3[6] * x * (xx - 3.0f * yy);
      K = 16;
    }
  }
  Eigen::Vector3f c = Eigen::Vector3f::Constant(0.5f);
  for (int k = 0; k < K; ++k)
    for (int ch = 0; ch < 3; ++ch) c[ch] += basis[k] * sh[k * 3 + ch];
  return c.cwiseMax(0.0f);
}

struct SplatRenderer::Impl {
  int sh_degree = 0;
  int K = 1;
  std::size_t count = 0;
  // Gaussians in Morton order (structure of arrays).
  std::vector<float> px, py, pz;                       // means, W
  std::vector<float> s00, s01, s02, s11, s12, s22;     // 3D covariance, W
  std::vector<float> opacity;
  std::vector<float> sh;                               // [n][K][3]
  std::vector<float> cr, cg, cb;                       // colour for degree 0 (view independent)
  // Chunks of kChunk consecutive Gaussians: bounding sphere of their 3.5-sigma ellipsoids.
  std::vector<Eigen::Vector4f> chunk_sphere;           // (centre, radius)

  std::vector<float> qmax;                             // 2 ln(255 opacity): support of the 1/255 rule; <0: never drawn

  // What projection needs of one camera, as scalars broadcast across lanes.
  struct CameraConsts {
    float R[3][3], t[3];  // R_CW, t_CW
    Eigen::Vector3f o_W;  // camera centre
    float fx, fy, cx, cy, lim_x, lim_y, near, far, W, H;
  };
  // Projects Gaussians j0 .. j0+15 (arrays are padded to a multiple of 16) and appends the visible ones.
  void project_block(std::size_t j0, const CameraConsts& k, std::vector<Splat2D>& out) const;

  void render_one(const PinholeCamera& cam, const Eigen::Isometry3d& T_WC, const RenderOptions& opt, Scratch& s,
                  float* rgb, float* depth, float* alpha) const;
};

void SplatRenderer::Impl::project_block(std::size_t j0, const CameraConsts& k, std::vector<Splat2D>& out) const {
  using vf = Lanes<16>::f;
  using vi = Lanes<16>::i;
  const auto L = [j0](const std::vector<float>& v) { return load_lanes<vf>(v.data() + j0); };
  const auto clampv = [](vf x, float lo, float hi) {
    x = x < lo ? vf{} + lo : x;
    return x > hi ? vf{} + hi : x;
  };
  const auto floorv = [](vf x) {  // for |x| < 2^31
    vi i = __builtin_convertvector(x, vi);
    i += (__builtin_convertvector(i, vf) > x);
    return __builtin_convertvector(i, vf);
  };
  const vf X = L(px), Y = L(py), Z = L(pz), q = L(qmax);
  const vf x = k.R[0][0] * X + k.R[0][1] * Y + k.R[0][2] * Z + k.t[0];
  const vf y = k.R[1][0] * X + k.R[1][1] * Y + k.R[1][2] * Z + k.t[1];
  const vf z = k.R[2][0] * X + k.R[2][1] * Y + k.R[2][2] * Z + k.t[2];
  vi valid = (q > 0.0f) & (z >= k.near) & (z <= k.far);
  {
    int any = 0;
    for (int l = 0; l < 16; ++l) any |= valid[l];
    if (!any) return;
  }
  const vf iz = 1.0f / (valid ? z : vf{} + 1.0f);
  const vf u = k.fx * x * iz + k.cx, v = k.fy * y * iz + k.cy;
  const vf xz = clampv(x * iz, -k.lim_x, k.lim_x), yz = clampv(y * iz, -k.lim_y, k.lim_y);
  // T = J R_CW with J = [[fx/z, 0, -fx x/z^2], [0, fy/z, -fy y/z^2]] (clamped x/z, y/z), then
  // cov2D = T Sigma T^T + 0.3 I.
  const vf j00 = k.fx * iz, j02 = -k.fx * xz * iz, j11 = k.fy * iz, j12 = -k.fy * yz * iz;
  const vf t00 = j00 * k.R[0][0] + j02 * k.R[2][0], t01 = j00 * k.R[0][1] + j02 * k.R[2][1],
           t02 = j00 * k.R[0][2] + j02 * k.R[2][2];
  const vf t10 = j11 * k.R[1][0] + j12 * k.R[2][0], t11 = j11 * k.R[1][1] + j12 * k.R[2][1],
           t12 = j11 * k.R[1][2] + j12 * k.R[2][2];
  const vf S00 = L(s00), S01 = L(s01), S02 = L(s02), S11 = L(s11), S12 = L(s12), S22 = L(s22);
  const vf a0 = S00 * t00 + S01 * t01 + S02 * t02, a1 = S01 * t00 + S11 * t01 + S12 * t02,
           a2 = S02 * t00 + S12 * t01 + S22 * t02;
  const vf b0 = S00 * t10 + S01 * t11 + S02 * t12, b1 = S01 * t10 + S11 * t11 + S12 * t12,
           b2 = S02 * t10 + S12 * t11 + S22 * t12;
  const vf c00 = t00 * a0 + t01 * a1 + t02 * a2 + kLowPass;
  const vf c01 = t10 * a0 + t11 * a1 + t12 * a2;
  const vf c11 = t10 * b0 + t11 * b1 + t12 * b2 + kLowPass;
  const vf det = c00 * c11 - c01 * c01;
  valid &= det > 0.0f;
  // Exact extents of the support along u and v; pixel x (centre x + 0.5) is reachable when
  // |x + 0.5 - u| <= rx. Clamped in float before any conversion.
  vf rx, ry;
  for (int l = 0; l < 16; ++l) {
    rx[l] = std::sqrt(std::max(0.0f, q[l] * c00[l]));
    ry[l] = std::sqrt(std::max(0.0f, q[l] * c11[l]));
  }
  const vf x0 = clampv(-floorv(clampv(-(u - rx - 0.5f), -k.W - 1, k.W + 1)), 0.0f, k.W);
  const vf x1 = clampv(floorv(clampv(u + rx - 0.5f, -2.0f, k.W + 1)) + 1.0f, 0.0f, k.W);
  const vf y0 = clampv(-floorv(clampv(-(v - ry - 0.5f), -k.H - 1, k.H + 1)), 0.0f, k.H);
  const vf y1 = clampv(floorv(clampv(v + ry - 0.5f, -2.0f, k.H + 1)) + 1.0f, 0.0f, k.H);
  valid &= (x0 < x1) & (y0 < y1);
  for (int l = 0; l < 16; ++l) {
    if (!valid[l]) continue;
    const std::size_t j = j0 + l;
    Splat2D g;
    g.u = u[l];
    g.v = v[l];
    const float idet = 1.0f / det[l];
    g.ca = c11[l] * idet;
    g.cb = -c01[l] * idet;
    g.cc = c00[l] * idet;
    g.opacity = opacity[j];
    g.depth = z[l];
    if (sh_degree == 0) {
      g.r = cr[j];
      g.g = cg[j];
      g.b = cb[j];
    } else {
      const Eigen::Vector3f col =
          eval_sh_color(sh_degree, &sh[j * K * 3], (Eigen::Vector3f(px[j], py[j], pz[j]) - k.o_W).normalized());
      g.r = col.x();
      g.g = col.y();
      g.b = col.z();
    }
    g.x0 = std::int16_t(x0[l]);
    g.x1 = std::int16_t(x1[l]);
    g.y0 = std::int16_t(y0[l]);
    g.y1 = std::int16_t(y1[l]);
    out.push_back(g);
  }
}

SplatRenderer::SplatRenderer(const GaussianCloud& cloud) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.sh_degree = cloud.sh_degree;
  m.K = cloud.num_sh_coeffs();
  const std::size_t n = cloud.size();
  // Spatial order: Morton code of the mean in the cloud's bounding box, so chunks are compact for culling.
  std::vector<std::uint32_t> idx(n);
  std::iota(idx.begin(), idx.end(), 0u);
  if (n > 0) {
    const Eigen::AlignedBox3f box = cloud.bounds();
    const Eigen::Vector3f lo = box.min();
    const Eigen::Vector3f ext = (box.max() - box.min()).cwiseMax(1e-6f);
    std::vector<std::uint64_t> code(n);
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3f q = ((cloud.means[i] - lo).cwiseQuotient(ext) * 2097151.0f).cwiseMax(0.0f).cwiseMin(2097151.0f);
      code[i] = spread3(std::uint64_t(q.x())) | spread3(std::uint64_t(q.y())) << 1 | spread3(std::uint64_t(q.z())) << 2;
    }
    std::stable_sort(idx.begin(), idx.end(), [&](std::uint32_t a, std::uint32_t b) { return code[a] < code[b]; });
  }
  // Arrays padded to a multiple of 16 for the 16-lane projection; padding is never drawn (qmax < 0).
  m.count = n;
  const std::size_t n_pad = (n + 15) / 16 * 16;
  auto resize = [n_pad](auto&... v) { (v.resize(n_pad, 0.0f), ...); };
  resize(m.px, m.py, m.pz, m.s00, m.s01, m.s02, m.s11, m.s12, m.s22, m.opacity, m.cr, m.cg, m.cb);
  m.qmax.assign(n_pad, -1.0f);
  m.sh.resize(n_pad * m.K * 3);
  std::vector<float> extent(n);
  for (std::size_t j = 0; j < n; ++j) {
    const std::size_t i = idx[j];
    const Eigen::Vector3f& p = cloud.means[i];
    m.px[j] = p.x();
    m.py[j] = p.y();
    m.pz[j] = p.z();
    const Eigen::Matrix3f R = cloud.rotation(i).toRotationMatrix();
    const Eigen::Vector3f sc = cloud.scale(i);
    const Eigen::Matrix3f M = R * sc.asDiagonal();
    const Eigen::Matrix3f S = M * M.transpose();
    m.s00[j] = S(0, 0);
    m.s01[j] = S(0, 1);
    m.s02[j] = S(0, 2);
    m.s11[j] = S(1, 1);
    m.s12[j] = S(1, 2);
    m.s22[j] = S(2, 2);
    m.opacity[j] = cloud.opacity(i);
    // Pixels where opacity * exp(-q/2) >= 1/255, i.e. Mahalanobis q <= 2 ln(255 opacity): the exact support of
    // the 1/255 skip rule, so binning drops nothing that the brute-force definition would composite.
    m.qmax[j] = m.opacity[j] >= kAlphaMin ? 2.0f * std::log(m.opacity[j] / kAlphaMin) : -1.0f;
    std::memcpy(&m.sh[j * m.K * 3], cloud.sh_of(i), sizeof(float) * m.K * 3);
    const Eigen::Vector3f c0 = eval_sh_color(0, cloud.sh_of(i), Eigen::Vector3f::UnitZ());
    m.cr[j] = c0.x();
    m.cg[j] = c0.y();
    m.cb[j] = c0.z();
    extent[j] = 3.5f * sc.maxCoeff();
  }
  for (std::size_t c0 = 0; c0 < n; c0 += kChunk) {
    const std::size_t c1 = std::min(n, c0 + kChunk);
    Eigen::AlignedBox3f box;
    for (std::size_t j = c0; j < c1; ++j) box.extend(Eigen::Vector3f(m.px[j], m.py[j], m.pz[j]));
    const Eigen::Vector3f centre = box.center();
    float r = 0.0f;
    for (std::size_t j = c0; j < c1; ++j)
      r = std::max(r, (Eigen::Vector3f(m.px[j], m.py[j], m.pz[j]) - centre).norm() + extent[j]);
    m.chunk_sphere.emplace_back(centre.x(), centre.y(), centre.z(), r);
  }
}

SplatRenderer::~SplatRenderer() = default;
SplatRenderer::SplatRenderer(SplatRenderer&&) noexcept = default;
SplatRenderer& SplatRenderer::operator=(SplatRenderer&&) noexcept = default;

std::size_t SplatRenderer::size() const { return impl_->count; }
int SplatRenderer::sh_degree() const { return impl_->sh_degree; }

void SplatRenderer::Impl::render_one(const PinholeCamera& cam, const Eigen::Isometry3d& T_WC,
                                     const RenderOptions& opt, Scratch& s, float* rgb, float* depth,
                                     float* alpha) const {
  const int W = cam.width, H = cam.height;
  const Eigen::Matrix3f R_CW = T_WC.linear().transpose().cast<float>();
  const Eigen::Vector3f o_W = T_WC.translation().cast<float>();
  const Eigen::Vector3f t_CW = -(R_CW * o_W);
  const float fx = float(cam.fx), fy = float(cam.fy), cx = float(cam.cx), cy = float(cam.cy);
  // Jacobian clamp of 3DGS: view-space x/z, y/z limited to 1.3x the half field of view.
  const float lim_x = 1.3f * (0.5f * W / fx + std::abs(cx - 0.5f * W) / fx);
  const float lim_y = 1.3f * (0.5f * H / fy + std::abs(cy - 0.5f * H) / fy);
  const float near = opt.near_plane, far = opt.far_plane;
  // Side planes of the frustum in camera coordinates (normals pointing inward), for chunk culling.
  const float tl = cx / fx, tr = (W - cx) / fx, tt = cy / fy, tb = (H - cy) / fy;
  const std::array<Eigen::Vector3f, 4> planes = {
      Eigen::Vector3f(1.0f, 0.0f, tl).normalized(), Eigen::Vector3f(-1.0f, 0.0f, tr).normalized(),
      Eigen::Vector3f(0.0f, 1.0f, tt).normalized(), Eigen::Vector3f(0.0f, -1.0f, tb).normalized()};

  CameraConsts cam_consts;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) cam_consts.R[r][c] = R_CW(r, c);
    cam_consts.t[r] = t_CW[r];
  }
  cam_consts.o_W = o_W;
  cam_consts.fx = fx, cam_consts.fy = fy, cam_consts.cx = cx, cam_consts.cy = cy;
  cam_consts.lim_x = lim_x, cam_consts.lim_y = lim_y, cam_consts.near = near, cam_consts.far = far;
  cam_consts.W = float(W), cam_consts.H = float(H);

  // 1. Cull chunks against the frustum, project the Gaussians of the others 16 at a time.
  s.splats.clear();
  const std::size_t n = px.size();
  for (std::size_t c = 0; c < chunk_sphere.size(); ++c) {
    const Eigen::Vector4f& sp = chunk_sphere[c];
    const Eigen::Vector3f pc = R_CW * sp.head<3>() + t_CW;
    const float r = sp.w();
    if (pc.z() + r < near || pc.z() - r > far) continue;
    bool outside = false;
    for (const auto& pl : planes) outside = outside || pl.dot(pc) < -r;
    if (outside) continue;
    const std::size_t j1 = std::min(n, (c + 1) * std::size_t(kChunk));
    for (std::size_t j0 = c * kChunk; j0 < j1; j0 += 16) project_block(j0, cam_consts, s.splats);
  }

  // 2. Depth order: LSD radix sort (stable) on the depth's float bits (positive floats sort as integers);
  // ties keep the Morton order, so the result does not depend on anything but the inputs.
  const std::size_t m = s.splats.size();
  s.keys.resize(m);
  s.order.resize(m);
  s.tmp_keys.resize(m);
  s.tmp_order.resize(m);
  for (std::size_t i = 0; i < m; ++i) {
    std::memcpy(&s.keys[i], &s.splats[i].depth, 4);
    s.order[i] = std::uint32_t(i);
  }
  for (int shift = 0; shift < 32; shift += 11) {
    std::uint32_t count[2049] = {0};
    for (std::size_t i = 0; i < m; ++i) ++count[((s.keys[i] >> shift) & 2047u) + 1];
    for (int b = 0; b < 2048; ++b) count[b + 1] += count[b];
    for (std::size_t i = 0; i < m; ++i) {
      const std::uint32_t dst = count[(s.keys[i] >> shift) & 2047u]++;
      s.tmp_keys[dst] = s.keys[i];
      s.tmp_order[dst] = s.order[i];
    }
    s.keys.swap(s.tmp_keys);
    s.order.swap(s.tmp_order);
  }

  // The splats themselves in depth order, so everything after walks them front to back in memory order.
  s.sorted.resize(m);
  for (std::size_t k = 0; k < m; ++k) s.sorted[k] = s.splats[s.order[k]];

  // 3. Tile binning: walking the splats in depth order fills each tile's list already sorted front to back.
  const int tiles_x = (W + kTile - 1) / kTile, tiles_y = (H + kTile - 1) / kTile, num_tiles = tiles_x * tiles_y;
  s.tile_count.assign(num_tiles + 1, 0);
  for (std::size_t i = 0; i < m; ++i) {
    const Splat2D& g = s.sorted[i];
    for (int ty = g.y0 / kTile; ty <= (g.y1 - 1) / kTile; ++ty)
      for (int tx = g.x0 / kTile; tx <= (g.x1 - 1) / kTile; ++tx) ++s.tile_count[ty * tiles_x + tx + 1];
  }
  s.tile_offset.resize(num_tiles + 1);
  s.tile_offset[0] = 0;
  for (int t = 0; t < num_tiles; ++t) s.tile_offset[t + 1] = s.tile_offset[t] + s.tile_count[t + 1];
  s.tile_items.resize(s.tile_offset[num_tiles]);
  for (int t = 0; t < num_tiles; ++t) s.tile_count[t] = s.tile_offset[t];
  for (std::size_t i = 0; i < m; ++i) {
    const Splat2D& g = s.sorted[i];
    for (int ty = g.y0 / kTile; ty <= (g.y1 - 1) / kTile; ++ty)
      for (int tx = g.x0 / kTile; tx <= (g.x1 - 1) / kTile; ++tx)
        s.tile_items[s.tile_count[ty * tiles_x + tx]++] = std::uint32_t(i);
  }

  // 4. Front-to-back compositing, tile by tile. Each tile's depth-ordered list is split into one list per
  // half row (8 pixels), and each half row is composited with its transmittance and sums in registers: every
  // pixel sees its splats in depth order under the 3DGS rules, exactly the per-pixel loop, 8 pixels at a time.
  const Eigen::Vector3f bg = opt.background;
  constexpr int kHalves = 2 * kTile;  // half rows per tile
  for (int ty = 0; ty < tiles_y; ++ty) {
    for (int tx = 0; tx < tiles_x; ++tx) {
      const int px0 = tx * kTile, py0 = ty * kTile;
      const int pw = std::min(kTile, W - px0), ph = std::min(kTile, H - py0);
      const int tile = ty * tiles_x + tx;
      const std::uint32_t i0 = s.tile_offset[tile], i1 = s.tile_offset[tile + 1];
      // Half-row lists, filled in one pass into fixed-capacity buckets (a tile's list length bounds each);
      // walking the tile's list in order keeps every bucket in depth order.
      const std::uint32_t cap = i1 - i0;
      s.half_items.resize(std::size_t(kHalves) * cap);
      std::uint32_t* const buckets = s.half_items.data();
      std::uint32_t hr_count[kHalves] = {0};
      for (std::uint32_t it = i0; it < i1; ++it) {
        const std::uint32_t idx = s.tile_items[it];
        const Splat2D& g = s.sorted[idx];
        const int h0 = (std::max<int>(g.x0, px0) - px0) / 8, h1 = (std::min<int>(g.x1, px0 + pw) - 1 - px0) / 8;
        const int y0 = std::max<int>(g.y0, py0) - py0, y1 = std::min<int>(g.y1, py0 + ph) - py0;
        for (int y = y0; y < y1; ++y)
          for (int h = 2 * y + h0; h <= 2 * y + h1; ++h) buckets[std::size_t(h) * cap + hr_count[h]++] = idx;
      }
      for (int hr = 0; hr < kHalves; ++hr) {
        const int ry = hr / 2, hx0 = 8 * (hr % 2);
        if (ry >= ph || hx0 >= pw) continue;
        float Tf[8], R[8], G[8], B[8], D[8];
        composite_half_row(s.sorted.data(), buckets + std::size_t(hr) * cap, hr_count[hr],
                           float(px0 + hx0) + 0.5f, float(py0 + ry) + 0.5f, Tf, R, G, B, D);
        for (int x = 0; x < std::min(8, pw - hx0); ++x) {
          const std::size_t p = std::size_t(py0 + ry) * W + (px0 + hx0 + x);
          if (rgb) {
            rgb[3 * p + 0] = R[x] + Tf[x] * bg.x();
            rgb[3 * p + 1] = G[x] + Tf[x] * bg.y();
            rgb[3 * p + 2] = B[x] + Tf[x] * bg.z();
          }
          const float acc = 1.0f - Tf[x];
          if (depth) depth[p] = acc > 0.0f ? D[x] / acc : 0.0f;
          if (alpha) alpha[p] = acc;
        }
      }
    }
  }
}

void SplatRenderer::render(const PinholeCamera& camera, const std::vector<Eigen::Isometry3d>& T_WC, ImageBatch* out,
                           const RenderOptions& options) const {
  camera.validate("render camera");
  out->num_images = int(T_WC.size());
  out->width = camera.width;
  out->height = camera.height;
  const std::size_t P = out->pixels();
  // resize, not assign: every pixel is written below, so zero-filling would only cost time.
  out->rgb.resize(options.rgb ? P * 3 * T_WC.size() : 0);
  out->depth.resize(options.depth ? P * T_WC.size() : 0);
  out->alpha.resize(options.alpha ? P * T_WC.size() : 0);
  for (const auto& T : T_WC)
    if (!T.matrix().allFinite()) throw Error("render: camera pose T_WC has non-finite entries");
  const int threads = options.num_threads > 0 ? options.num_threads : omp_get_max_threads();
  const int n = int(T_WC.size());
#pragma omp parallel num_threads(std::max(1, std::min(threads, n)))
  {
    // Per-thread scratch kept across calls (OpenMP reuses its threads), so a steady stream of renders
    // allocates nothing.
    static thread_local Scratch scratch;
#pragma omp for schedule(dynamic, 1)
    for (int i = 0; i < n; ++i) {
      impl_->render_one(camera, T_WC[i], options, scratch, options.rgb ? out->rgb.data() + P * 3 * i : nullptr,
                        options.depth ? out->depth.data() + P * i : nullptr,
                        options.alpha ? out->alpha.data() + P * i : nullptr);
    }
  }
}

ImageBatch SplatRenderer::render(const PinholeCamera& camera, const std::vector<Eigen::Isometry3d>& T_WC,
                                 const RenderOptions& options) const {
  ImageBatch out;
  render(camera, T_WC, &out, options);
  return out;
}

}  // namespace gradnav
