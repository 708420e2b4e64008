#include "render/splat_io.h"

#include <algorithm>
#include <charconv>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <system_error>
#include <vector>

#include "core/error.h"
#include "core/file_io.h"
#include "render/splat_io_detail.h"

namespace gradnav {
namespace splat_detail {

namespace fs = std::filesystem;

// Generous for any real capture (the largest public scenes hold ~10M Gaussians) and small enough that the
// arrays of a hostile header cannot exhaust memory before the size checks run.
constexpr std::size_t kMaxHeaderBytes = 1 << 20;

// The reader decodes raw bytes as little-endian; a big-endian host would need byte swaps everywhere.
static_assert(sizeof(float) == 4 && sizeof(double) == 8, "IEEE-754 float32/float64 expected");

bool host_is_little_endian() {
  const std::uint32_t one = 1;
  unsigned char b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

void fail(const std::string& path, const std::string& problem) { throw Error(path + ": " + problem); }

// Reads a whole regular file. The allocation is bounded by the file's real size.
Bytes read_whole_file(const std::string& path) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) fail(path, "cannot open: file does not exist");
  if (!fs::is_regular_file(st)) fail(path, "cannot open: not a regular file");
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) fail(path, std::string("cannot open: ") + std::strerror(errno));
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> guard(f, &std::fclose);
  if (std::fseek(f, 0, SEEK_END) != 0) fail(path, "cannot seek");
  const long size = std::ftell(f);
  if (size < 0) fail(path, "cannot determine the file size");
  std::rewind(f);
  Bytes data(static_cast<std::size_t>(size));
  if (size > 0 && std::fread(data.data(), 1, data.size(), f) != data.size()) fail(path, "read error");
  return data;
}

// ---------------------------------------------------------------------------------------------------------
// PLY header

std::vector<std::string> split_ws(const std::string& line) {
  std::vector<std::string> out;
  std::istringstream ss(line);
  std::string w;
  while (ss >> w) out.push_back(w);
  return out;
}

bool parse_u64(const std::string& s, std::uint64_t* v) {
  if (s.empty()) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), *v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

Header parse_header(const std::string& path, const Bytes& data) {
  if (data.empty()) fail(path, "not a PLY file (empty file)");
  if (data.size() < 3 || std::memcmp(data.data(), "ply", 3) != 0) fail(path, "not a PLY file (bad magic, expected 'ply')");
  Header h;
  bool have_format = false, done = false;
  std::size_t pos = 0, line_no = 0;
  const std::size_t limit = std::min(data.size(), kMaxHeaderBytes);
  while (pos < limit) {
    const void* nl = std::memchr(data.data() + pos, '\n', limit - pos);
    if (!nl) break;
    const std::size_t end = static_cast<const char*>(nl) - data.data();
    std::string line(data.data() + pos, end - pos);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    pos = end + 1;
    ++line_no;
    const std::string where = "header line " + std::to_string(line_no) + ": ";
    if (line_no == 1) {
      if (line != "ply") fail(path, "not a PLY file (bad magic, expected 'ply')");
      continue;
    }
    const std::vector<std::string> w = split_ws(line);
    if (w.empty()) continue;
    if (w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "end_header") {
      done = true;
      break;
    }
    if (w[0] == "format") {
      if (w.size() != 3) fail(path, where + "malformed format line '" + line + "'");
      if (w[1] == "ascii") h.ascii = true;
      else if (w[1] == "binary_little_endian") h.ascii = false;
      else if (w[1] == "binary_big_endian")
        fail(path, "unsupported PLY format binary_big_endian (only binary_little_endian and ascii are supported)");
      else fail(path, where + "unknown PLY format '" + w[1] + "'");
      have_format = true;
    } else if (w[0] == "element") {
      if (w.size() != 3) fail(path, where + "malformed element line '" + line + "'");
      Element e;
      e.name = w[1];
      if (!parse_u64(w[2], &e.count)) fail(path, where + "element '" + w[1] + "': bad count '" + w[2] + "'");
      h.elements.push_back(e);
    } else if (w[0] == "property") {
      if (h.elements.empty()) fail(path, where + "property before any element");
      Property p;
      if (w.size() >= 2 && w[1] == "list") {
        if (w.size() != 5) fail(path, where + "malformed list property line '" + line + "'");
        p.is_list = true;
        if (!parse_type(w[2], &p.count_type)) fail(path, where + "unsupported property type '" + w[2] + "'");
        if (!is_integer_type(p.count_type)) fail(path, where + "list count type must be an integer, got '" + w[2] + "'");
        if (!parse_type(w[3], &p.type)) fail(path, where + "unsupported property type '" + w[3] + "'");
        p.name = w[4];
      } else {
        if (w.size() != 3) fail(path, where + "malformed property line '" + line + "'");
        if (!parse_type(w[1], &p.type))
          fail(path, where + "unsupported property type '" + w[1] + "' for property '" + w[2] + "'");
        p.name = w[2];
      }
      Element& e = h.elements.back();
      if (e.find(p.name) >= 0) fail(path, where + "duplicate property '" + p.name + "' in element '" + e.name + "'");
      e.props.push_back(p);
    } else {
      fail(path, where + "unknown header keyword '" + w[0] + "'");
    }
  }
  if (!done) {
    if (data.size() > kMaxHeaderBytes) fail(path, "PLY header longer than 1 MiB (no end_header line)");
    fail(path, "truncated header (no end_header line)");
  }
  if (!have_format) fail(path, "PLY header has no format line");
  for (auto& e : h.elements) {
    std::size_t off = 0;
    for (auto& p : e.props) {
      p.offset = off;
      off += p.is_list ? type_size(p.count_type) : type_size(p.type);
    }
  }
  h.bytes = pos;
  h.body_line = line_no + 1;
  return h;
}

