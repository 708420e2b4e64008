// learn/onnx_io.h and VisualEncoder::load_backbone from ONNX: the ModelProto reader (raw_data and
// float_data, packed and unpacked fields, unknown fields skipped), weights matched by name or, for anonymous
// exports, by the order of the graph's Conv nodes; the same encoder as from TorchScript; bad files refused.
#include "tests/sim/torch_catch.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <random>

#include <torch/torch.h>

#include "core/error.h"
#include "learn/networks.h"
#include "learn/onnx_io.h"
#include "tests/temp_dir.h"

using namespace gradnav;
using namespace gradnav::learn;

namespace {

using gradnav::test::TempDir;

onnx::Tensor to_onnx(const std::string& name, const torch::Tensor& t) {
  onnx::Tensor o;
  o.name = name;
  o.dims = t.sizes().vec();
  o.data_type = onnx::kFloat;
  o.has_data = true;
  const torch::Tensor c = t.detach().contiguous();
  o.data.assign(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  return o;
}

// What torch.onnx.export keeps when it names initializers after the module: features.* (and fc.*), no graph
// needed to find them.
onnx::Model named_model(VisualEncoder& enc, bool with_fc) {
  onnx::Model m;
  for (const auto& p : enc->named_parameters(true))
    if (p.key().rfind("features.", 0) == 0 || (with_fc && p.key().rfind("fc.", 0) == 0))
      m.initializers.push_back(to_onnx(p.key(), p.value()));
  return m;
}

// An anonymous export: initializers onnx::Conv_<k> in shuffled order, found only through the Conv nodes, which
// come in execution order between Relu / MaxPool / Concat nodes and are followed by a classifier Conv the
// backbone does not have.
onnx::Model anonymous_model(VisualEncoder& enc, std::uint32_t seed) {
  onnx::Model m;
  std::vector<std::pair<std::string, torch::Tensor>> params;
  for (const auto& p : enc->features->named_parameters(true)) params.emplace_back(p.key(), p.value());
  std::string x = "input";
  int k = 100;
  for (std::size_t i = 0; i + 1 < params.size(); i += 2) {
    const std::string w = "onnx::Conv_" + std::to_string(k++), b = "onnx::Conv_" + std::to_string(k++);
    m.initializers.push_back(to_onnx(w, params[i].second));
    m.initializers.push_back(to_onnx(b, params[i + 1].second));
    const std::string y = "/features/" + params[i].first + "/Conv_output_0";
    m.nodes.push_back({"/features/" + params[i].first + "/Conv", "Conv", {x, w, b}, {y}});
    m.nodes.push_back({"", "Relu", {y}, {y + "_relu"}});
    if (i % 6 == 0) m.nodes.push_back({"", "MaxPool", {y + "_relu"}, {y + "_pool"}});
    x = y + "_relu";
  }
  m.initializers.push_back(to_onnx("classifier.1.weight", torch::randn({10, 512, 1, 1})));
  m.nodes.push_back({"/classifier/Conv", "Conv", {x, "classifier.1.weight"}, {"logits"}});
  std::shuffle(m.initializers.begin(), m.initializers.end(), std::mt19937(seed));
  return m;
}

std::string read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}
void write_bytes(const std::string& path, const std::string& s) { std::ofstream(path, std::ios::binary) << s; }

bool same_parameters(VisualEncoder& a, VisualEncoder& b) {
  auto pb = b->named_parameters(true);
  for (const auto& p : a->named_parameters(true))
    if (!torch::equal(p.value(), pb[p.key()])) return false;
  return true;
}

}  // namespace

