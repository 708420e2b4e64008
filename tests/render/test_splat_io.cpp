// Splat file I/O: 3DGS PLY (binary and ASCII) and antimatter15 .splat (the other formats: test_splat_formats.cpp).
#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "core/error.h"
#include "render/splat_io.h"
#include "tests/render/splat_bytes.h"

using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

using gradnav::GaussianCloud;
using gradnav::test::error_of;
using gradnav::test::put;
using gradnav::test::write_file;

// A fresh directory per test, removed afterwards.
struct TempDir {
  fs::path dir;
  TempDir() {
    std::random_device rd;
    dir = fs::temp_directory_path() / ("gradnav_splat_io_" + std::to_string(rd()) + std::to_string(rd()));
    fs::create_directories(dir);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  std::string path(const std::string& name) const { return (dir / name).string(); }
};

// Random finite floats drawn from all bit patterns (denormals, -0, huge exponents): a strict test of exactness.
float random_finite_float(std::mt19937& rng) {
  std::uniform_int_distribution<std::uint32_t> bits;
  for (;;) {
    const std::uint32_t u = bits(rng);
    float f;
    std::memcpy(&f, &u, 4);
    if (std::isfinite(f)) return f;
  }
}

GaussianCloud random_cloud(std::size_t n, int degree, bool normals, unsigned seed) {
  std::mt19937 rng(seed);
  GaussianCloud c;
  c.resize(n, degree, normals);
  auto r = [&] { return random_finite_float(rng); };
  for (std::size_t i = 0; i < n; ++i) {
    c.means[i] = {r(), r(), r()};
    c.log_scales[i] = {r(), r(), r()};
    c.rotations[i] = {r(), r(), r(), r()};
    c.opacity_logits[i] = r();
    if (normals) c.normals[i] = {r(), r(), r()};
  }
  for (float& v : c.sh) v = r();
  return c;
}

template <typename V>
bool same_bits(const std::vector<V>& a, const std::vector<V>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(V)) == 0);
}

void require_bit_equal(const GaussianCloud& a, const GaussianCloud& b) {
  REQUIRE(a.sh_degree == b.sh_degree);
  REQUIRE(a.size() == b.size());
  CHECK(same_bits(a.means, b.means));
  CHECK(same_bits(a.log_scales, b.log_scales));
  CHECK(same_bits(a.rotations, b.rotations));
  CHECK(same_bits(a.opacity_logits, b.opacity_logits));
  CHECK(same_bits(a.sh, b.sh));
  CHECK(same_bits(a.normals, b.normals));
}

const std::vector<std::string> kRequired = {"x",       "y",       "z",     "f_dc_0", "f_dc_1", "f_dc_2", "opacity",
                                            "scale_0", "scale_1", "scale_2", "rot_0", "rot_1",  "rot_2",  "rot_3"};

// A binary header of float properties named `props` for `n` vertices.
std::string float_header(std::size_t n, const std::vector<std::string>& props,
                         const std::string& format = "binary_little_endian") {
  std::string h = "ply\nformat " + format + " 1.0\nelement vertex " + std::to_string(n) + "\n";
  for (const auto& p : props) h += "property float " + p + "\n";
  return h + "end_header\n";
}

// A minimal valid binary PLY with `n` vertices whose every value is 0.5.
std::string minimal_binary_ply(std::size_t n) {
  std::string s = float_header(n, kRequired);
  for (std::size_t i = 0; i < n * kRequired.size(); ++i) put<float>(&s, 0.5f);
  return s;
}

}  // namespace

TEST_CASE("binary PLY write -> read is bit-exact for SH degrees 0..3, with and without normals", "[splat_io]") {
  TempDir tmp;
  for (int degree = 0; degree <= 3; ++degree)
    for (bool normals : {false, true}) {
      INFO("degree " << degree << " normals " << normals);
      const GaussianCloud c = random_cloud(257, degree, normals, unsigned(10 * degree + normals));
      const std::string path = tmp.path("cloud.ply");
      gradnav::write_ply(path, c);
      gradnav::SplatReadReport report;
      const GaussianCloud back = gradnav::read_ply(path, &report);
      require_bit_equal(c, back);
      CHECK(report.num_read == 257);
      CHECK(report.num_dropped_nonfinite == 0);
      // 4 bytes per float: 14 required + 3 normals + 3 (K-1) f_rest per Gaussian, after the header.
      const std::size_t floats = 14 + (normals ? 3 : 0) + 3 * ((degree + 1) * (degree + 1) - 1);
      CHECK(fs::file_size(path) > 257 * floats * 4);
      CHECK(fs::file_size(path) < 257 * floats * 4 + 2048);
    }
}