// ---------------------------------------------------------------------------------------------------------
// Decoding

// double -> float without undefined behaviour: magnitudes beyond float range become +-inf (then dropped).
inline float narrow(double v) {
  if (v > std::numeric_limits<float>::max()) return std::numeric_limits<float>::infinity();
  if (v < -std::numeric_limits<float>::max()) return -std::numeric_limits<float>::infinity();
  return float(v);
}

float load_as_float(const char* p, PType t) {
  switch (t) {
    case PType::kInt8: { std::int8_t v; std::memcpy(&v, p, 1); return float(v); }
    case PType::kUInt8: { std::uint8_t v; std::memcpy(&v, p, 1); return float(v); }
    case PType::kInt16: { std::int16_t v; std::memcpy(&v, p, 2); return float(v); }
    case PType::kUInt16: { std::uint16_t v; std::memcpy(&v, p, 2); return float(v); }
    case PType::kInt32: { std::int32_t v; std::memcpy(&v, p, 4); return float(v); }
    case PType::kUInt32: { std::uint32_t v; std::memcpy(&v, p, 4); return float(v); }
    case PType::kFloat32: { float v; std::memcpy(&v, p, 4); return v; }
    case PType::kFloat64: { double v; std::memcpy(&v, p, 8); return narrow(v); }
  }
  return 0.0f;
}

// A list count, as an unsigned number; negative counts are reported as errors by the caller.
inline bool load_count(const char* p, PType t, std::uint64_t* n) {
  std::int64_t v = 0;
  switch (t) {
    case PType::kInt8: { std::int8_t x; std::memcpy(&x, p, 1); v = x; break; }
    case PType::kUInt8: { std::uint8_t x; std::memcpy(&x, p, 1); v = x; break; }
    case PType::kInt16: { std::int16_t x; std::memcpy(&x, p, 2); v = x; break; }
    case PType::kUInt16: { std::uint16_t x; std::memcpy(&x, p, 2); v = x; break; }
    case PType::kInt32: { std::int32_t x; std::memcpy(&x, p, 4); v = x; break; }
    case PType::kUInt32: { std::uint32_t x; std::memcpy(&x, p, 4); v = x; break; }
    default: return false;
  }
  if (v < 0) return false;
  *n = std::uint64_t(v);
  return true;
}

// Which vertex properties go where: slot s of the decoded row comes from vertex property src[s].
// Slot order: x y z | scale_0..2 | rot_0..3 | opacity | f_dc_0..2 | f_rest_0..R-1 (file order) | nx ny nz.
struct VertexPlan {
  int sh_degree = 0;
  int num_rest = 0;
  bool normals = false;
  std::vector<int> src;
  static constexpr int kRestBegin = 14;
  int num_used() const { return kRestBegin + num_rest; }  // slots that must be finite
};

VertexPlan plan_vertex(const std::string& path, const Element& v) {
  for (const auto& p : v.props)
    if (p.is_list) fail(path, "list property '" + p.name + "' in element 'vertex' is not supported");
  VertexPlan plan;
  auto need = [&](const std::string& name) {
    const int i = v.find(name);
    if (i < 0) fail(path, "missing required property '" + name + "' in element 'vertex'");
    plan.src.push_back(i);
  };
  for (const char* n : {"x", "y", "z", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3", "opacity",
                        "f_dc_0", "f_dc_1", "f_dc_2"})
    need(n);
  int num_rest = 0;
  for (const auto& p : v.props)
    if (p.name.rfind("f_rest_", 0) == 0) ++num_rest;
  switch (num_rest) {
    case 0: plan.sh_degree = 0; break;
    case 9: plan.sh_degree = 1; break;
    case 24: plan.sh_degree = 2; break;
    case 45: plan.sh_degree = 3; break;
    default:
      fail(path, "unsupported number of f_rest properties: " + std::to_string(num_rest) +
                     " (expected 0, 9, 24 or 45 for SH degree 0..3)");
  }
  plan.num_rest = num_rest;
  for (int j = 0; j < num_rest; ++j) {
    const int i = v.find("f_rest_" + std::to_string(j));
    if (i < 0)
      fail(path, "f_rest properties are not numbered 0.." + std::to_string(num_rest - 1) + ": missing 'f_rest_" +
                     std::to_string(j) + "'");
    plan.src.push_back(i);
  }
  const int nx = v.find("nx"), ny = v.find("ny"), nz = v.find("nz");
  plan.normals = nx >= 0 && ny >= 0 && nz >= 0;
  if (plan.normals) plan.src.insert(plan.src.end(), {nx, ny, nz});
  return plan;
}

