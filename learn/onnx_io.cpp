#include "learn/onnx_io.h"

#include <onnx/onnx_pb.h>

#include <climits>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/file_io.h"

namespace gradnav::learn::onnx {

namespace {

namespace pb = ::onnx;
using google::protobuf::Message;
using google::protobuf::UnknownFieldSet;

static_assert(sizeof(float) == 4 && sizeof(double) == 8, "IEEE-754 float and double expected");
static_assert(kFloat == pb::TensorProto::FLOAT && kDouble == pb::TensorProto::DOUBLE, "TensorProto.DataType");

constexpr int kIrVersion = 8, kOpset = 13;  // what serialize_model writes
// protobuf parses at most INT_MAX bytes as one message (its sizes are int).
constexpr std::size_t kMaxBytes = INT_MAX;

[[noreturn]] void invalid(const std::string& where, const std::string& what) {
  throw Error(where + ": not a valid ONNX model: " + what);
}

// ONNX uses no protobuf groups; an unknown group (legal protobuf, parsed without complaint) means the file is
// some other message. `path` names the message for the error.
void refuse_groups(const Message& m, const std::string& path, const std::string& where) {
  const UnknownFieldSet& unknown = m.GetReflection()->GetUnknownFields(m);
  for (int i = 0; i < unknown.field_count(); ++i)
    if (unknown.field(i).type() == google::protobuf::UnknownField::TYPE_GROUP)
      invalid(where, "protobuf group (field " + std::to_string(unknown.field(i).number()) + ") in " + path +
                         "; groups are not used by ONNX");
  std::vector<const google::protobuf::FieldDescriptor*> fields;
  m.GetReflection()->ListFields(m, &fields);
  for (const auto* f : fields) {
    if (f->cpp_type() != google::protobuf::FieldDescriptor::CPPTYPE_MESSAGE) continue;
    const std::string sub = path + "." + f->name();
    if (!f->is_repeated()) {
      refuse_groups(m.GetReflection()->GetMessage(m, f), sub, where);
      continue;
    }
    for (int k = 0, n = m.GetReflection()->FieldSize(m, f); k < n; ++k)
      refuse_groups(m.GetReflection()->GetRepeatedMessage(m, f, k), sub + "[" + std::to_string(k) + "]", where);
  }
}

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

Tensor convert_tensor(const pb::TensorProto& p, std::size_t index, const std::string& where) {
  Tensor t;
  t.name = p.name();
  t.dims.assign(p.dims().begin(), p.dims().end());
  t.data_type = p.data_type();
  const std::string label = tensor_label(t, index);
  // Element count, checked before anything is allocated from it.
  std::uint64_t numel = 1;
  for (int64_t d : t.dims) {
    if (d < 0) throw Error(where + ": " + label + " has a negative dimension " + std::to_string(d));
    if (d > 0 && numel > (std::uint64_t(1) << 60) / std::uint64_t(d))
      throw Error(where + ": " + label + " has dimensions " + shape_string(t.dims) + " too large");
    numel *= std::uint64_t(d);
  }
  if (p.data_location() == pb::TensorProto::EXTERNAL) return t;  // the values live in another file
  const std::size_t elem = t.data_type == kFloat ? 4 : t.data_type == kDouble ? 8 : 0;
  if (elem == 0) return t;  // another element type: name and dims only
  auto size_error = [&](const std::string& what, std::uint64_t got, std::uint64_t want) {
    return Error(where + ": " + label + " " + what + " " + std::to_string(got) + " but its dimensions " +
                 shape_string(t.dims) + " need " + std::to_string(want));
  };
  if (p.has_raw_data()) {
    const std::string& raw = p.raw_data();
    if (raw.size() != numel * elem) throw size_error("has raw_data of", raw.size(), numel * elem);
    t.data.resize(std::size_t(numel));
    // raw_data is little-endian whatever the host.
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
    if (std::uint64_t(p.float_data_size()) != numel) {
      if (p.float_data_size() == 0) return t;  // no values stored: usable for its name only
      throw size_error("has float_data of", std::uint64_t(p.float_data_size()), numel);
    }
    t.data.assign(p.float_data().begin(), p.float_data().end());
    t.has_data = true;
  } else {
    if (std::uint64_t(p.double_data_size()) != numel) {
      if (p.double_data_size() == 0) return t;
      throw size_error("has double_data of", std::uint64_t(p.double_data_size()), numel);
    }
    t.data.assign(p.double_data().begin(), p.double_data().end());
    t.has_data = true;
  }
  return t;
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

void float_value_info(pb::ValueInfoProto* vi, const std::string& name) {
  vi->set_name(name);
  vi->mutable_type()->mutable_tensor_type()->set_elem_type(kFloat);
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
  if (bytes.empty()) invalid(where, "empty file");
  if (bytes.size() > kMaxBytes) invalid(where, std::to_string(bytes.size()) + " bytes, over protobuf's 2 GiB limit");
  pb::ModelProto proto;
  if (!proto.ParseFromArray(bytes.data(), int(bytes.size())))
    invalid(where, "protobuf parse error (truncated or not a ModelProto)");
  refuse_groups(proto, "model", where);
  if (!proto.has_graph()) invalid(where, "no graph (ModelProto field 7)");
  const pb::GraphProto& g = proto.graph();
  Model m;
  m.nodes.reserve(std::size_t(g.node_size()));
  for (const pb::NodeProto& n : g.node())
    m.nodes.push_back({n.name(), n.op_type(), {n.input().begin(), n.input().end()},
                       {n.output().begin(), n.output().end()}});
  m.initializers.reserve(std::size_t(g.initializer_size()));
  for (const pb::TensorProto& t : g.initializer())
    m.initializers.push_back(convert_tensor(t, m.initializers.size(), where));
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
  pb::ModelProto proto;
  proto.set_ir_version(kIrVersion);
  proto.set_producer_name("gradnav");
  pb::GraphProto* g = proto.mutable_graph();
  for (const Node& n : model.nodes) {
    pb::NodeProto* p = g->add_node();
    for (const auto& in : n.inputs) p->add_input(in);
    for (const auto& out : n.outputs) p->add_output(out);
    if (!n.name.empty()) p->set_name(n.name);
    p->set_op_type(n.op_type);
  }
  g->set_name("gradnav");
  for (const Tensor& t : model.initializers) {
    pb::TensorProto* p = g->add_initializer();
    for (int64_t d : t.dims) p->add_dims(d);
    p->set_data_type(kFloat);
    p->set_name(t.name);
    if (float_data) p->mutable_float_data()->Add(t.data.begin(), t.data.end());
    else p->set_raw_data(le_floats(t.data));
  }
  float_value_info(g->add_input(), "input");
  const std::string out =
      !model.nodes.empty() && !model.nodes.back().outputs.empty() ? model.nodes.back().outputs[0] : "input";
  float_value_info(g->add_output(), out);
  pb::OperatorSetIdProto* opset = proto.add_opset_import();
  opset->set_domain("");
  opset->set_version(kOpset);
  std::string bytes;
  if (!proto.SerializeToString(&bytes)) throw Error("serialize_model: the model is over protobuf's 2 GiB limit");
  return bytes;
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