TEST_CASE("ASCII PLY write -> read is bit-exact for SH degrees 0..3, with and without normals", "[splat_io]") {
  TempDir tmp;
  for (int degree = 0; degree <= 3; ++degree)
    for (bool normals : {false, true}) {
      INFO("degree " << degree << " normals " << normals);
      const GaussianCloud c = random_cloud(65, degree, normals, unsigned(100 + 10 * degree + normals));
      const std::string path = tmp.path("cloud_ascii.ply");
      gradnav::write_ply(path, c, gradnav::PlyFormat::kAscii);
      require_bit_equal(c, gradnav::read_ply(path));
    }
}

TEST_CASE("write_ply uses the INRIA property order and replaces files atomically", "[splat_io]") {
  TempDir tmp;
  const std::string path = tmp.path("order.ply");
  gradnav::write_ply(path, random_cloud(2, 1, true, 7), gradnav::PlyFormat::kAscii);
  std::ifstream f(path);
  std::vector<std::string> names;
  std::string line;
  while (std::getline(f, line) && line != "end_header")
    if (line.rfind("property float ", 0) == 0) names.push_back(line.substr(15));
  std::vector<std::string> expected = {"x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2"};
  for (int j = 0; j < 9; ++j) expected.push_back("f_rest_" + std::to_string(j));
  for (const char* n : {"opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"})
    expected.push_back(n);
  CHECK(names == expected);

  // Overwriting leaves exactly the one file (no temp files behind) holding the new content.
  const GaussianCloud c2 = random_cloud(3, 0, false, 8);
  gradnav::write_ply(path, c2);
  CHECK(std::distance(fs::directory_iterator(tmp.dir), fs::directory_iterator()) == 1);
  require_bit_equal(c2, gradnav::read_ply(path));

  // An unwritable destination is an Error naming it, and the old file is untouched.
  const std::string bad = tmp.path("no_such_dir/x.ply");
  CHECK_THROWS_WITH(gradnav::write_ply(bad, c2), Contains(bad));
}