// Stores one decoded row (slot order above) as Gaussian i.
inline void store_row(const VertexPlan& plan, const float* s, std::size_t i, GaussianCloud* c) {
  c->means[i] = Eigen::Vector3f(s[0], s[1], s[2]);
  c->log_scales[i] = Eigen::Vector3f(s[3], s[4], s[5]);
  c->rotations[i] = Eigen::Vector4f(s[6], s[7], s[8], s[9]);
  c->opacity_logits[i] = s[10];
  const int K = (plan.sh_degree + 1) * (plan.sh_degree + 1);
  float* sh = c->sh.data() + i * std::size_t(K) * 3;
  for (int ch = 0; ch < 3; ++ch) sh[ch] = s[11 + ch];
  // File: f_rest[c * (K-1) + (k-1)] (channel-major). Memory: sh[k * 3 + c] (coefficient-major).
  for (int ch = 0; ch < 3; ++ch)
    for (int k = 1; k < K; ++k) sh[k * 3 + ch] = s[VertexPlan::kRestBegin + ch * (K - 1) + (k - 1)];
  if (plan.normals) {
    const float* n = s + plan.num_used();
    c->normals[i] = Eigen::Vector3f(n[0], n[1], n[2]);
  }
}

// Drops Gaussians with a non-finite used value, keeping order. Returns the number dropped.
std::size_t drop_nonfinite(GaussianCloud* c) {
  const std::size_t n = c->size();
  const std::size_t shn = std::size_t(c->num_sh_coeffs()) * 3;
  auto finite = [&](std::size_t i) {
    // +inf opacity logits are what exporters write for fully opaque splats: opacity 1 (sigmoid(+inf)), kept.
    const float o = c->opacity_logits[i];
    if (!c->means[i].allFinite() || !c->log_scales[i].allFinite() || !c->rotations[i].allFinite() ||
        !(std::isfinite(o) || o == std::numeric_limits<float>::infinity()))
      return false;
    const float* sh = c->sh.data() + i * shn;
    for (std::size_t k = 0; k < shn; ++k)
      if (!std::isfinite(sh[k])) return false;
    return true;
  };
  std::size_t out = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!finite(i)) continue;
    if (out != i) {
      c->means[out] = c->means[i];
      c->log_scales[out] = c->log_scales[i];
      c->rotations[out] = c->rotations[i];
      c->opacity_logits[out] = c->opacity_logits[i];
      std::copy_n(c->sh.data() + i * shn, shn, c->sh.data() + out * shn);
      if (!c->normals.empty()) c->normals[out] = c->normals[i];
    }
    ++out;
  }
  if (out != n) {
    c->means.resize(out);
    c->log_scales.resize(out);
    c->rotations.resize(out);
    c->opacity_logits.resize(out);
    c->sh.resize(out * shn);
    if (!c->normals.empty()) c->normals.resize(out);
  }
  return n - out;
}

void finish_read(const std::string& path, GaussianCloud* cloud, std::size_t num_read, SplatReadReport* report) {
  const std::size_t dropped = drop_nonfinite(cloud);
  if (dropped > 0)
    std::cerr << "warning: " << path << ": dropped " << dropped << " of " << num_read
              << " Gaussians with non-finite values\n";
  if (report) {
    report->num_read = num_read;
    report->num_dropped_nonfinite = dropped;
  }
}

// Byte size of a binary element starting at body[pos]; walks list rows (each at least one byte, so the walk is
// bounded by the file size).
std::size_t binary_element_bytes(const std::string& path, const Element& e, const char* body, std::size_t pos,
                                 std::size_t body_size) {
  const std::size_t avail = body_size - pos;
  const std::size_t row = e.row_bytes();
  auto truncated = [&]() {
    fail(path, "truncated body: element '" + e.name + "' (" + std::to_string(e.count) + " rows) needs more bytes than the " +
                   std::to_string(body_size) + " after the header");
  };
  if (!e.has_lists()) {
    if (row == 0) return 0;
    if (e.count > avail / row) truncated();
    return std::size_t(e.count) * row;
  }
  if (e.count > avail / std::max<std::size_t>(row, 1)) truncated();
  std::size_t p = pos;
  for (std::uint64_t r = 0; r < e.count; ++r) {
    for (const auto& prop : e.props) {
      if (!prop.is_list) {
        const std::size_t sz = type_size(prop.type);
        if (body_size - p < sz) truncated();
        p += sz;
        continue;
      }
      const std::size_t csz = type_size(prop.count_type);
      if (body_size - p < csz) truncated();
      std::uint64_t n = 0;
      if (!load_count(body + p, prop.count_type, &n))
        fail(path, "negative list count in property '" + prop.name + "' of element '" + e.name + "' row " + std::to_string(r));
      p += csz;
      const std::size_t isz = type_size(prop.type);
      if (n > (body_size - p) / isz) truncated();
      p += std::size_t(n) * isz;
    }
  }
  return p - pos;
}

