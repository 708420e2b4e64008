#include "learn/onnx_io.h"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string_view>

#include "core/error.h"
#include "core/file_io.h"

namespace gradnav::learn::onnx {

namespace {

static_assert(sizeof(float) == 4 && sizeof(double) == 8, "IEEE-754 float and double expected");

bool little_endian() {
  const std::uint16_t one = 1;
  unsigned char b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

enum WireType { kVarint = 0, kFixed64 = 1, kLengthDelimited = 2, kFixed32 = 5 };

// A cursor over protobuf bytes. Offsets in messages count from the start of the file.
struct Reader {
  const unsigned char* p;
  const unsigned char* end;
  const unsigned char* base;
  const std::string& where;
  std::string context;  // e.g. "graph.initializer[3]", for messages

  [[noreturn]] void fail(const std::string& what) const {
    throw Error(where + ": not a valid ONNX model: " + what + (context.empty() ? "" : " in " + context) +
                " at byte " + std::to_string(p - base));
  }
  bool done() const { return p >= end; }

  std::uint64_t varint() {
    std::uint64_t v = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      if (p >= end) fail("truncated varint");
      const unsigned char b = *p++;
      v |= std::uint64_t(b & 0x7f) << shift;
      if (!(b & 0x80)) return v;
    }
    fail("varint longer than 10 bytes");
  }
  // Reads a tag; returns false at the end of the message.
  bool tag(std::uint32_t* field, int* wire) {
    if (done()) return false;
    const std::uint64_t t = varint();
    *field = std::uint32_t(t >> 3);
    *wire = int(t & 7);
    if (t >> 3 == 0 || t >> 3 > 0x1fffffff) fail("invalid field number " + std::to_string(t >> 3));
    return true;
  }
  std::string_view bytes() {
    const std::uint64_t n = varint();
    if (n > std::uint64_t(end - p))
      fail("length " + std::to_string(n) + " runs past the end of the data (truncated file?)");
    const std::string_view s(reinterpret_cast<const char*>(p), std::size_t(n));
    p += n;
    return s;
  }
  Reader sub(std::string_view s) const {
    const auto* b = reinterpret_cast<const unsigned char*>(s.data());
    return Reader{b, b + s.size(), base, where, context};
  }
  void need(std::size_t n, const char* what) {
    if (std::size_t(end - p) < n) fail(std::string("truncated ") + what);
  }
  std::uint32_t fixed32() {
    need(4, "32-bit value");
    std::uint32_t v = 0;
    for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
    p += 4;
    return v;
  }
  std::uint64_t fixed64() {
    need(8, "64-bit value");
    std::uint64_t v = 0;
    for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
    p += 8;
    return v;
  }
  void skip(int wire) {
    switch (wire) {
      case kVarint: varint(); break;
      case kFixed64: need(8, "64-bit value"); p += 8; break;
      case kLengthDelimited: bytes(); break;
      case kFixed32: need(4, "32-bit value"); p += 4; break;
      case 3:
      case 4: fail("protobuf groups (wire type " + std::to_string(wire) + ") are not used by ONNX");
      default: fail("invalid wire type " + std::to_string(wire));
    }
  }
  void expect(int wire, int want, const char* field) {
    if (wire != want) fail(std::string(field) + " has wire type " + std::to_string(wire) + ", expected " +
                           std::to_string(want));
  }
};

float float_of(std::uint32_t bits) {
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}
double double_of(std::uint64_t bits) {
  double d;
  std::memcpy(&d, &bits, 8);
  return d;
}

std::string tensor_label(const Tensor& t, std::size_t index) {
  return "graph.initializer[" + std::to_string(index) + "]" + (t.name.empty() ? "" : " '" + t.name + "'");
}

Tensor parse_tensor(Reader r, std::size_t index) {
  Tensor t;
  std::vector<float> floats;
  std::vector<double> doubles;
  std::string_view raw;
  bool has_raw = false, external = false;
  std::uint32_t field;
  int wire;
  while (r.tag(&field, &wire)) {
    switch (field) {
      case 1:  // dims: repeated int64, unpacked (proto2) or packed
        if (wire == kLengthDelimited) {
          Reader s = r.sub(r.bytes());
          while (!s.done()) t.dims.push_back(int64_t(s.varint()));
        } else {
          r.expect(wire, kVarint, "TensorProto.dims");
          t.dims.push_back(int64_t(r.varint()));
        }
        break;
      case 2:
        r.expect(wire, kVarint, "TensorProto.data_type");
        t.data_type = int(std::int32_t(r.varint()));
        break;
      case 4:  // float_data: repeated float, packed (or not)
        if (wire == kLengthDelimited) {
          Reader s = r.sub(r.bytes());
          if ((s.end - s.p) % 4) s.fail("TensorProto.float_data length is not a multiple of 4");
          while (!s.done()) floats.push_back(float_of(s.fixed32()));
        } else {
          r.expect(wire, kFixed32, "TensorProto.float_data");
          floats.push_back(float_of(r.fixed32()));
        }
        break;
      case 8:
        r.expect(wire, kLengthDelimited, "TensorProto.name");
        t.name = std::string(r.bytes());
        break;
      case 9:
        r.expect(wire, kLengthDelimited, "TensorProto.raw_data");
        raw = r.bytes();
        has_raw = true;
        break;
      case 10:  // double_data
        if (wire == kLengthDelimited) {
          Reader s = r.sub(r.bytes());
          if ((s.end - s.p) % 8) s.fail("TensorProto.double_data length is not a multiple of 8");
          while (!s.done()) doubles.push_back(double_of(s.fixed64()));
        } else {
          r.expect(wire, kFixed64, "TensorProto.double_data");
          doubles.push_back(double_of(r.fixed64()));
        }
        break;
      case 14:
        r.expect(wire, kVarint, "TensorProto.data_location");
        external = r.varint() == 1;  // EXTERNAL: the values live in another file
        break;
      default:
        r.skip(wire);
    }
  }
  const std::string label = tensor_label(t, index);
  // Element count, checked before anything is allocated from it.
  std::uint64_t numel = 1;
  for (int64_t d : t.dims) {
    if (d < 0) throw Error(r.where + ": " + label + " has a negative dimension " + std::to_string(d));
    if (d > 0 && numel > (std::uint64_t(1) << 60) / std::uint64_t(d))
      throw Error(r.where + ": " + label + " has dimensions " + shape_string(t.dims) + " too large");
    numel *= std::uint64_t(d);
  }
  if (external) return t;
  const std::size_t elem = t.data_type == kFloat ? 4 : t.data_type == kDouble ? 8 : 0;
  if (elem == 0) return t;  // another element type: name and dims only
  auto size_error = [&](const std::string& what, std::uint64_t got, std::uint64_t want) {
    return Error(r.where + ": " + label + " " + what + " " + std::to_string(got) + " but its dimensions " +
                 shape_string(t.dims) + " need " + std::to_string(want));
  };
  if (has_raw) {
    if (raw.size() != numel * elem) throw size_error("has raw_data of", raw.size(), numel * elem);
    t.data.resize(std::size_t(numel));
    const auto* b = reinterpret_cast<const unsigned char*>(raw.data());
    for (std::size_t i = 0; i < numel; ++i) {
      if (elem == 4) {
        std::uint32_t v = 0;
        for (int k = 3; k >= 0; --k) v = (v << 8) | b[4 * i + k];
        t.data[i] = float_of(v);
      } else {
        std::uint64_t v = 0;
        for (int k = 7; k >= 0; --k) v = (v << 8) | b[8 * i + k];
        t.data[i] = float(double_of(v));
      }
    }
    t.has_data = true;
  } else if (t.data_type == kFloat) {
    if (floats.size() != numel) {
      if (floats.empty()) return t;  // no values stored: usable for its name only
      throw size_error("has float_data of", floats.size(), numel);
    }
    t.data = std::move(floats);
    t.has_data = true;
  } else {
    if (doubles.size() != numel) {
      if (doubles.empty()) return t;
      throw size_error("has double_data of", doubles.size(), numel);
    }
    t.data.assign(doubles.begin(), doubles.end());
    t.has_data = true;
  }
  return t;
}

Node parse_node(Reader r) {
  Node n;
  std::uint32_t field;
  int wire;
  while (r.tag(&field, &wire)) {
    switch (field) {
      case 1:
        r.expect(wire, kLengthDelimited, "NodeProto.input");
        n.inputs.emplace_back(r.bytes());
        break;
      case 2:
        r.expect(wire, kLengthDelimited, "NodeProto.output");
        n.outputs.emplace_back(r.bytes());
        break;
      case 3:
        r.expect(wire, kLengthDelimited, "NodeProto.name");
        n.name = std::string(r.bytes());
        break;
      case 4:
        r.expect(wire, kLengthDelimited, "NodeProto.op_type");
        n.op_type = std::string(r.bytes());
        break;
      default:
        r.skip(wire);
    }
  }
  return n;
}

void parse_graph(Reader r, Model& m) {
  std::uint32_t field;
  int wire;
  while (r.tag(&field, &wire)) {
    if (field == 1) {
      r.expect(wire, kLengthDelimited, "GraphProto.node");
      Reader s = r.sub(r.bytes());
      s.context = "graph.node[" + std::to_string(m.nodes.size()) + "]";
      m.nodes.push_back(parse_node(std::move(s)));
    } else if (field == 5) {
      r.expect(wire, kLengthDelimited, "GraphProto.initializer");
      Reader s = r.sub(r.bytes());
      s.context = "graph.initializer[" + std::to_string(m.initializers.size()) + "]";
      m.initializers.push_back(parse_tensor(std::move(s), m.initializers.size()));
    } else {
      r.skip(wire);
    }
  }
}

// ------------------------------------------------------------------------------------------------ writer

void put_varint(std::string& out, std::uint64_t v) {
  while (v >= 0x80) {
    out.push_back(char((v & 0x7f) | 0x80));
    v >>= 7;
  }
  out.push_back(char(v));
}
void put_tag(std::string& out, int field, int wire) { put_varint(out, (std::uint64_t(field) << 3) | unsigned(wire)); }
void put_bytes(std::string& out, int field, const std::string& bytes) {
  put_tag(out, field, kLengthDelimited);
  put_varint(out, bytes.size());
  out += bytes;
}
void put_int(std::string& out, int field, int64_t v) {
  put_tag(out, field, kVarint);
  put_varint(out, std::uint64_t(v));
}
std::string le_floats(const std::vector<float>& v) {
  std::string s(v.size() * 4, '\0');
  for (std::size_t i = 0; i < v.size(); ++i) {
    std::uint32_t b;
    std::memcpy(&b, &v[i], 4);
    for (int k = 0; k < 4; ++k) s[4 * i + k] = char((b >> (8 * k)) & 0xff);
  }
  return s;
}

std::string value_info(const std::string& name) {
  std::string tensor_type, type, vi;
  put_int(tensor_type, 1, kFloat);  // TypeProto.Tensor.elem_type
  put_bytes(type, 1, tensor_type);  // TypeProto.tensor_type
  put_bytes(vi, 1, name);           // ValueInfoProto.name
  put_bytes(vi, 2, type);           // ValueInfoProto.type
  return vi;
}

}  // namespace

const Tensor* Model::find(const std::string& name) const {
  for (const Tensor& t : initializers)
    if (t.name == name) return &t;
  return nullptr;
}

std::string shape_string(const std::vector<int64_t>& dims) {
  std::ostringstream s;
  s << "[";
  for (std::size_t i = 0; i < dims.size(); ++i) s << (i ? ", " : "") << dims[i];
  s << "]";
  return s.str();
}

Model parse_model(const std::string& bytes, const std::string& where) {
  if (bytes.empty()) throw Error(where + ": not a valid ONNX model: empty file");
  const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
  Reader r{b, b + bytes.size(), b, where, ""};
  Model m;
  bool has_graph = false;
  std::uint32_t field;
  int wire;
  while (r.tag(&field, &wire)) {
    if (field == 7) {
      r.expect(wire, kLengthDelimited, "ModelProto.graph");
      Reader g = r.sub(r.bytes());
      g.context = "graph";
      parse_graph(std::move(g), m);  // repeated occurrences merge, as protobuf does
      has_graph = true;
    } else {
      r.skip(wire);
    }
  }
  if (!has_graph) throw Error(where + ": not a valid ONNX model: no graph (ModelProto field 7)");
  return m;
}

Model read_model(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw Error(path + ": ONNX file not found");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path + ": cannot read");
  std::ostringstream s;
  s << f.rdbuf();
  if (!f && !f.eof()) throw Error(path + ": read error");
  return parse_model(s.str(), path);
}