TEST_CASE("PLY properties are found by name in any order; extra properties, types and elements are skipped",
          "[splat_io]") {
  // Shuffled INRIA properties with extras of every type, a face element (with a list) before and an edge
  // element after the vertices.
  const std::vector<std::pair<std::string, std::string>> props = {
      {"uchar", "red"},    {"float", "rot_3"},   {"float", "opacity"}, {"double", "extra_d"}, {"float", "z"},
      {"float", "f_dc_2"}, {"float", "scale_1"}, {"short", "extra_s"}, {"float", "x"},       {"float", "rot_0"},
      {"float", "f_dc_0"}, {"float", "scale_2"}, {"float", "rot_2"},   {"int", "extra_i"},   {"float", "y"},
      {"float", "scale_0"}, {"float", "f_dc_1"}, {"float", "rot_1"},
  };
  // Value of property p of vertex i.
  auto value = [&](std::size_t i, std::size_t p) { return float(10 * i + p); };
  for (const bool ascii : {false, true}) {
    INFO((ascii ? "ascii" : "binary"));
    std::string s = std::string("ply\nformat ") + (ascii ? "ascii" : "binary_little_endian") + " 1.0\n" +
                    "comment made by hand\nelement face 2\nproperty list uchar int vertex_indices\n"
                    "property float quality\nelement vertex 3\n";
    for (const auto& p : props) s += "property " + p.first + " " + p.second + "\n";
    s += "element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n";
    // Faces: (3 indices, q=1.5) and (4 indices, q=2.5).
    if (ascii) {
      s += "3 0 1 2 1.5\n4 0 1 2 0 2.5\n";
    } else {
      put<std::uint8_t>(&s, 3);
      for (int k : {0, 1, 2}) put<std::int32_t>(&s, k);
      put<float>(&s, 1.5f);
      put<std::uint8_t>(&s, 4);
      for (int k : {0, 1, 2, 0}) put<std::int32_t>(&s, k);
      put<float>(&s, 2.5f);
    }
    for (std::size_t i = 0; i < 3; ++i) {
      for (std::size_t p = 0; p < props.size(); ++p) {
        const float v = value(i, p);
        const std::string& t = props[p].first;
        if (ascii) {
          s += std::to_string(int(v)) + (p + 1 < props.size() ? " " : "\n");
        } else if (t == "uchar") {
          put<std::uint8_t>(&s, std::uint8_t(v));
        } else if (t == "double") {
          put<double>(&s, v);
        } else if (t == "short") {
          put<std::int16_t>(&s, std::int16_t(v));
        } else if (t == "int") {
          put<std::int32_t>(&s, std::int32_t(v));
        } else {
          put<float>(&s, v);
        }
      }
    }
    if (ascii) s += "0 1\n";
    else {
      put<std::int32_t>(&s, 0);
      put<std::int32_t>(&s, 1);
    }
    TempDir tmp;
    const std::string path = tmp.path("shuffled.ply");
    write_file(path, s);
    const GaussianCloud c = gradnav::read_ply(path);
    REQUIRE(c.size() == 3);
    CHECK(c.sh_degree == 0);
    CHECK(c.normals.empty());
    auto idx = [&](const std::string& name) {
      for (std::size_t p = 0; p < props.size(); ++p)
        if (props[p].second == name) return p;
      FAIL("no property " << name);
      return std::size_t(0);
    };
    for (std::size_t i = 0; i < 3; ++i) {
      CHECK(c.means[i] == Eigen::Vector3f(value(i, idx("x")), value(i, idx("y")), value(i, idx("z"))));
      CHECK(c.log_scales[i] ==
            Eigen::Vector3f(value(i, idx("scale_0")), value(i, idx("scale_1")), value(i, idx("scale_2"))));
      CHECK(c.rotations[i] == Eigen::Vector4f(value(i, idx("rot_0")), value(i, idx("rot_1")), value(i, idx("rot_2")),
                                              value(i, idx("rot_3"))));
      CHECK(c.opacity_logits[i] == value(i, idx("opacity")));
      for (int ch = 0; ch < 3; ++ch) CHECK(c.sh_of(i)[ch] == value(i, idx("f_dc_" + std::to_string(ch))));
    }
  }
}

TEST_CASE("every PLY scalar type and alias is converted to float", "[splat_io]") {
  // Each required property gets a different type; all hold small integers so every type can represent them.
  const std::vector<std::string> types = {"char",  "int8",   "uchar", "uint8", "short",   "int16",  "ushort",
                                          "uint16", "int",   "int32", "uint",  "uint32",  "float32", "float64"};
  REQUIRE(types.size() == kRequired.size());
  std::string s = "ply\nformat binary_little_endian 1.0\nelement vertex 1\n";
  for (std::size_t p = 0; p < types.size(); ++p) s += "property " + types[p] + " " + kRequired[p] + "\n";
  s += "end_header\n";
  std::string ascii = "ply\nformat ascii 1.0\n" + s.substr(s.find("element"));
  for (std::size_t p = 0; p < types.size(); ++p) {
    const int v = int(p) + 1;
    const std::string& t = types[p];
    if (t == "char" || t == "int8") put<std::int8_t>(&s, std::int8_t(-v));
    else if (t == "uchar" || t == "uint8") put<std::uint8_t>(&s, std::uint8_t(v));
    else if (t == "short" || t == "int16") put<std::int16_t>(&s, std::int16_t(-v));
    else if (t == "ushort" || t == "uint16") put<std::uint16_t>(&s, std::uint16_t(v));
    else if (t == "int" || t == "int32") put<std::int32_t>(&s, -v);
    else if (t == "uint" || t == "uint32") put<std::uint32_t>(&s, std::uint32_t(v));
    else if (t == "float32") put<float>(&s, float(v));
    else put<double>(&s, double(v));
    const bool is_signed = t == "char" || t == "int8" || t == "short" || t == "int16" || t == "int" || t == "int32";
    ascii += std::to_string(is_signed ? -v : v) + " ";
  }
  ascii += "\n";
  TempDir tmp;
  for (const std::string& file : {s, ascii}) {
    write_file(tmp.path("types.ply"), file);
    const GaussianCloud c = gradnav::read_ply(tmp.path("types.ply"));
    REQUIRE(c.size() == 1);
    // kRequired order: x y z f_dc_0..2 opacity scale_0..2 rot_0..3, values +-(1..14).
    CHECK(c.means[0] == Eigen::Vector3f(-1, -2, 3));
    CHECK(Eigen::Vector3f(c.sh[0], c.sh[1], c.sh[2]) == Eigen::Vector3f(4, -5, -6));
    CHECK(c.opacity_logits[0] == 7);
    CHECK(c.log_scales[0] == Eigen::Vector3f(8, -9, -10));
    CHECK(c.rotations[0] == Eigen::Vector4f(11, 12, 13, 14));
  }
}