TEST_CASE("onnx reader: tensors round-trip through raw_data and float_data", "[learn][onnx]") {
  onnx::Model m;
  m.initializers.push_back(to_onnx("features.0.weight", torch::randn({4, 3, 3, 3})));
  m.initializers.push_back(to_onnx("onnx::Conv_7", torch::tensor({-1.5f, 0.0f, 2.25f, 1e-30f})));
  m.initializers.push_back(to_onnx("scalar", torch::tensor(3.0f)));  // dims [] = one value
  m.nodes.push_back({"conv0", "Conv", {"input", "features.0.weight", "onnx::Conv_7"}, {"y"}});
  for (const bool float_data : {false, true}) {
    const onnx::Model r = onnx::parse_model(onnx::serialize_model(m, float_data), "mem");
    REQUIRE(r.initializers.size() == 3);
    for (std::size_t i = 0; i < 3; ++i) {
      CHECK(r.initializers[i].name == m.initializers[i].name);
      CHECK(r.initializers[i].dims == m.initializers[i].dims);
      CHECK(r.initializers[i].has_data);
      CHECK(r.initializers[i].data == m.initializers[i].data);  // bit for bit
    }
    REQUIRE(r.nodes.size() == 1);
    CHECK(r.nodes[0].op_type == "Conv");
    CHECK(r.nodes[0].name == "conv0");
    CHECK(r.nodes[0].inputs == std::vector<std::string>{"input", "features.0.weight", "onnx::Conv_7"});
    CHECK(r.find("onnx::Conv_7") == &r.initializers[1]);
    CHECK(r.find("nope") == nullptr);
  }
}

TEST_CASE("onnx reader: packed dims, unknown fields, DOUBLE and non-float tensors (hand-written bytes)",
          "[learn][onnx]") {
  // ModelProto { ir_version 7, graph { initializer w: dims packed [2], FLOAT, float_data unpacked (1, 2), an
  // unknown fixed64 field 99; initializer s: INT64 [3] (a shape constant, no float data); initializer d:
  // DOUBLE [1] double_data 0.5 }, opset_import }
  auto ld = [](char tag, const std::string& s) { return std::string(1, tag) + char(s.size()) + s; };
  const std::string f1("\x00\x00\x80\x3f", 4), f2("\x00\x00\x00\x40", 4), half("\x00\x00\x00\x00\x00\x00\xe0\x3f", 8);
  const std::string w = ld('\x0a', "\x02") + "\x10\x01" + "\x25" + f1 + "\x25" + f2 + ld('\x42', "w") +
                        std::string("\x99\x06") + std::string(8, '\x07');
  const std::string s = std::string("\x08\x03\x10\x07") + ld('\x42', "s") + ld('\x4a', std::string(24, '\x01'));
  const std::string d = std::string("\x08\x01\x10\x0b") + ld('\x42', "d") + "\x51" + half;
  const std::string graph = ld('\x2a', w) + ld('\x12', "g") + ld('\x2a', s) + ld('\x2a', d);
  const std::string model = std::string("\x08\x07", 2) + ld('\x3a', graph) + ld('\x42', ld('\x0a', "") + "\x10\x0d");
  const onnx::Model m = onnx::parse_model(model, "hand.onnx");
  REQUIRE(m.initializers.size() == 3);
  CHECK(m.initializers[0].dims == std::vector<int64_t>{2});
  CHECK(m.initializers[0].data == std::vector<float>{1.0f, 2.0f});
  CHECK_FALSE(m.initializers[1].has_data);
  CHECK(m.initializers[1].dims == std::vector<int64_t>{3});
  CHECK(m.initializers[2].data == std::vector<float>{0.5f});
  // Used as a weight, the INT64 tensor is refused by name.
  CHECK_THROWS_WITH(onnx::match_parameters(m, {{"s", {3}}}, "hand.onnx"),
                    Catch::Contains("hand.onnx") && Catch::Contains("'s'") && Catch::Contains("no float data"));
  // raw_data whose size disagrees with the dims names the tensor.
  const std::string bad = std::string("\x08\x03\x10\x01") + ld('\x42', "w3") + ld('\x4a', std::string(8, '\0'));
  CHECK_THROWS_WITH(onnx::parse_model(ld('\x3a', ld('\x2a', bad)), "bad.onnx"),
                    Catch::Contains("bad.onnx") && Catch::Contains("'w3'") && Catch::Contains("[3] need 12"));
  // Negative dimensions, groups and files without a graph are refused.
  const std::string minus_one = "\x08\xff\xff\xff\xff\xff\xff\xff\xff\xff\x01";  // dims -1 (varint)
  CHECK_THROWS_WITH(onnx::parse_model(ld('\x3a', ld('\x2a', minus_one + "\x10\x01")), "neg.onnx"),
                    Catch::Contains("negative dimension"));
  CHECK_THROWS_WITH(onnx::parse_model("\x0b\x0c", "group.onnx"), Catch::Contains("groups"));
  CHECK_THROWS_WITH(onnx::parse_model(std::string("\x08\x07", 2), "nograph.onnx"), Catch::Contains("no graph"));
  CHECK_THROWS_WITH(onnx::parse_model("", "empty.onnx"), Catch::Contains("empty file"));
}

