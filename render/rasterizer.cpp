#include "render/rasterizer.h"

#include <omp.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdio>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <mutex>
#include <numeric>
#include <set>
#include <tuple>

#include <immintrin.h>

#include "core/error.h"
#include "core/hash.h"

namespace gradnav {

namespace {

constexpr float kLowPass = 0.3f;           // EWA dilation, pixels^2 (3DGS)
constexpr float kAlphaMax = 0.99f;         // alpha clamp (3DGS)
constexpr float kAlphaMin = 1.0f / 255.0f; // contributions below are skipped (3DGS)
constexpr float kTransmittanceMin = 1e-4f; // early stop (3DGS)
constexpr int kChunk = 128;                // Gaussians per spatial chunk for frustum culling
constexpr std::size_t kBatch = 2048;       // splats binned and composited at a time, front to back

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
  float q;              // support of the 1/255 rule: ca dx^2 + 2 cb dx dy + cc dy^2 <= q
  float inv_ca;         // 1 / ca
  std::int16_t x0, y0, x1, y1;  // pixel rectangle [x0, x1) x [y0, y1) where alpha can reach 1/255
};

// N floats / ints in one value: GCC's vector extensions, compiled to AVX-512/AVX2/SSE registers as the target
// allows, so the kernels below need no intrinsics.
template <int N>
struct Lanes {
  typedef float f __attribute__((vector_size(4 * N)));
  typedef std::int32_t i __attribute__((vector_size(4 * N)));
};

// 2^f for f in [0, 1): the polynomial of fast_exp_lanes.
template <typename VF>
inline VF exp2_fraction(VF f) {
  VF p = f * 1.535336188319500e-4f + 1.339887440266574e-3f;
  p = p * f + 9.618437357674640e-3f;
  p = p * f + 5.550332471162809e-2f;
  p = p * f + 2.402264791363012e-1f;
  p = p * f + 6.931472028550421e-1f;
  return p * f + 1.0f;
}

// exp(x) on N lanes, branch-free: 2^(x log2 e) split into integer and fraction, a degree-6 polynomial for
// 2^f (relative error < 1e-5), the exponent assembled in the float's bits (floor by truncation and a
// correction, valid for any sign). Inputs are clamped at -30: exp(-30) * opacity is far below the 1/255
// cut, so results are unchanged, and no lane ever produces a denormal (denormal arithmetic in masked-off
// lanes cost ~8x the whole kernel).
template <int N>
inline typename Lanes<N>::f fast_exp_lanes(typename Lanes<N>::f x) {
  using vf = typename Lanes<N>::f;
  using vi = typename Lanes<N>::i;
#if defined(__AVX512F__)
  if constexpr (N == 16) {
    // The same numbers in fewer instructions: the clamp as a max, floor by rounding, 2^i applied by scalef (exact
    // for these normals). The masked forms with all lanes set: the plain ones' undefined source makes GCC 12 warn.
    const vf t = _mm512_mask_max_ps(x, 0xffff, x, _mm512_set1_ps(-30.0f)) * 1.44269504088896341f;
    const vf fl = _mm512_mask_roundscale_ps(t, 0xffff, t, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC);
    const vf f = t - fl;
    const vf p = exp2_fraction(f);
    return _mm512_mask_scalef_ps(p, 0xffff, p, fl);
  }
#endif
  x = x < -30.0f ? vf{} - 30.0f : x;
  const vf t = x * 1.44269504088896341f;
  vi i = __builtin_convertvector(t, vi);
  i += (__builtin_convertvector(i, vf) > t);  // comparisons give -1 where true: truncation rounded up
  const vf f = t - __builtin_convertvector(i, vf);
  const vf p = exp2_fraction(f);
  vi bits;
  std::memcpy(&bits, &p, sizeof bits);
  bits += i << 23;
  vf r;
  std::memcpy(&r, &bits, sizeof r);
  return r;
}

// mask ? x : y per lane for a mask of all-ones / all-zeros lanes, as bit operations.
template <typename VF, typename VI>
inline VF bit_select(VI mask, VF x, VF y) {
  VI xi, yi;
  std::memcpy(&xi, &x, sizeof x);
  std::memcpy(&yi, &y, sizeof y);
  const VI r = (xi & mask) | (yi & ~mask);
  VF out;
  std::memcpy(&out, &r, sizeof out);
  return out;
}

// Lane l of the result is lane l ^ X of v: X = 1 swaps neighbours (0 1 2 3 ... -> 1 0 3 2 ...), X = 2 swaps pairs
// of neighbours (-> 2 3 0 1 ...).
template <int X, typename VI>
inline VI swap_lanes(VI v) {
#if defined(__clang__)
  return __builtin_shufflevector(v, v, 0 ^ X, 1 ^ X, 2 ^ X, 3 ^ X, 4 ^ X, 5 ^ X, 6 ^ X, 7 ^ X);
#else
  return __builtin_shuffle(v, VI{0 ^ X, 1 ^ X, 2 ^ X, 3 ^ X, 4 ^ X, 5 ^ X, 6 ^ X, 7 ^ X});
#endif
}

// Whether every lane of a mask is set.
template <typename VI>
inline bool all_set(VI mask) {
#if defined(__AVX__)
  if constexpr (sizeof(VI) == 32) return _mm256_movemask_ps(_mm256_castsi256_ps(__m256i(mask))) == 0xff;
#endif
  int all = -1;
  for (std::size_t l = 0; l < sizeof(VI) / 4; ++l) all &= mask[l];
  return all != 0;
}

// Whether any lane of a mask is set.
template <typename VI>
inline bool any_set(VI mask) {
#if defined(__AVX512F__)
  if constexpr (sizeof(VI) == 64) return _mm512_test_epi32_mask(__m512i(mask), __m512i(mask)) != 0;
#endif
#if defined(__AVX__)
  if constexpr (sizeof(VI) == 32) return !_mm256_testz_si256(__m256i(mask), __m256i(mask));
#endif
  int any = 0;
  for (std::size_t l = 0; l < sizeof(VI) / 4; ++l) any |= mask[l];
  return any != 0;
}

template <typename V>
inline V load_lanes(const float* p) {
  V v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
// floor(x) per lane as integers, for |x| < 2^31: truncation, corrected where it rounded up.
template <int N>
inline typename Lanes<N>::i floor_lanes(typename Lanes<N>::f x) {
  using vf = typename Lanes<N>::f;
  using vi = typename Lanes<N>::i;
  vi i = __builtin_convertvector(x, vi);
  i += (__builtin_convertvector(i, vf) > x);
  return i;
}

// Lanes per projection block: one register of floats.
#if defined(__AVX512F__)
constexpr int kProjLanes = 16;
#else
constexpr int kProjLanes = 8;
#endif
constexpr int kPad = 16;  // Gaussian arrays are padded to a multiple of this (>= kProjLanes)
static_assert(kPad % kProjLanes == 0, "padding covers whole projection blocks");

template <int N>
inline typename Lanes<N>::f sqrt_lanes(typename Lanes<N>::f x) {
#if defined(__AVX512F__)
  if constexpr (N == 16) return _mm512_mask_sqrt_ps(x, 0xffff, x);  // not _mm512_sqrt_ps: GCC 12 warns on its undefined source
#endif
#if defined(__AVX__)
  if constexpr (N == 8) return _mm256_sqrt_ps(x);
#endif
  for (int l = 0; l < N; ++l) x[l] = std::sqrt(x[l]);
  return x;
}

// Pixels are composited in blocks of kBlockW x kBlockH, one register of kBlock lanes (lane l: column l %
// kBlockW, row l / kBlockW): 4x4 with AVX-512, 4x2 otherwise. At the small resolutions the simulator uses a
// splat covers a few pixels in each direction, so square blocks waste fewer lanes than runs of one row (8x2
// blocks of 16 lanes were measured 12 % slower than 4x4 at 64x36).
constexpr int kBlockW = 4, kBlockShift = 2;
#if defined(__AVX512F__)
constexpr int kBlockH = 4;
#else
constexpr int kBlockH = 2;
#endif
constexpr int kBlock = kBlockW * kBlockH;
static_assert(kBlockW == 1 << kBlockShift, "block columns by shift");

// Which pixels of a block have stopped: an AVX-512 mask register (bit l = lane l), else a vector of -1 / 0 lanes.
#if defined(__AVX512F__)
using BlockMask = __mmask16;
static_assert(kBlock == 16, "one mask bit per lane");
#else
using BlockMask = Lanes<kBlock>::i;
#endif

// The compositing state of one block: transmittance, weighted sums, and which pixels have stopped.
struct BlockState {
  Lanes<kBlock>::f T, R, G, B, D;
  BlockMask done;  // set where the pixel stopped (or lies outside the image)
};

// One splat prepared for the blocks of one block row (pixel centre rows ys): the dy terms of its exponent,
// which are the same for every block of the row.
struct RowSplat {
  Lanes<kBlock>::f dyy, dyx;  // -cc dy^2 / 2 and cb dy per lane
  float hca;                  // ca / 2
};

inline RowSplat prepare_row(const Splat2D& g, Lanes<kBlock>::f ys) {
  using vf = Lanes<kBlock>::f;
  const vf dy = ys - g.v;
  // The dy terms are rounded on their own (the empty asm keeps the compiler from fusing them into the dx
  // terms), as in a per-row evaluation: the result does not depend on the block's shape.
  vf dyy = (-0.5f * g.cc) * dy * dy, dyx = g.cb * dy;
#if defined(__AVX512F__)
  asm("" : "+v"(dyy), "+v"(dyx));
#elif defined(__AVX__)
  asm("" : "+x"(dyy), "+x"(dyx));
#else
  asm("" : "+m"(dyy), "+m"(dyx));  // without AVX the 8 lanes do not fit one register
#endif
  return {dyy, dyx, 0.5f * g.ca};
}

// Composites splat g, prepared for one block row, into the row's blocks [first, last] (st: that row's states; xs:
// the pixel centres' x of block `first`) with the 3DGS rules; blocks whose pixels have all stopped are skipped.
// Returns how many of the blocks finished (all their pixels stopped) in this record.
#if defined(__AVX512F__)
// On mask registers (no mask is ever widened into a vector), with the splat's values held in registers across
// the blocks.
inline int composite_record(const Splat2D& g, const RowSplat& rs, __m512 xs, int first, int last, BlockState* st) {
  const __m512 u = _mm512_set1_ps(g.u), hca = _mm512_set1_ps(rs.hca), opacity = _mm512_set1_ps(g.opacity);
  const __m512 cr = _mm512_set1_ps(g.r), cg = _mm512_set1_ps(g.g), cb = _mm512_set1_ps(g.b),
               cd = _mm512_set1_ps(g.depth);
  const __m512 one = _mm512_set1_ps(1.0f), step = _mm512_set1_ps(float(kBlockW));
  int finished = 0;
  for (int bx = first; bx <= last; ++bx, xs = _mm512_add_ps(xs, step)) {
    BlockState& b = st[bx];
    const __mmask16 active = __mmask16(~b.done);
    if (active == 0) continue;
    const __m512 dx = _mm512_sub_ps(xs, u);
    const __m512 power = _mm512_fnmadd_ps(rs.dyx, dx, _mm512_fnmadd_ps(_mm512_mul_ps(hca, dx), dx, rs.dyy));
    const __m512 e = fast_exp_lanes<16>(power);
    const __m512 oe = _mm512_mul_ps(opacity, e);
    const __m512 a = _mm512_mask_min_ps(oe, 0xffff, oe, _mm512_set1_ps(kAlphaMax));  // = the clamp (no NaN)
    const __m512 T = b.T;
    const __m512 test_T = _mm512_mul_ps(T, _mm512_sub_ps(one, a));
    const __mmask16 valid = _mm512_mask_cmp_ps_mask(active, a, _mm512_set1_ps(kAlphaMin), _CMP_GE_OQ);
    const __mmask16 stop = _mm512_mask_cmp_ps_mask(valid, test_T, _mm512_set1_ps(kTransmittanceMin), _CMP_LT_OQ);
    const __mmask16 add = valid & ~stop;
    const __m512 w = _mm512_maskz_mul_ps(add, a, T);
    b.T = _mm512_mask_mov_ps(T, add, test_T);
    b.done |= stop;
    finished += b.done == 0xffff;
    b.R = _mm512_fmadd_ps(w, cr, b.R);
    b.G = _mm512_fmadd_ps(w, cg, b.G);
    b.B = _mm512_fmadd_ps(w, cb, b.B);
    b.D = _mm512_fmadd_ps(w, cd, b.D);
  }
  return finished;
}
#else
// The same arithmetic, operation for operation, with masks as vectors of -1 / 0 lanes.
inline int composite_record(const Splat2D& g, const RowSplat& rs, Lanes<kBlock>::f xs, int first, int last,
                            BlockState* st) {
  using vf = Lanes<kBlock>::f;
  using vi = Lanes<kBlock>::i;
  int finished = 0;
  for (int bx = first; bx <= last; ++bx, xs += float(kBlockW)) {
    BlockState& b = st[bx];
    if (all_set(b.done)) continue;
    const vf dx = xs - g.u;
    const vf power = rs.dyy - rs.hca * dx * dx - rs.dyx * dx;
    vf a = g.opacity * fast_exp_lanes<kBlock>(power);
    a = a < kAlphaMax ? a : vf{} + kAlphaMax;
    const vf T = b.T;
    const vf test_T = T * (1.0f - a);
    const vi valid = ~b.done & (a >= kAlphaMin);  // power <= 0 always: the conic is positive definite
    const vi stop = valid & (test_T < kTransmittanceMin);
    const vi add = valid & ~stop;
    const vf w = bit_select(add, a * T, vf{});
    b.T = bit_select(add, test_T, T);
    b.done |= stop;
    finished += all_set(b.done);
    b.R += g.r * w;
    b.G += g.g * w;
    b.B += g.b * w;
    b.D += g.depth * w;
  }
  return finished;
}
#endif

// A splat's columns of blocks [first, last] in one block row.
struct SpanRecord {
  std::uint32_t splat;
  std::int16_t first, last;
};

// Per-thread scratch, reused across cameras, so a steady stream of renders allocates nothing.
struct Scratch {
  std::vector<Splat2D> splats, sorted;  // projected (the first num_splats of splats); one batch in depth order
  std::size_t num_splats = 0;
  std::vector<std::uint64_t> items, tmp_items;  // depth sort: (depth bits << 32) | splat index
  std::vector<SpanRecord> records;                // per block row, depth order
  std::vector<std::uint32_t> row_offset, row_fill;  // [blocks_y + 1], [blocks_y]
  std::vector<BlockState> state;  // [blocks_y][blocks_x]
  std::vector<int> row_open;      // [blocks_y]: blocks of the row whose pixels have not all stopped
  // Gaussians in the camera's view cone (1.3x the field of view, as the projection's clamp) but nearer than the
  // near plane or beyond the far plane: not drawn. Counted per camera for the one-time warning.
  std::size_t lost_near = 0, lost_far = 0;
  std::size_t in_view = 0;  // all Gaussians in the view cone, cut or not (for the warning's threshold)
  Lanes<kProjLanes>::i near_lanes{}, far_lanes{}, view_lanes{};  // the same, per projection lane, during a camera
};

}  // namespace

struct SplatRenderer::Impl {
  mutable std::atomic<bool> warned{false};  // the near/far plane warning was printed (or is not to be)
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
  // Projects Gaussians j0 .. j0+kProjLanes-1 (arrays are padded to a multiple of kPad) and appends the
  // visible ones to s.splats; counts the ones in view but cut by the near or far plane into s.lost_*.
  void project_block(std::size_t j0, const CameraConsts& k, Scratch& s) const;