GaussianCloud read_ply_binary(const std::string& path, const Bytes& data, const Header& h,
                              int vertex_elem, const VertexPlan& plan, SplatReadReport* report) {
  if (!host_is_little_endian()) fail(path, "binary PLY reading needs a little-endian host");
  const char* body = data.data() + h.bytes;
  const std::size_t body_size = data.size() - h.bytes;
  std::size_t pos = 0, vertex_pos = 0;
  for (std::size_t e = 0; e < h.elements.size(); ++e) {
    if (int(e) == vertex_elem) vertex_pos = pos;
    pos += binary_element_bytes(path, h.elements[e], body, pos, body_size);
  }
  if (pos != body_size)
    fail(path, "body/header size mismatch: the header describes " + std::to_string(pos) + " bytes of data but " +
                   std::to_string(body_size) + " follow it");

  const Element& v = h.elements[vertex_elem];
  const std::size_t n = std::size_t(v.count);
  const std::size_t row = v.row_bytes();
  GaussianCloud cloud;
  cloud.resize(n, plan.sh_degree, plan.normals);
  const int num_slots = int(plan.src.size());
  std::vector<std::size_t> off(num_slots);
  std::vector<PType> type(num_slots);
  bool all_float = true;
  for (int s = 0; s < num_slots; ++s) {
    off[s] = v.props[plan.src[s]].offset;
    type[s] = v.props[plan.src[s]].type;
    all_float = all_float && type[s] == PType::kFloat32;
  }
  const char* vbody = body + vertex_pos;
#pragma omp parallel
  {
    std::vector<float> slots(num_slots);
#pragma omp for schedule(static)
    for (std::ptrdiff_t ii = 0; ii < std::ptrdiff_t(n); ++ii) {
      const std::size_t i = std::size_t(ii);
      const char* r = vbody + i * row;
      if (all_float)
        for (int s = 0; s < num_slots; ++s) std::memcpy(&slots[s], r + off[s], 4);
      else
        for (int s = 0; s < num_slots; ++s) slots[s] = load_as_float(r + off[s], type[s]);
      store_row(plan, slots.data(), i, &cloud);
    }
  }
  finish_read(path, &cloud, n, report);
  return cloud;
}

// Whitespace-separated tokens of an ASCII PLY body, with line numbers for error messages.
class AsciiTokens {
 public:
  AsciiTokens(const std::string& path, const char* begin, const char* end, std::size_t first_line)
      : path_(path), p_(begin), end_(end), line_(first_line) {}

  // Next token; fails with "truncated body" naming what was expected when none is left.
  std::pair<const char*, const char*> next(const char* expected) {
    skip_ws();
    if (p_ == end_) fail(path_, std::string("truncated body: reached the end of the file while reading ") + expected);
    const char* b = p_;
    while (p_ != end_ && !is_ws(*p_)) ++p_;
    return {b, p_};
  }
  bool at_end() {
    skip_ws();
    return p_ == end_;
  }
  std::size_t line() const { return line_; }

  float parse_float(PType t, const char* what) {
    auto [b, e] = next(what);
    if (is_integer_type(t)) return float(parse_int(b, e, t, what));
    if (b != e && *b == '+') ++b;
    if (t == PType::kFloat32) {
      float v = 0;
      const auto r = std::from_chars(b, e, v);
      if (r.ptr == e && r.ec == std::errc()) return v;
      if (r.ptr == e && r.ec == std::errc::result_out_of_range) return narrow(parse_double_range(b, e, what));
    } else {
      double v = 0;
      const auto r = std::from_chars(b, e, v);
      if (r.ptr == e && (r.ec == std::errc() || r.ec == std::errc::result_out_of_range))
        return r.ec == std::errc() ? narrow(v) : narrow(parse_double_range(b, e, what));
    }
    bad_number(b, e, what);
  }
  std::int64_t parse_int(const char* b, const char* e, PType t, const char* what) {
    const char* s = (b != e && *b == '+') ? b + 1 : b;
    std::int64_t v = 0;
    const auto r = std::from_chars(s, e, v);
    if (r.ptr != e || r.ec != std::errc()) bad_number(b, e, what);
    std::int64_t lo = 0, hi = 0;
    switch (t) {
      case PType::kInt8: lo = INT8_MIN; hi = INT8_MAX; break;
      case PType::kUInt8: lo = 0; hi = UINT8_MAX; break;
      case PType::kInt16: lo = INT16_MIN; hi = INT16_MAX; break;
      case PType::kUInt16: lo = 0; hi = UINT16_MAX; break;
      case PType::kInt32: lo = INT32_MIN; hi = INT32_MAX; break;
      case PType::kUInt32: lo = 0; hi = UINT32_MAX; break;
      default: break;
    }
    if (v < lo || v > hi) fail(path_, "line " + std::to_string(line_) + ": " + what + ": value '" + std::string(b, e) +
                                          "' out of range for its integer type");
    return v;
  }