TEST_CASE("f_rest is channel-major in the file and coefficient-major in memory", "[splat_io]") {
  // Degree 1: K = 4, f_rest_j = 100 + j, so channel c, coefficient k >= 1 is f_rest[c * 3 + (k - 1)].
  std::string s = "ply\nformat ascii 1.0\nelement vertex 1\n";
  for (const auto& p : kRequired) s += "property float " + p + "\n";
  for (int j = 0; j < 9; ++j) s += "property float f_rest_" + std::to_string(j) + "\n";
  s += "end_header\n";
  for (std::size_t p = 0; p < kRequired.size(); ++p) s += "0.25 ";
  for (int j = 0; j < 9; ++j) s += std::to_string(100 + j) + " ";
  s += "\n";
  TempDir tmp;
  write_file(tmp.path("rest.ply"), s);
  const GaussianCloud c = gradnav::read_ply(tmp.path("rest.ply"));
  REQUIRE(c.sh_degree == 1);
  REQUIRE(c.sh.size() == 12);
  // Memory: sh[k * 3 + c].
  const std::vector<float> expected = {0.25f, 0.25f, 0.25f,  // k = 0: f_dc_0..2
                                       100,   103,   106,    // k = 1: channels r g b
                                       101,   104,   107,    // k = 2
                                       102,   105,   108};   // k = 3
  CHECK(c.sh == expected);
}

TEST_CASE("stored PLY values are pre-activation: scale = exp, opacity = sigmoid, colour = 0.5 + C0 f_dc",
          "[splat_io]") {
  std::string s = float_header(1, kRequired);
  // x y z f_dc_0..2 opacity scale_0..2 rot_0..3
  for (float v : {1.f, 2.f, 3.f, 1.f, 0.f, -1.f, 0.f, std::log(2.f), 0.f, std::log(0.5f), 2.f, 0.f, 0.f, 0.f})
    put<float>(&s, v);
  TempDir tmp;
  write_file(tmp.path("act.ply"), s);
  const GaussianCloud c = gradnav::read_ply(tmp.path("act.ply"));
  REQUIRE(c.size() == 1);
  CHECK(c.scale(0).isApprox(Eigen::Vector3f(2.f, 1.f, 0.5f)));
  CHECK(c.opacity(0) == Approx(0.5f));
  CHECK(c.rotation(0).coeffs().isApprox(Eigen::Quaternionf::Identity().coeffs()));
  const float C0 = float(gradnav::kSH_C0);
  CHECK(c.base_color(0).isApprox(Eigen::Vector3f(0.5f + C0, 0.5f, 0.5f - C0)));
}