bool looks_like_onnx(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  char c = 0;
  if (!f.get(c)) return false;
  const unsigned b = static_cast<unsigned char>(c);
  // ModelProto fields 1-8 with their wire types: ir_version, producer_name, producer_version, domain,
  // model_version, doc_string, graph, opset_import.
  return b == 0x08 || b == 0x12 || b == 0x1a || b == 0x22 || b == 0x28 || b == 0x32 || b == 0x3a || b == 0x42;
}

std::string serialize_model(const Model& model, bool float_data) {
  if (!little_endian()) throw Error("serialize_model: big-endian hosts are not supported");
  std::string graph;
  for (const Node& n : model.nodes) {
    std::string node;
    for (const auto& in : n.inputs) put_bytes(node, 1, in);
    for (const auto& out : n.outputs) put_bytes(node, 2, out);
    if (!n.name.empty()) put_bytes(node, 3, n.name);
    put_bytes(node, 4, n.op_type);
    put_bytes(graph, 1, node);
  }
  put_bytes(graph, 2, "gradnav");
  for (const Tensor& t : model.initializers) {
    std::string tensor;
    for (int64_t d : t.dims) put_int(tensor, 1, d);  // unpacked, as proto2 writes them
    put_int(tensor, 2, kFloat);
    if (float_data) put_bytes(tensor, 4, le_floats(t.data));  // packed
    put_bytes(tensor, 8, t.name);
    if (!float_data) put_bytes(tensor, 9, le_floats(t.data));
    put_bytes(graph, 5, tensor);
  }
  put_bytes(graph, 11, value_info("input"));
  const std::string out =
      !model.nodes.empty() && !model.nodes.back().outputs.empty() ? model.nodes.back().outputs[0] : "input";
  put_bytes(graph, 12, value_info(out));

  std::string m, opset;
  put_int(m, 1, 8);  // ir_version
  put_bytes(m, 2, "gradnav");
  put_bytes(m, 7, graph);
  put_bytes(opset, 1, "");
  put_int(opset, 2, 13);
  put_bytes(m, 8, opset);
  return m;
}