TEST_CASE("visual encoder: SqueezeNet 1.1 weights load from ONNX with torchvision's names, as from TorchScript",
          "[learn][onnx]") {
  const TempDir tmp("test_onnx_named");
  torch::manual_seed(11);
  VisualEncoder src("squeezenet", 24);
  src->save_backbone(tmp.path("squeezenet.pt"));
  onnx::write_model(tmp.path("squeezenet.onnx"), named_model(src, true));
  CHECK(std::filesystem::file_size(tmp.path("squeezenet.onnx")) > 2'800'000);  // 0.72 M floats (features + fc)

  VisualEncoder from_ts("squeezenet", 24), from_onnx("squeezenet", 24);
  CHECK_FALSE(same_parameters(src, from_onnx));
  from_ts->load_backbone(tmp.path("squeezenet.pt"));
  from_onnx->load_backbone(tmp.path("squeezenet.onnx"));
  CHECK(same_parameters(src, from_onnx));  // features.* and fc.*
  const torch::Tensor rgb = torch::rand({3, 36, 64, 3});
  CHECK(torch::equal(from_onnx->forward(rgb), from_ts->forward(rgb)));

  // The format is picked by content too: the same ONNX bytes under another extension.
  std::filesystem::copy_file(tmp.path("squeezenet.onnx"), tmp.path("squeezenet.weights"));
  VisualEncoder by_content("squeezenet", 24);
  by_content->load_backbone(tmp.path("squeezenet.weights"));
  CHECK(same_parameters(src, by_content));

  // An export of `features` alone names them 0.weight, 3.squeeze.weight, ...
  onnx::Model bare = named_model(src, false);
  for (auto& t : bare.initializers) t.name = t.name.substr(std::string("features.").size());
  onnx::write_model(tmp.path("features_only.onnx"), bare, /*float_data=*/true);
  VisualEncoder from_bare("squeezenet", 24);
  from_bare->load_backbone(tmp.path("features_only.onnx"));
  CHECK(torch::equal(from_bare->pooled(rgb), from_ts->pooled(rgb)));
}