 private:
  static bool is_ws(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v'; }
  void skip_ws() {
    while (p_ != end_ && is_ws(*p_)) {
      if (*p_ == '\n') ++line_;
      ++p_;
    }
  }
  // Magnitudes beyond float range: the double value rounds to +-inf or a float denormal/zero, as strtof would.
  double parse_double_range(const char* b, const char* e, const char* what) {
    double d = 0;
    const auto r = std::from_chars(b, e, d);
    if (r.ptr != e) bad_number(b, e, what);
    if (r.ec == std::errc::result_out_of_range) {  // beyond double as well: decide by the exponent's sign
      const std::string s(b, e);
      const auto epos = s.find_first_of("eE");
      const bool tiny = epos != std::string::npos && s.find('-', epos) != std::string::npos;
      const bool neg = !s.empty() && s[0] == '-';
      d = tiny ? 0.0 : std::numeric_limits<double>::infinity();
      if (neg) d = -d;
    }
    return d;
  }
  [[noreturn]] void bad_number(const char* b, const char* e, const char* what) {
    std::string tok(b, std::min<std::size_t>(std::size_t(e - b), 40));
    fail(path_, "line " + std::to_string(line_) + ": malformed number '" + tok + "' for " + what);
  }

  const std::string& path_;
  const char* p_;
  const char* end_;
  std::size_t line_;
};

GaussianCloud read_ply_ascii(const std::string& path, const Bytes& data, const Header& h, int vertex_elem,
                             const VertexPlan& plan, SplatReadReport* report) {
  const std::size_t body_size = data.size() - h.bytes;
  const Element& v = h.elements[vertex_elem];
  // Every value takes at least one character and one separator (the last may lack the separator).
  const std::uint64_t min_chars = v.count * 2 * v.props.size();
  if (v.count > 0 && min_chars > body_size + 1)
    fail(path, "truncated body: " + std::to_string(v.count) + " vertices with " + std::to_string(v.props.size()) +
                   " properties cannot fit in the " + std::to_string(body_size) + " bytes after the header");
  AsciiTokens tok(path, data.data() + h.bytes, data.data() + data.size(), h.body_line);
  GaussianCloud cloud;
  const std::size_t n = std::size_t(v.count);
  cloud.resize(n, plan.sh_degree, plan.normals);
  std::vector<float> values(v.props.size()), slots(plan.src.size());
  std::vector<std::string> what(v.props.size());
  for (std::size_t p = 0; p < v.props.size(); ++p) what[p] = "vertex property '" + v.props[p].name + "'";
  for (std::size_t e = 0; e < h.elements.size(); ++e) {
    const Element& el = h.elements[e];
    if (int(e) == vertex_elem) {
      for (std::size_t i = 0; i < n; ++i) {
        for (std::size_t p = 0; p < v.props.size(); ++p) values[p] = tok.parse_float(v.props[p].type, what[p].c_str());
        for (std::size_t s = 0; s < plan.src.size(); ++s) slots[s] = values[plan.src[s]];
        store_row(plan, slots.data(), i, &cloud);
      }
      continue;
    }
    const std::string ewhat = "element '" + el.name + "'";
    if (el.props.empty()) continue;  // rows without properties hold no tokens
    for (std::uint64_t r = 0; r < el.count; ++r) {
      for (const auto& prop : el.props) {
        if (!prop.is_list) {
          tok.parse_float(prop.type, ewhat.c_str());
          continue;
        }
        auto [b, end] = tok.next(ewhat.c_str());
        const std::int64_t cnt = tok.parse_int(b, end, prop.count_type, ewhat.c_str());
        if (cnt < 0) fail(path, "line " + std::to_string(tok.line()) + ": negative list count in " + ewhat);
        for (std::int64_t k = 0; k < cnt; ++k) tok.parse_float(prop.type, ewhat.c_str());
      }
    }
  }
  if (!tok.at_end())
    fail(path, "body/header size mismatch: data continues after the last element the header describes (line " +
                   std::to_string(tok.line()) + ")");
  finish_read(path, &cloud, n, report);
  return cloud;
}

// ---------------------------------------------------------------------------------------------------------
// Writing

void check_cloud(const std::string& path, const GaussianCloud& c) {
  const std::size_t n = c.size();
  if (c.sh_degree < 0 || c.sh_degree > 3)
    throw Error(path + ": cannot write a cloud with SH degree " + std::to_string(c.sh_degree));
  if (c.log_scales.size() != n || c.rotations.size() != n || c.opacity_logits.size() != n ||
      c.sh.size() != n * std::size_t(c.num_sh_coeffs()) * 3 || (!c.normals.empty() && c.normals.size() != n))
    throw Error(path + ": cannot write an inconsistent GaussianCloud (array sizes differ)");
}

std::string ply_header(const GaussianCloud& c, PlyFormat format) {
  std::string h = "ply\nformat ";
  h += format == PlyFormat::kAscii ? "ascii 1.0\n" : "binary_little_endian 1.0\n";
  h += "element vertex " + std::to_string(c.size()) + "\n";
  auto prop = [&](const std::string& name) { h += "property float " + name + "\n"; };
  for (const char* n : {"x", "y", "z"}) prop(n);
  if (!c.normals.empty())
    for (const char* n : {"nx", "ny", "nz"}) prop(n);
  for (int i = 0; i < 3; ++i) prop("f_dc_" + std::to_string(i));
  for (int i = 0; i < 3 * (c.num_sh_coeffs() - 1); ++i) prop("f_rest_" + std::to_string(i));
  prop("opacity");
  for (int i = 0; i < 3; ++i) prop("scale_" + std::to_string(i));
  for (int i = 0; i < 4; ++i) prop("rot_" + std::to_string(i));
  h += "end_header\n";
  return h;
}

// One Gaussian in INRIA property order.
void pack_row(const GaussianCloud& c, std::size_t i, float* out) {
  const int K = c.num_sh_coeffs();
  float* o = out;
  for (int a = 0; a < 3; ++a) *o++ = c.means[i][a];
  if (!c.normals.empty())
    for (int a = 0; a < 3; ++a) *o++ = c.normals[i][a];
  const float* sh = c.sh_of(i);
  for (int ch = 0; ch < 3; ++ch) *o++ = sh[ch];
  for (int ch = 0; ch < 3; ++ch)
    for (int k = 1; k < K; ++k) *o++ = sh[k * 3 + ch];
  *o++ = c.opacity_logits[i];
  for (int a = 0; a < 3; ++a) *o++ = c.log_scales[i][a];
  for (int a = 0; a < 4; ++a) *o++ = c.rotations[i][a];
}

// INRIA layout or, when the header has the chunk element, PlayCanvas compressed PLY.
GaussianCloud decode_ply(const std::string& path, const Bytes& data, SplatReadReport* report) {
  const Header h = parse_header(path, data);
  if (is_compressed_ply(h)) {
    if (report) report->format = SplatFormat::kCompressedPly;
    return decode_compressed_ply(path, data, h, report);
  }
  if (report) report->format = SplatFormat::kInriaPly;
  int vertex_elem = -1;
  for (std::size_t e = 0; e < h.elements.size(); ++e)
    if (h.elements[e].name == "vertex") {
      if (vertex_elem >= 0) fail(path, "more than one 'vertex' element");
      vertex_elem = int(e);
    }
  if (vertex_elem < 0) fail(path, "no 'vertex' element in the PLY header");
  const Element& v = h.elements[vertex_elem];
  if (v.count > kMaxGaussians)
    fail(path, "vertex count " + std::to_string(v.count) + " exceeds the limit of " + std::to_string(kMaxGaussians));
  const VertexPlan plan = plan_vertex(path, v);
  // Both decoders check the count against the bytes present before allocating the cloud.
  return h.ascii ? read_ply_ascii(path, data, h, vertex_elem, plan, report)
                 : read_ply_binary(path, data, h, vertex_elem, plan, report);
}

GaussianCloud decode_antimatter_splat(const std::string& path, const Bytes& data, SplatReadReport* report) {
  if (report) report->format = SplatFormat::kAntimatterSplat;
  constexpr std::size_t kRow = 32;
  if (data.size() % kRow != 0)
    fail(path, "file size " + std::to_string(data.size()) + " bytes is not a multiple of 32 (antimatter15 .splat rows)");
  const std::size_t n = data.size() / kRow;
  if (n > kMaxGaussians)
    fail(path, "splat count " + std::to_string(n) + " exceeds the limit of " + std::to_string(kMaxGaussians));
  GaussianCloud cloud;
  cloud.resize(n, 0, false);
  // Alpha is clamped so that 0 and 255 map to finite logits.
  constexpr float kAlphaMin = 0.5f / 255.0f, kAlphaMax = 1.0f - 1e-6f;
  for (std::size_t i = 0; i < n; ++i) {
    const char* r = data.data() + i * kRow;
    float f[6];
    std::memcpy(f, r, sizeof f);
    const unsigned char* b = reinterpret_cast<const unsigned char*>(r + 24);
    cloud.means[i] = Eigen::Vector3f(f[0], f[1], f[2]);
    cloud.log_scales[i] = Eigen::Vector3f(std::log(f[3]), std::log(f[4]), std::log(f[5]));
    for (int c = 0; c < 3; ++c) cloud.sh[i * 3 + c] = color_to_sh_dc(b[c] / 255.0f);
    cloud.opacity_logits[i] = opacity_to_logit(std::clamp(b[3] / 255.0f, kAlphaMin, kAlphaMax));
    cloud.rotations[i] = Eigen::Vector4f((b[4] - 128) / 128.0f, (b[5] - 128) / 128.0f, (b[6] - 128) / 128.0f,
                                         (b[7] - 128) / 128.0f);
  }
  finish_read(path, &cloud, n, report);
  return cloud;
}

std::string lower_name(const std::string& path) {
  std::string s = fs::path(path).filename().string();
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char ch) { return char(std::tolower(ch)); });
  return s;
}

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