void write_model(const std::string& path, const Model& model, bool float_data) {
  write_text_atomic(path, serialize_model(model, float_data));
}

std::vector<const Tensor*> match_parameters(const Model& model, const std::vector<ParamSpec>& specs,
                                            const std::string& where) {
  std::vector<const Node*> convs;
  for (const Node& n : model.nodes)
    if (n.op_type == "Conv") convs.push_back(&n);
  std::vector<const Tensor*> out;
  out.reserve(specs.size());
  std::string prev_prefix;
  int layer = -1;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const ParamSpec& s = specs[i];
    const std::size_t dot = s.name.rfind('.');
    const std::string prefix = dot == std::string::npos ? "" : s.name.substr(0, dot);
    const std::string leaf = dot == std::string::npos ? s.name : s.name.substr(dot + 1);
    if (i == 0 || prefix != prev_prefix) ++layer;
    prev_prefix = prefix;

    const Tensor* t = model.find(s.name);
    if (!t && s.name.rfind("features.", 0) == 0) t = model.find(s.name.substr(9));
    std::string how;
    if (!t) {
      const std::size_t input = leaf == "weight" ? 1 : leaf == "bias" ? 2 : 0;
      if (input == 0)
        throw Error(where + ": missing tensor for parameter '" + s.name + "' (no initializer of that name)");
      if (std::size_t(layer) >= convs.size())
        throw Error(where + ": missing tensor for parameter '" + s.name + "' (no initializer of that name, and " +
                    "the graph has " + std::to_string(convs.size()) + " Conv nodes, layer " +
                    std::to_string(layer + 1) + " needed)");
      const Node& conv = *convs[layer];
      const std::string node =
          "Conv node #" + std::to_string(layer) + (conv.name.empty() ? "" : " '" + conv.name + "'");
      if (conv.inputs.size() <= input || conv.inputs[input].empty())
        throw Error(where + ": missing tensor for parameter '" + s.name + "' (no initializer of that name, and " +
                    node + " has no input " + std::to_string(input) + ")");
      t = model.find(conv.inputs[input]);
      if (!t)
        throw Error(where + ": missing tensor for parameter '" + s.name + "' (no initializer of that name, and " +
                    "input " + std::to_string(input) + " '" + conv.inputs[input] + "' of " + node +
                    " is not an initializer)");
      how = " (input " + std::to_string(input) + " of " + node + ")";
    }
    if (!t->has_data)
      throw Error(where + ": tensor '" + t->name + "'" + how + " for parameter '" + s.name +
                  "' has no float data stored in the file (data_type " + std::to_string(t->data_type) +
                  "; FLOAT or DOUBLE, not external, expected)");
    if (t->dims != s.shape)
      throw Error(where + ": tensor '" + t->name + "'" + how + " for parameter '" + s.name + "' has shape " +
                  shape_string(t->dims) + ", expected " + shape_string(s.shape));
    out.push_back(t);
  }
  return out;
}

}  // namespace gradnav::learn::onnx