TEST_CASE("antimatter15 .splat files are decoded into pre-activation values", "[splat_io]") {
  std::string s;
  // Splat 0: position (1, 2, 3), scale (0.5, 1, 2), RGBA (255, 0, 128, 255), rotation identity (w = 1).
  for (float v : {1.f, 2.f, 3.f, 0.5f, 1.f, 2.f}) put<float>(&s, v);
  for (int b : {255, 0, 128, 255, 255, 128, 128, 128}) put<std::uint8_t>(&s, std::uint8_t(b));
  // Splat 1: alpha 0 (clamped to a finite logit), rotation about x by 90 degrees: (w, x) = (0.707, 0.707).
  for (float v : {-1.f, 0.f, 0.f, 0.1f, 0.1f, 0.1f}) put<float>(&s, v);
  for (int b : {0, 255, 0, 0, 218, 218, 128, 128}) put<std::uint8_t>(&s, std::uint8_t(b));
  TempDir tmp;
  const std::string path = tmp.path("two.splat");
  write_file(path, s);
  gradnav::SplatReadReport report;
  const GaussianCloud c = gradnav::read_splats(path, &report);
  REQUIRE(c.size() == 2);
  CHECK(report.num_read == 2);
  CHECK(c.sh_degree == 0);
  CHECK(c.means[0] == Eigen::Vector3f(1, 2, 3));
  CHECK(c.scale(0).isApprox(Eigen::Vector3f(0.5f, 1.f, 2.f)));
  CHECK(c.base_color(0).isApprox(Eigen::Vector3f(1.f, 0.f, 128.f / 255.f), 1e-5f));
  CHECK(c.opacity(0) == Approx(1.0).margin(1e-5));
  CHECK(c.rotations[0].isApprox(Eigen::Vector4f(127.f / 128.f, 0, 0, 0)));
  CHECK(std::isfinite(c.opacity_logits[1]));
  CHECK(c.opacity(1) == Approx(0.5 / 255).margin(1e-6));
  CHECK(c.base_color(1).isApprox(Eigen::Vector3f(0.f, 1.f, 0.f), 1e-5f));
  const Eigen::Quaternionf q = c.rotation(1);
  CHECK(q.coeffs().isApprox(Eigen::Quaternionf(Eigen::AngleAxisf(float(M_PI / 2), Eigen::Vector3f::UnitX())).coeffs(),
                            1e-4f));
}

TEST_CASE("read_splats picks the format by content", "[splat_io]") {
  TempDir tmp;
  write_file(tmp.path("a.PLY"), minimal_binary_ply(2));
  CHECK(gradnav::read_splats(tmp.path("a.PLY")).size() == 2);
  std::string splat;
  for (int i = 0; i < 2; ++i) {
    for (float v : {0.f, 0.f, 0.f, 1.f, 1.f, 1.f}) put<float>(&splat, v);
    splat += std::string(8, '\x80');
  }
  write_file(tmp.path("a.splat"), splat);
  CHECK(gradnav::read_splats(tmp.path("a.splat")).size() == 2);
  // The name does not matter where the content has magic bytes...
  write_file(tmp.path("a.xyz"), minimal_binary_ply(2));
  gradnav::SplatReadReport report;
  CHECK(gradnav::read_splats(tmp.path("a.xyz"), &report).size() == 2);
  CHECK(report.format == gradnav::SplatFormat::kInriaPly);
  // ... and .splat, which has none, is read only under its own name.
  write_file(tmp.path("b.xyz"), splat);
  CHECK_THROWS_WITH(gradnav::read_splats(tmp.path("b.xyz")),
                    Contains(tmp.path("b.xyz")) && Contains("not a splat file this reader knows") &&
                        Contains("starts with bytes 00 00 00 00"));
}