// By content: 'ply' (INRIA or compressed PLY, told apart by the header), gzip (SPZ v1-3), 'NGSP' (SPZ v4); a file
// without any of these is an antimatter15 .splat only if its name says so (that format has no magic bytes).
std::optional<SplatFormat> sniff(const std::string& path, const Bytes& data) {
  const unsigned char* b = data.bytes();
  if (data.size() >= 3 && std::memcmp(b, "ply", 3) == 0) return SplatFormat::kInriaPly;  // or compressed
  if (data.size() >= 2 && b[0] == 0x1f && b[1] == 0x8b) return SplatFormat::kSpz;
  if (data.size() >= 4 && std::memcmp(b, "NGSP", 4) == 0) return SplatFormat::kSpz;
  if (ends_with(lower_name(path), ".splat")) return SplatFormat::kAntimatterSplat;
  return std::nullopt;
}

std::string head_hex(const Bytes& data) {
  std::string s;
  char buf[4];
  for (std::size_t i = 0; i < std::min<std::size_t>(4, data.size()); ++i) {
    std::snprintf(buf, sizeof buf, "%02x", data.bytes()[i]);
    if (i) s += ' ';
    s += buf;
  }
  return s.empty() ? "(empty file)" : s;
}

}  // namespace splat_detail

using namespace splat_detail;