  void render_one(const PinholeCamera& cam, const Eigen::Isometry3d& T_WC, const RenderOptions& opt, Scratch& s,
                  float* rgb, float* depth, float* alpha) const;
};

void SplatRenderer::Impl::project_block(std::size_t j0, const CameraConsts& k, Scratch& s) const {
  std::vector<Splat2D>& out = s.splats;
  constexpr int N = kProjLanes;
  using vf = Lanes<N>::f;
  using vi = Lanes<N>::i;
  const auto L = [j0](const std::vector<float>& v) { return load_lanes<vf>(v.data() + j0); };
  const auto clampv = [](vf x, float lo, float hi) {
    x = x < lo ? vf{} + lo : x;
    return x > hi ? vf{} + hi : x;
  };
  const auto floorv = [](vf x) { return __builtin_convertvector(floor_lanes<N>(x), vf); };
  const vf X = L(px), Y = L(py), Z = L(pz), q = L(qmax);
  const vf x = k.R[0][0] * X + k.R[0][1] * Y + k.R[0][2] * Z + k.t[0];
  const vf y = k.R[1][0] * X + k.R[1][1] * Y + k.R[1][2] * Z + k.t[1];
  const vf z = k.R[2][0] * X + k.R[2][1] * Y + k.R[2][2] * Z + k.t[2];
  vi valid = (q > 0.0f) & (z >= k.near) & (z <= k.far);
  {
    // In the view cone (which implies z >= 0) but cut by a clipping plane. Comparison masks are -1 where true.
    const vi in_view = (q > 0.0f) & (x <= k.lim_x * z) & (-x <= k.lim_x * z) & (y <= k.lim_y * z) & (-y <= k.lim_y * z);
    const vi cut_near = in_view & (z < k.near), cut_far = in_view & (z > k.far);
    s.near_lanes -= cut_near;  // per-lane counts, summed once per camera
    s.far_lanes -= cut_far;
    s.view_lanes -= in_view;
  }
  if (!any_set(valid)) return;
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
  const vf qc00 = q * c00, qc11 = q * c11;
  const vf rx = sqrt_lanes<N>(qc00 > 0.0f ? qc00 : vf{}), ry = sqrt_lanes<N>(qc11 > 0.0f ? qc11 : vf{});
  const vf x0 = clampv(-floorv(clampv(-(u - rx - 0.5f), -k.W - 1, k.W + 1)), 0.0f, k.W);
  const vf x1 = clampv(floorv(clampv(u + rx - 0.5f, -2.0f, k.W + 1)) + 1.0f, 0.0f, k.W);
  const vf y0 = clampv(-floorv(clampv(-(v - ry - 0.5f), -k.H - 1, k.H + 1)), 0.0f, k.H);
  const vf y1 = clampv(floorv(clampv(v + ry - 0.5f, -2.0f, k.H + 1)) + 1.0f, 0.0f, k.H);
  valid &= (x0 < x1) & (y0 < y1);
  if (s.num_splats + N > out.size()) out.resize(std::max<std::size_t>(2 * out.size(), 4096));
  Splat2D* next = out.data() + s.num_splats;
  for (int l = 0; l < N; ++l) {
    if (!valid[l]) continue;
    const std::size_t j = j0 + l;
    Splat2D& g = *next++;
    g.u = u[l];
    g.v = v[l];
    const float idet = 1.0f / det[l];
    g.ca = c11[l] * idet;
    g.cb = -c01[l] * idet;
    g.cc = c00[l] * idet;
    g.q = q[l];
    g.inv_ca = 1.0f / g.ca;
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
  }
  s.num_splats = std::size_t(next - out.data());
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
  // Arrays padded to a multiple of kPad for the projection blocks; padding is never drawn (qmax < 0).
  m.count = n;
  const std::size_t n_pad = (n + kPad - 1) / kPad * kPad;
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

namespace {

// Whether this process has not yet warned about clipping for this splat and these planes (and now has). The splat
// is told by an FNV-1a hash of its means and opacities, computed here, on the rare path of a warning.
bool first_clip_warning(const std::vector<const std::vector<float>*>& splat, float near_plane, float far_plane) {
  std::uint64_t h = kFnv1aOffset;
  for (const std::vector<float>* v : splat) h = fnv1a64(v->data(), v->size() * sizeof(float), h);
  static std::mutex mutex;
  static std::set<std::tuple<std::uint64_t, float, float>> said;
  const std::lock_guard<std::mutex> lock(mutex);
  return said.emplace(h, near_plane, far_plane).second;
}

}  // namespace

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
  // Widened by 2 pixels: the 0.3 px^2 dilation grows a splat's 1/255 support by at most sqrt(0.3 * 2 ln 255) =
  // 1.83 px beyond the projection of its 3D ellipsoid, which the chunk spheres bound.
  constexpr float kCullMarginPx = 2.0f;
  const float tl = (cx + kCullMarginPx) / fx, tr = (W - cx + kCullMarginPx) / fx, tt = (cy + kCullMarginPx) / fy,
              tb = (H - cy + kCullMarginPx) / fy;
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
  s.num_splats = 0;
  s.lost_near = s.lost_far = s.in_view = 0;
  s.near_lanes = s.far_lanes = s.view_lanes = Lanes<kProjLanes>::i{};
  const std::size_t n = px.size();
  for (std::size_t c = 0; c < chunk_sphere.size(); ++c) {
    const Eigen::Vector4f& sp = chunk_sphere[c];
    const Eigen::Vector3f pc = R_CW * sp.head<3>() + t_CW;
    const float r = sp.w();
    if (pc.z() + r < near) continue;
    bool outside = false;
    for (const auto& pl : planes) outside = outside || pl.dot(pc) < -r;
    if (outside) continue;
    const std::size_t j1 = std::min(n, (c + 1) * std::size_t(kChunk));
    if (pc.z() - r > far) {  // the whole chunk lies in view beyond the far plane
      s.lost_far += j1 - c * kChunk;
      s.in_view += j1 - c * kChunk;
      continue;
    }
    for (std::size_t j0 = c * kChunk; j0 < j1; j0 += kProjLanes) project_block(j0, cam_consts, s);
  }
  for (int l = 0; l < kProjLanes; ++l) {
    s.lost_near += std::size_t(s.near_lanes[l]);
    s.lost_far += std::size_t(s.far_lanes[l]);
    s.in_view += std::size_t(s.view_lanes[l]);
  }

  // 2. Depth order: LSD radix sort (stable) on the depth's float bits (positive floats sort as integers);
  // ties keep the Morton order, so the result does not depend on anything but the inputs.
  static_assert(3 * 11 >= 32, "three 11-bit digits cover any key range");
  const std::size_t m = s.num_splats;
  // Key and index travel in one 64-bit word, so each pass scatters one array. The keys are sorted as offsets from
  // the smallest (the same order), in as few digits of at most 11 bits as their range needs: a camera's depths
  // span ~26 bits, so three passes over 512 buckets rather than 2,048.
  s.items.resize(m);
  s.tmp_items.resize(m);
  std::uint32_t key_min = ~0u, key_max = 0;
  for (std::size_t i = 0; i < m; ++i) {
    std::uint32_t key;
    std::memcpy(&key, &s.splats[i].depth, 4);
    key_min = std::min(key_min, key);
    key_max = std::max(key_max, key);
    s.items[i] = std::uint64_t(key) << 32 | std::uint32_t(i);
  }
  const std::uint32_t range = m ? key_max - key_min : 0;
  const int key_bits = range ? 32 - __builtin_clz(range) : 0;
  const int passes = (key_bits + 10) / 11, digit_bits = passes ? (key_bits + passes - 1) / passes : 0;
  const std::uint64_t digit_mask = (std::uint64_t(1) << digit_bits) - 1;
  const std::uint64_t offset = std::uint64_t(key_min) << 32;
  // The digits' histograms in one pass; a digit that all keys share is skipped (order kept).
  std::array<std::array<std::uint32_t, 2049>, 3> count;
  for (int d = 0; d < passes; ++d) std::fill_n(count[d].begin(), digit_mask + 2, 0u);
  for (std::size_t i = 0; i < m; ++i) {
    const std::uint64_t item = s.items[i] - offset;
    s.items[i] = item;
    for (int d = 0; d < passes; ++d) ++count[d][((item >> (32 + digit_bits * d)) & digit_mask) + 1];
  }
  for (int d = 0; d < passes; ++d) {
    const int shift = 32 + digit_bits * d;
    if (count[d][((s.items[0] >> shift) & digit_mask) + 1] == m) continue;
    std::uint32_t* c = count[d].data();
    for (std::uint64_t b = 0; b < digit_mask + 1; ++b) c[b + 1] += c[b];
    for (std::size_t i = 0; i < m; ++i) s.tmp_items[c[(s.items[i] >> shift) & digit_mask]++] = s.items[i];
    s.items.swap(s.tmp_items);
  }

  // 3-4. Binning and compositing, in batches of kBatch splats front to back. Every block of the image keeps its
  // transmittance and sums across the batches; a batch bins its splats into per-block-row lists, and each block row
  // then composites its list. A block row whose pixels have all stopped takes no more records, and once every row
  // has, the splats behind are never gathered or binned (in these rooms that is rare before the last batch: the
  // batches pay mainly by keeping the gathered splats and records in cache). Every pixel still sees its splats in depth order under the 3DGS rules, exactly the per-pixel loop.
  const int blocks_x = (W + kBlockW - 1) / kBlockW, blocks_y = (H + kBlockH - 1) / kBlockH;
  using bf = Lanes<kBlock>::f;
  bf lane_x, lane_y;
  for (int l = 0; l < kBlock; ++l) lane_x[l] = float(l % kBlockW), lane_y[l] = float(l / kBlockW);
  s.state.resize(std::size_t(blocks_x) * blocks_y);
  s.row_open.assign(blocks_y, blocks_x);
  int rows_open = blocks_y;
  for (int by = 0; by < blocks_y; ++by) {
    const bf ys = (float(by * kBlockH) + 0.5f) + lane_y;
    for (int bx = 0; bx < blocks_x; ++bx) {
      BlockState& st = s.state[std::size_t(by) * blocks_x + bx];
      const bf xs = (float(bx * kBlockW) + 0.5f) + lane_x;
      st.T = bf{} + 1.0f;
      st.R = st.G = st.B = st.D = bf{};
      // Pixels outside the image never composite.
#if defined(__AVX512F__)
      st.done = _mm512_cmp_ps_mask(xs, _mm512_set1_ps(float(W)), _CMP_GT_OQ) |
                _mm512_cmp_ps_mask(ys, _mm512_set1_ps(float(H)), _CMP_GT_OQ);
#else
      st.done = (xs > float(W)) | (ys > float(H));
#endif
    }
  }
  // Widens each row's span by a hundredth of a pixel so that rounding in the span never drops a pixel that the
  // alpha test would keep (extra pixels are harmless: the alpha test rejects them).
  constexpr float kSpanMargin = 0.01f;
  // Lanes kBlockH i .. kBlockH i + kBlockH - 1 of the row vector are block row i: the union of their spans is one
  // shuffle away (two for blocks of four rows).
  static_assert(kBlockH == 2 || kBlockH == 4, "the span union below takes blocks of two or four rows");
  for (std::size_t k0 = 0; k0 < m && rows_open > 0; k0 += kBatch) {
    const std::size_t nb = std::min(m - k0, kBatch);
    s.sorted.resize(nb);
    for (std::size_t k = 0; k < nb; ++k) s.sorted[k] = s.splats[std::uint32_t(s.items[k0 + k])];

    // Binning: one record per block row that a splat's exact 1/255 support reaches (not its bounding rectangle),
    // the range of block columns its rows' spans cover, written in depth order into per-block-row lists sized
    // beforehand from the rectangles.
    s.row_offset.assign(blocks_y + 1, 0);
    for (std::size_t k = 0; k < nb; ++k) {  // the rectangle's block rows, as a difference array
      const Splat2D& g = s.sorted[k];
      ++s.row_offset[g.y0 / kBlockH];
      --s.row_offset[(g.y1 - 1) / kBlockH + 1];
    }
    {
      std::int64_t covering = 0, start = 0;  // splats whose rectangle covers the row; the row's first record
      for (int r = 0; r <= blocks_y; ++r) {
        covering += std::int32_t(s.row_offset[r]);
        s.row_offset[r] = std::uint32_t(start);
        start += covering;
      }
    }
    s.records.resize(s.row_offset[blocks_y] + 1);  // + 1: the last record is written before it is counted
    s.row_fill.assign(s.row_offset.begin(), s.row_offset.end() - 1);
    // Spans are computed for eight pixel rows at a time, whatever the block width.
    using vf = Lanes<8>::f;
    using vi = Lanes<8>::i;
    const vf lane_index = {0, 1, 2, 3, 4, 5, 6, 7};
    // Appends splat k's record for block columns [first, last] of `row`; kept only if `keep` and the row still has
    // pixels to composite (written either way: the slot is the row's next, or the spare one at the end).
    const auto add_record = [&s](int row, std::size_t k, int first, int last, bool keep) {
      SpanRecord& rec = s.records[s.row_fill[row]];
      rec.splat = std::uint32_t(k);
      rec.first = std::int16_t(first);
      rec.last = std::int16_t(last);
      s.row_fill[row] += keep & (s.row_open[row] > 0);
    };
    for (std::size_t k = 0; k < nb; ++k) {
      const Splat2D& g = s.sorted[k];
      const int row0 = g.y0 / kBlockH, row1 = (g.y1 - 1) / kBlockH;
      const int col0 = g.x0 >> kBlockShift, col1 = (g.x1 - 1) >> kBlockShift;
      if (row1 - row0 < 3 && col1 - col0 < 3) {
        // A small splat (a rectangle within 3 x 3 blocks): its rectangle's blocks, without the per-row spans. The
        // blocks that the spans would leave out hold no pixel where alpha reaches 1/255 (the alpha test rejects
        // all of theirs), so this changes no pixel and saves the span arithmetic for most splats of a distant view.
        for (int row = row0; row <= row1; ++row) add_record(row, k, col0, col1, true);
        continue;
      }
      const float det_conic = g.ca * g.cc - g.cb * g.cb;
      // Eight rows (8 / kBlockH block rows) at a time, from the first row of y0's block row: row y's pixel centres
      // inside the support, ca dx^2 + 2 cb dy dx + (cc dy^2 - q) <= 0.
      for (int y_base = g.y0 & ~(kBlockH - 1); y_base < g.y1; y_base += 8) {
        const vf ys = (float(y_base) + 0.5f) + lane_index;
        const vf dy = ys - g.v;
        const vf disc = g.ca * g.q - det_conic * dy * dy;
        const vf half = sqrt_lanes<8>(disc > 0.0f ? disc : vf{}) * g.inv_ca;
        const vf mid = g.u - g.cb * dy * g.inv_ca - 0.5f;
        vf lo = mid - half - kSpanMargin, hi = mid + half + kSpanMargin;
        lo = lo < 0.0f ? vf{} : (lo > float(W) ? vf{} + float(W) : lo);
        hi = hi < -1.0f ? vf{} - 1.0f : (hi > float(W - 1) ? vf{} + float(W - 1) : hi);
        const vi empty = (disc < 0.0f) | (ys < float(g.y0)) | (ys > float(g.y1));
        vi a = -floor_lanes<8>(-lo), b = floor_lanes<8>(hi);
        a = empty ? vi{} + W : a;
        b = empty ? vi{} - 1 : b;
        vi a_other = swap_lanes<1>(a), b_other = swap_lanes<1>(b);
        a = a < a_other ? a : a_other;
        b = b > b_other ? b : b_other;
        if constexpr (kBlockH == 4) {
          a_other = swap_lanes<2>(a), b_other = swap_lanes<2>(b);
          a = a < a_other ? a : a_other;
          b = b > b_other ? b : b_other;
        }
        const vi ba = a >> kBlockShift, bb = b >> kBlockShift;  // block columns (b >= -1 and -1 >> k = -1)
        for (int r = 0; r < 8 / kBlockH && y_base + kBlockH * r < g.y1; ++r)  // kept if the span is not empty
          add_record(y_base / kBlockH + r, k, ba[kBlockH * r], bb[kBlockH * r], ba[kBlockH * r] <= bb[kBlockH * r]);
      }
    }

    // Compositing, block row by block row (a row's state fits in the L1 cache), splat by splat in depth order:
    // each record composites its splat into the blocks it covers; blocks whose pixels have all stopped are skipped.
    for (int by = 0; by < blocks_y; ++by) {
      if (s.row_open[by] == 0) continue;
      const bf ys = (float(by * kBlockH) + 0.5f) + lane_y;
      BlockState* row_state = s.state.data() + std::size_t(by) * blocks_x;
      int open = s.row_open[by];
      const SpanRecord* rec1 = s.records.data() + s.row_fill[by];
      for (const SpanRecord* r = s.records.data() + s.row_offset[by]; r != rec1 && open > 0; ++r) {
        const Splat2D& g = s.sorted[r->splat];
        const RowSplat rs = prepare_row(g, ys);
        const bf xs = (float(r->first * kBlockW) + 0.5f) + lane_x;  // exact: small half-integers
        open -= composite_record(g, rs, xs, r->first, r->last, row_state);
      }
      s.row_open[by] = open;
      rows_open -= open == 0;
    }
  }

  // Out: the block's values for all lanes at once, then its rows' pixels that lie in the image.
  const Eigen::Vector3f bg = opt.background;
  for (int by = 0; by < blocks_y; ++by) {
    for (int bx = 0; bx < blocks_x; ++bx) {
      const BlockState& st = s.state[std::size_t(by) * blocks_x + bx];
      const bf acc = 1.0f - st.T;
      alignas(64) float R[kBlock], G[kBlock], B[kBlock], D[kBlock], A[kBlock];
      const bf r = st.R + st.T * bg.x(), g = st.G + st.T * bg.y(), b = st.B + st.T * bg.z();
      const bf d = acc > 0.0f ? st.D / (acc > 0.0f ? acc : bf{} + 1.0f) : bf{};
      std::memcpy(R, &r, sizeof r);
      std::memcpy(G, &g, sizeof g);
      std::memcpy(B, &b, sizeof b);
      std::memcpy(D, &d, sizeof d);
      std::memcpy(A, &acc, sizeof acc);
      const int nx = std::min(kBlockW, W - bx * kBlockW);
      for (int ly = 0; ly < kBlockH && by * kBlockH + ly < H; ++ly) {
        const std::size_t p0 = std::size_t(by * kBlockH + ly) * W + bx * kBlockW;
        const int l0 = ly * kBlockW;
        if (rgb)
          for (int lx = 0; lx < nx; ++lx) {
            rgb[3 * (p0 + lx) + 0] = R[l0 + lx];
            rgb[3 * (p0 + lx) + 1] = G[l0 + lx];
            rgb[3 * (p0 + lx) + 2] = B[l0 + lx];
          }
        if (depth) std::memcpy(depth + p0, D + l0, sizeof(float) * nx);
        if (alpha) std::memcpy(alpha + p0, A + l0, sizeof(float) * nx);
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
  std::size_t lost_near = 0, lost_far = 0, in_view = 0;
#pragma omp parallel num_threads(std::max(1, std::min(threads, n))) reduction(+ : lost_near, lost_far, in_view)
  {
    // Per-thread scratch kept across calls (OpenMP reuses its threads).
    static thread_local Scratch scratch;
#pragma omp for schedule(dynamic, 1)
    for (int i = 0; i < n; ++i) {
      impl_->render_one(camera, T_WC[i], options, scratch, options.rgb ? out->rgb.data() + P * 3 * i : nullptr,
                        options.depth ? out->depth.data() + P * i : nullptr,
                        options.alpha ? out->alpha.data() + P * i : nullptr);
      lost_near += scratch.lost_near;
      lost_far += scratch.lost_far;
      in_view += scratch.in_view;
    }
  }
  if (options.report) {
    options.report->lost_near = lost_near;
    options.report->lost_far = lost_far;
    options.report->in_view = in_view;
  }
  // Anything beyond the far plane is a setting to fix; a few Gaussians nearer than the near plane are what a drone
  // next to a wall always has, so those are said only when they are more than 1 % of what is in view.
  const bool significant = lost_far > 0 || lost_near * 100 > in_view;
  if (significant && !impl_->warned.exchange(true) &&
      first_clip_warning({&impl_->px, &impl_->py, &impl_->pz, &impl_->opacity}, options.near_plane, options.far_plane))
    std::fprintf(stderr,
                 "warning: render: %zu Gaussians in view were beyond the far plane (%g m) and %zu nearer than the "
                 "near plane (%g m) over %d camera%s; they are not drawn (scene YAML key far_plane sets the far "
                 "plane; printed once per splat and planes)\n",
                 lost_far, double(options.far_plane), lost_near, double(options.near_plane), n, n == 1 ? "" : "s");
}

ImageBatch SplatRenderer::render(const PinholeCamera& camera, const std::vector<Eigen::Isometry3d>& T_WC,
                                 const RenderOptions& options) const {
  ImageBatch out;
  render(camera, T_WC, &out, options);
  return out;
}

}  // namespace gradnav