TEST_CASE("visual encoder: anonymous ONNX initializers are matched through the Conv nodes in order", "[learn][onnx]") {
  const TempDir tmp("test_onnx_anonymous");
  torch::manual_seed(12);
  for (const std::string backbone : {"squeezenet", "small_cnn"}) {
    VisualEncoder src(backbone, 24);
    const std::string path = tmp.path(backbone + ".onnx");
    onnx::write_model(path, anonymous_model(src, 5));
    VisualEncoder enc(backbone, 24);
    const torch::Tensor fc_before = enc->fc->weight.clone();
    enc->load_backbone(path);
    auto pe = enc->features->named_parameters(true);
    for (const auto& p : src->features->named_parameters(true)) CHECK(torch::equal(pe[p.key()], p.value()));
    CHECK(torch::equal(enc->fc->weight, fc_before));  // no fc in the file: the projection stays
    const torch::Tensor rgb = torch::rand({2, 36, 64, 3});
    CHECK(torch::equal(enc->pooled(rgb), src->pooled(rgb)));
  }
  // One Conv node too few: the missing layer's parameter is named.
  VisualEncoder src("small_cnn", 24);
  onnx::Model m = anonymous_model(src, 6);
  m.nodes.erase(std::find_if(m.nodes.begin(), m.nodes.end(),
                             [](const onnx::Node& n) { return n.name == "/features/4.weight/Conv"; }));
  onnx::write_model(tmp.path("short.onnx"), m);
  VisualEncoder enc("small_cnn", 24);
  // Conv #2 is now the 4th layer's: its shape gives it away.
  CHECK_THROWS_WITH(enc->load_backbone(tmp.path("short.onnx")),
                    Catch::Contains("short.onnx") && Catch::Contains("features.4.weight") &&
                        Catch::Contains("has shape [128, 128, 3, 3], expected [128, 64, 3, 3]"));
}

TEST_CASE("visual encoder: truncated, garbage and mismatched ONNX files are refused and change nothing",
          "[learn][onnx]") {
  const TempDir tmp("test_onnx_bad");
  torch::manual_seed(13);
  VisualEncoder src("squeezenet", 24);
  const std::string good = tmp.path("good.onnx");
  onnx::write_model(good, named_model(src, true));
  const std::string bytes = read_bytes(good);

  VisualEncoder enc("squeezenet", 24);
  VisualEncoder before("squeezenet", 24);
  for (const auto& p : enc->named_parameters(true)) before->named_parameters(true)[p.key()].copy_(p.value());

  // Cut in the middle of the graph (and of a tensor).
  write_bytes(tmp.path("truncated.onnx"), bytes.substr(0, bytes.size() / 2));
  CHECK_THROWS_WITH(enc->load_backbone(tmp.path("truncated.onnx")),
                    Catch::Contains("truncated.onnx") && Catch::Contains("truncated"));
  write_bytes(tmp.path("text.onnx"), "this is not a protobuf file at all\n");
  CHECK_THROWS_WITH(enc->load_backbone(tmp.path("text.onnx")), Catch::Contains("text.onnx: not a valid ONNX model"));
  write_bytes(tmp.path("empty.onnx"), "");
  CHECK_THROWS_WITH(enc->load_backbone(tmp.path("empty.onnx")), Catch::Contains("empty file"));
  std::mt19937 rng(1);
  std::string noise(4096, '\0');
  for (char& c : noise) c = char(rng());
  write_bytes(tmp.path("noise.onnx"), noise);
  CHECK_THROWS_AS(enc->load_backbone(tmp.path("noise.onnx")), Error);

  // A small_cnn file for a SqueezeNet encoder: the first parameter's shape.
  VisualEncoder small("small_cnn", 24);
  onnx::write_model(tmp.path("small.onnx"), named_model(small, false));
  CHECK_THROWS_WITH(enc->load_backbone(tmp.path("small.onnx")),
                    Catch::Contains("small.onnx") && Catch::Contains("'features.0.weight'") &&
                        Catch::Contains("has shape [32, 3, 5, 5], expected [64, 3, 3, 3]"));
  // A missing tensor, with no graph to fall back on.
  onnx::Model m = named_model(src, false);
  m.initializers.pop_back();
  onnx::write_model(tmp.path("missing.onnx"), m);
  CHECK_THROWS_WITH(enc->load_backbone(tmp.path("missing.onnx")),
                    Catch::Contains("missing.onnx") && Catch::Contains("'features.12.expand3x3.bias'") &&
                        Catch::Contains("0 Conv nodes"));
  CHECK_THROWS_WITH(enc->load_backbone(tmp.path("absent.onnx")), Catch::Contains("not found"));
  CHECK(same_parameters(enc, before));
}