// ---------------------------------------------------------------------------------------------------------

const char* splat_format_name(SplatFormat f) {
  switch (f) {
    case SplatFormat::kInriaPly: return "3DGS PLY (INRIA layout)";
    case SplatFormat::kCompressedPly: return "compressed PLY (PlayCanvas)";
    case SplatFormat::kSpz: return "SPZ (Niantic)";
    case SplatFormat::kAntimatterSplat: return "antimatter15 .splat";
  }
  return "unknown";
}

GaussianCloud read_splats(const std::string& path, SplatReadReport* report) {
  const Bytes data = read_whole_file(path);
  const std::optional<SplatFormat> f = sniff(path, data);
  if (!f)
    fail(path, "not a splat file this reader knows: it starts with bytes " + head_hex(data) +
                   "; expected a PLY ('ply'), SPZ (gzip 1f 8b, or 'NGSP') or an antimatter15 file named *.splat");
  switch (*f) {
    case SplatFormat::kInriaPly:
    case SplatFormat::kCompressedPly: return decode_ply(path, data, report);
    case SplatFormat::kSpz: return decode_spz(path, data, report);
    case SplatFormat::kAntimatterSplat: return decode_antimatter_splat(path, data, report);
  }
  fail(path, "unreachable splat format");
}

GaussianCloud read_ply(const std::string& path, SplatReadReport* report) {
  return decode_ply(path, read_whole_file(path), report);
}

GaussianCloud read_antimatter_splat(const std::string& path, SplatReadReport* report) {
  return decode_antimatter_splat(path, read_whole_file(path), report);
}

SplatFormat splat_format_for_path(const std::string& path) {
  const std::string name = lower_name(path);
  if (ends_with(name, ".compressed.ply")) return SplatFormat::kCompressedPly;
  if (ends_with(name, ".ply")) return SplatFormat::kInriaPly;
  if (ends_with(name, ".spz")) return SplatFormat::kSpz;
  if (ends_with(name, ".splat")) return SplatFormat::kAntimatterSplat;
  throw Error(path + ": cannot tell the splat format from the name (expected .ply, .compressed.ply, .spz or .splat)");
}

void write_splats(const std::string& path, const GaussianCloud& cloud, const SplatWriteOptions& options) {
  switch (options.format ? *options.format : splat_format_for_path(path)) {
    case SplatFormat::kInriaPly: return write_ply(path, cloud, options.ply_format);
    case SplatFormat::kCompressedPly: return write_compressed_ply(path, cloud);
    case SplatFormat::kSpz: return write_spz(path, cloud, options.spz_version);
    case SplatFormat::kAntimatterSplat: return write_antimatter_splat(path, cloud);
  }
}

void write_antimatter_splat(const std::string& path, const GaussianCloud& cloud) {
  check_cloud(path, cloud);
  if (!host_is_little_endian()) throw Error(path + ": .splat writing needs a little-endian host");
  std::string out(cloud.size() * 32, '\0');
  auto byte = [](float v) { return v > 0.0f ? static_cast<unsigned char>(std::min(std::lround(v * 255.0f), 255L)) : 0; };
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    char* r = out.data() + i * 32;
    const Eigen::Vector3f s = cloud.scale(i), c = cloud.base_color(i);
    const float f[6] = {cloud.means[i].x(), cloud.means[i].y(), cloud.means[i].z(), s.x(), s.y(), s.z()};
    std::memcpy(r, f, sizeof f);
    unsigned char* b = reinterpret_cast<unsigned char*>(r + 24);
    for (int k = 0; k < 3; ++k) b[k] = byte(c[k]);
    b[3] = byte(cloud.opacity(i));
    const Eigen::Quaternionf q = cloud.rotation(i);
    const float wxyz[4] = {q.w(), q.x(), q.y(), q.z()};
    for (int k = 0; k < 4; ++k) b[4 + k] = byte((wxyz[k] * 128.0f + 128.0f) / 255.0f);
  }
  write_text_atomic(path, out);
}