TEST_CASE("bad splat files give an Error naming the file and the problem", "[splat_io]") {
  TempDir tmp;
  const std::string path = tmp.path("bad.ply");
  // Writes `bytes` to bad.ply, reads it and returns the error message.
  auto read_bad = [&](const std::string& bytes) {
    write_file(path, bytes);
    return error_of([&] { gradnav::read_ply(path); });
  };
  const std::string good = minimal_binary_ply(4);
  const std::string body_only = good.substr(good.find("end_header\n") + 11);

  SECTION("missing file") {
    const std::string missing = tmp.path("missing.ply");
    CHECK_THAT(error_of([&] { gradnav::read_ply(missing); }), Contains(missing) && Contains("does not exist"));
    CHECK_THAT(error_of([&] { gradnav::read_antimatter_splat(tmp.path("missing.splat")); }),
               Contains("missing.splat") && Contains("does not exist"));
  }
  SECTION("not a PLY") {
    CHECK_THAT(read_bad("PK\x03\x04 zip file"), Contains(path) && Contains("not a PLY file (bad magic"));
    CHECK_THAT(read_bad(""), Contains(path) && Contains("not a PLY file"));
    CHECK_THAT(read_bad("plywood\n"), Contains(path) && Contains("bad magic"));
  }
  SECTION("truncated header") {
    CHECK_THAT(read_bad(good.substr(0, good.find("end_header"))), Contains(path) && Contains("truncated header"));
    CHECK_THAT(read_bad("ply"), Contains(path) && Contains("truncated header"));
  }
  SECTION("truncated binary body") {
    CHECK_THAT(read_bad(good.substr(0, good.size() - 1)), Contains(path) && Contains("truncated body"));
    CHECK_THAT(read_bad(float_header(4, kRequired)), Contains(path) && Contains("truncated body"));
  }
  SECTION("binary body longer than the header says") {
    CHECK_THAT(read_bad(good + std::string(8, '\0')), Contains(path) && Contains("size mismatch"));
  }
  SECTION("truncated or overlong ASCII body") {
    std::string h = float_header(2, kRequired, "ascii");
    std::string row;
    for (std::size_t p = 0; p < kRequired.size(); ++p) row += "1 ";
    row += "\n";
    CHECK_THAT(read_bad(h + row + "1 2 3\n"), Contains(path) && Contains("truncated body"));
    CHECK_THAT(read_bad(h + row + row + "7\n"), Contains(path) && Contains("size mismatch"));
  }
  SECTION("missing required property") {
    std::vector<std::string> props = kRequired;
    props.erase(std::find(props.begin(), props.end(), "rot_2"));
    CHECK_THAT(read_bad(float_header(0, props)), Contains(path) && Contains("missing required property 'rot_2'"));
    CHECK_THAT(read_bad("ply\nformat ascii 1.0\nelement face 0\nend_header\n"),
               Contains(path) && Contains("no 'vertex' element"));
  }
  SECTION("unsupported format") {
    CHECK_THAT(read_bad(float_header(0, kRequired, "binary_big_endian")),
               Contains(path) && Contains("unsupported PLY format binary_big_endian"));
    CHECK_THAT(read_bad(float_header(0, kRequired, "utf8")), Contains(path) && Contains("unknown PLY format 'utf8'"));
  }
  SECTION("unsupported property type") {
    std::string h = float_header(0, kRequired);
    h.insert(h.find("end_header"), "property int64 id\n");
    CHECK_THAT(read_bad(h), Contains(path) && Contains("unsupported property type 'int64'"));
  }
  SECTION("list property in the vertex element") {
    std::string h = float_header(0, kRequired);
    h.insert(h.find("end_header"), "property list uchar int neighbours\n");
    CHECK_THAT(read_bad(h), Contains(path) && Contains("list property 'neighbours' in element 'vertex'"));
  }
  SECTION("absurd vertex counts are rejected before allocating") {
    // The header promises far more data than the file holds; these would need terabytes if trusted.
    std::string h = float_header(150'000'000, kRequired) + body_only;
    CHECK_THAT(read_bad(h), Contains(path) && Contains("truncated body"));
    CHECK_THAT(read_bad(float_header(150'000'000, kRequired, "ascii") + "1 2 3\n"),
               Contains(path) && Contains("truncated body"));
    CHECK_THAT(read_bad(float_header(18'000'000'000'000'000'000ull, kRequired)),
               Contains(path) && Contains("exceeds the limit"));
    std::string negative = float_header(0, kRequired);
    negative.replace(negative.find("vertex 0") + 7, 1, "-5");
    CHECK_THAT(read_bad(negative), Contains(path) && Contains("bad count '-5'"));
    // A huge element other than the vertices is walked against the file size too.
    const std::string vertex_header = float_header(4, kRequired);
    const std::string faces = "ply\nformat binary_little_endian 1.0\nelement face 4000000000\n"
                              "property list uchar int vertex_indices\n" +
                              vertex_header.substr(vertex_header.find("element"));
    CHECK_THAT(read_bad(faces + body_only), Contains(path) && Contains("truncated body"));
  }
  SECTION("malformed ASCII numbers") {
    std::string h = float_header(1, kRequired, "ascii");
    CHECK_THAT(read_bad(h + "1 2 3 4 5 6 7 8 9 1O 11 12 13 14\n"),
               Contains(path) && Contains("malformed number '1O'") && Contains("line 19"));
    CHECK_THAT(read_bad(h + "1 2 3 4 5 6 7 8 9 10 11 12 13 0x5\n"), Contains(path) && Contains("malformed number"));
  }
  SECTION("SH degree from the f_rest count") {
    std::vector<std::string> props = kRequired;
    for (int j = 0; j < 10; ++j) props.push_back("f_rest_" + std::to_string(j));
    CHECK_THAT(read_bad(float_header(0, props)),
               Contains(path) && Contains("number of f_rest properties: 10"));
    props.pop_back();
    props.back() = "f_rest_77";
    CHECK_THAT(read_bad(float_header(0, props)), Contains(path) && Contains("missing 'f_rest_8'"));
  }
  SECTION(".splat size not a multiple of 32") {
    const std::string splat = tmp.path("bad.splat");
    write_file(splat, std::string(33, '\0'));
    CHECK_THAT(error_of([&] { gradnav::read_antimatter_splat(splat); }),
               Contains(splat) && Contains("33 bytes is not a multiple of 32"));
  }
}