void write_ply(const std::string& path, const GaussianCloud& cloud, PlyFormat format) {
  check_cloud(path, cloud);
  if (format == PlyFormat::kBinaryLittleEndian && !host_is_little_endian())
    throw Error(path + ": binary PLY writing needs a little-endian host");
  const std::size_t n = cloud.size();
  const std::size_t row = 3 + (cloud.normals.empty() ? 0 : 3) + 3 * std::size_t(cloud.num_sh_coeffs()) + 1 + 3 + 4;
  const std::string header = ply_header(cloud, format);

  write_file_atomic(path, [&](const std::string& tmp) {
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f) throw Error(path + ": cannot write: " + std::strerror(errno));
    bool ok = std::fwrite(header.data(), 1, header.size(), f) == header.size();
    if (format == PlyFormat::kBinaryLittleEndian) {
      // In blocks, so that the staging buffer stays small for huge clouds.
      constexpr std::size_t kBlock = 1 << 16;
      std::vector<float> buf(std::min(n, kBlock) * row);
      for (std::size_t b = 0; ok && b < n; b += kBlock) {
        const std::size_t m = std::min(kBlock, n - b);
        for (std::size_t i = 0; i < m; ++i) pack_row(cloud, b + i, buf.data() + i * row);
        ok = std::fwrite(buf.data(), sizeof(float), m * row, f) == m * row;
      }
    } else {
      std::vector<float> vals(row);
      std::string line;
      char num[64];
      for (std::size_t i = 0; ok && i < n; ++i) {
        pack_row(cloud, i, vals.data());
        line.clear();
        for (std::size_t k = 0; k < row; ++k) {
          // Shortest representation that reads back to the same float (exact round trip, locale-independent).
          const auto r = std::to_chars(num, num + sizeof num, vals[k]);
          if (k) line += ' ';
          line.append(num, r.ptr);
        }
        line += '\n';
        ok = std::fwrite(line.data(), 1, line.size(), f) == line.size();
      }
    }
    ok = (std::fclose(f) == 0) && ok;
    if (!ok) throw Error(path + ": write failed: " + std::strerror(errno));
  });
}

CloudStats compute_stats(const GaussianCloud& cloud) {
  CloudStats s;
  s.count = cloud.size();
  s.sh_degree = cloud.sh_degree;
  s.bounds = cloud.bounds();
  if (cloud.empty()) return s;
  double sum = 0;
  s.opacity_min = std::numeric_limits<float>::infinity();
  s.opacity_max = -std::numeric_limits<float>::infinity();
  std::vector<float> largest(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const float o = cloud.opacity(i);
    s.opacity_min = std::min(s.opacity_min, o);
    s.opacity_max = std::max(s.opacity_max, o);
    sum += o;
    largest[i] = std::exp(cloud.log_scales[i].maxCoeff());
  }
  s.opacity_mean = float(sum / double(cloud.size()));
  const auto mid = largest.begin() + largest.size() / 2;
  std::nth_element(largest.begin(), mid, largest.end());
  s.scale_median = *mid;
  s.scale_min = *std::min_element(largest.begin(), largest.end());
  s.scale_max = *std::max_element(largest.begin(), largest.end());
  return s;
}

std::string format_stats(const CloudStats& s) {
  char buf[512];
  std::string out;
  std::snprintf(buf, sizeof buf, "Gaussians:  %zu (SH degree %d)\n", s.count, s.sh_degree);
  out += buf;
  if (s.count == 0) return out;
  const Eigen::Vector3f lo = s.bounds.min(), hi = s.bounds.max(), ext = hi - lo;
  std::snprintf(buf, sizeof buf,
                "bounds:     min (%.3f, %.3f, %.3f)  max (%.3f, %.3f, %.3f)  size (%.3f, %.3f, %.3f) (file units)\n", lo.x(),
                lo.y(), lo.z(), hi.x(), hi.y(), hi.z(), ext.x(), ext.y(), ext.z());
  out += buf;
  std::snprintf(buf, sizeof buf, "opacity:    min %.4f  mean %.4f  max %.4f\n", s.opacity_min, s.opacity_mean,
                s.opacity_max);
  out += buf;
  std::snprintf(buf, sizeof buf, "scale (largest axis): min %.4g  median %.4g  max %.4g (file units)\n", s.scale_min,
                s.scale_median, s.scale_max);
  out += buf;
  return out;
}

}  // namespace gradnav