TEST_CASE("Gaussians with non-finite values are dropped and counted", "[splat_io]") {
  TempDir tmp;
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  GaussianCloud c = random_cloud(6, 1, true, 3);
  for (auto& m : c.means) m = Eigen::Vector3f::Random();
  c.sh[1 * 12 + 7] = nan;          // Gaussian 1: a higher SH coefficient
  c.opacity_logits[3] = -inf;      // Gaussian 3: opacity
  c.rotations[4][2] = inf;         // Gaussian 4: rotation
  c.normals[5][0] = nan;           // Gaussian 5: normals are carried but unused, so it is kept
  const std::vector<std::size_t> kept = {0, 2, 5};
  for (const auto format : {gradnav::PlyFormat::kBinaryLittleEndian, gradnav::PlyFormat::kAscii}) {
    const std::string path = tmp.path("nonfinite.ply");
    gradnav::write_ply(path, c, format);
    gradnav::SplatReadReport report;
    const GaussianCloud back = gradnav::read_ply(path, &report);
    CHECK(report.num_read == 6);
    CHECK(report.num_dropped_nonfinite == 3);
    REQUIRE(back.size() == kept.size());
    for (std::size_t j = 0; j < kept.size(); ++j) {
      CHECK(back.means[j] == c.means[kept[j]]);
      CHECK(std::equal(back.sh_of(j), back.sh_of(j) + 12, c.sh_of(kept[j])));
    }
  }
  // .splat: a zero scale has no finite log.
  std::string s;
  for (float v : {0.f, 0.f, 0.f, 1.f, 0.f, 1.f}) put<float>(&s, v);
  s += std::string(8, '\x80');
  for (float v : {0.f, 0.f, 0.f, 1.f, 1.f, 1.f}) put<float>(&s, v);
  s += std::string(8, '\x80');
  write_file(tmp.path("zero.splat"), s);
  gradnav::SplatReadReport report;
  CHECK(gradnav::read_antimatter_splat(tmp.path("zero.splat"), &report).size() == 1);
  CHECK(report.num_dropped_nonfinite == 1);
}

TEST_CASE("compute_stats reports count, bounds, SH degree, opacity and largest-axis scale", "[splat_io]") {
  GaussianCloud c;
  c.add({0, 0, 0}, {0.1f, 0.2f, 0.3f}, Eigen::Quaternionf::Identity(), 0.2f, {1, 0, 0});
  c.add({1, -2, 3}, {1.0f, 0.5f, 0.5f}, Eigen::Quaternionf::Identity(), 0.5f, {0, 1, 0});
  c.add({-1, 4, 0}, {2.0f, 0.1f, 0.1f}, Eigen::Quaternionf::Identity(), 0.8f, {0, 0, 1});
  const gradnav::CloudStats s = gradnav::compute_stats(c);
  CHECK(s.count == 3);
  CHECK(s.sh_degree == 0);
  CHECK(s.bounds.min() == Eigen::Vector3f(-1, -2, 0));
  CHECK(s.bounds.max() == Eigen::Vector3f(1, 4, 3));
  CHECK(s.opacity_min == Approx(0.2f));
  CHECK(s.opacity_mean == Approx(0.5f));
  CHECK(s.opacity_max == Approx(0.8f));
  CHECK(s.scale_min == Approx(0.3f));
  CHECK(s.scale_median == Approx(1.0f));
  CHECK(s.scale_max == Approx(2.0f));
  const std::string text = gradnav::format_stats(s);
  CHECK_THAT(text, Contains("3") && Contains("SH degree 0") && Contains("median 1"));
  // The file's coordinates as stored: a capture's units are not metres until `scene import` says how many.
  CHECK_THAT(text, Contains("(file units)") && !Contains(" m\n"));
  CHECK_THAT(gradnav::format_stats(gradnav::compute_stats(GaussianCloud())), Contains("0"));
}

TEST_CASE("the seed files in tests/data/splat are valid", "[splat_io]") {
  const std::string dir = std::string(GRADNAV_TEST_DATA_DIR) + "/splat/";
  const GaussianCloud bin = gradnav::read_splats(dir + "tiny_sh1_binary.ply");
  const GaussianCloud asc = gradnav::read_splats(dir + "tiny_sh1_ascii.ply");
  CHECK(bin.size() == 8);
  CHECK(bin.sh_degree == 1);
  require_bit_equal(bin, asc);
  CHECK(gradnav::read_splats(dir + "tiny_sh0_normals.ply").normals.size() == 4);
  CHECK(gradnav::read_splats(dir + "tiny_sh3.ply").sh_degree == 3);
  CHECK(gradnav::read_splats(dir + "tiny.splat").size() == 4);
  const GaussianCloud faces = gradnav::read_splats(dir + "tiny_faces_shuffled_ascii.ply");
  REQUIRE(faces.size() == 3);
  CHECK(faces.means[2] == Eigen::Vector3f(0, 1, 0.5f));
  CHECK(faces.opacity_logits[1] == -1.5f);
}

// Not run by default: `test_render "[.splat_io_bench]"`. Prints the time to read a 1M-Gaussian SH-3 PLY.
TEST_CASE("read speed of a 1M-Gaussian binary PLY", "[.splat_io_bench]") {
  TempDir tmp;
  GaussianCloud c;
  c.resize(1'000'000, 3, true);
  std::mt19937 rng(1);
  std::normal_distribution<float> g;
  for (std::size_t i = 0; i < c.size(); ++i) {
    c.means[i] = {g(rng), g(rng), g(rng)};
    c.log_scales[i] = {g(rng), g(rng), g(rng)};
    c.rotations[i] = {1, g(rng), g(rng), g(rng)};
    c.opacity_logits[i] = g(rng);
  }
  for (float& v : c.sh) v = g(rng);
  const std::string path = tmp.path("big.ply");
  auto t0 = std::chrono::steady_clock::now();
  gradnav::write_ply(path, c);
  auto t1 = std::chrono::steady_clock::now();
  const GaussianCloud back = gradnav::read_ply(path);
  auto t2 = std::chrono::steady_clock::now();
  require_bit_equal(c, back);
  WARN("1M Gaussians, SH 3, " << fs::file_size(path) / 1e6 << " MB: write "
                               << std::chrono::duration<double>(t1 - t0).count() << " s, read "
                               << std::chrono::duration<double>(t2 - t1).count() << " s");
}
