// A reader and writer of the ONNX ModelProto subset that carries network weights, on the generated onnx protobuf
// classes (libonnx_proto, onnx/onnx-ml.proto; no LibTorch, so the reader is fuzzed on its own: fuzz/fuzz_onnx.cpp).
// What is used: graph.node {input, output, name, op_type} and graph.initializer {dims, data_type, float_data,
// name, raw_data, double_data, data_location}. FLOAT (1) tensors are decoded (raw_data little-endian or
// float_data), DOUBLE (11) ones converted to float; other types and externally stored tensors are kept with their
// name and dims but no data (`has_data` false) — a graph's int64 shape constants are legal, they only cannot be
// used as weights. This header keeps the protobuf headers to onnx_io.cpp.
// Bad input (not protobuf, truncated, protobuf groups, no graph, inconsistent sizes, negative or too large dims,
// over protobuf's 2 GiB) -> gradnav::Error naming the file and, where one is involved, the tensor.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace gradnav::learn::onnx {

inline constexpr int kFloat = 1, kDouble = 11;  // TensorProto.DataType

struct Tensor {
  std::string name;
  std::vector<int64_t> dims;  // row-major, outermost first (Conv weight: [out, in, kh, kw])
  int data_type = 0;
  bool has_data = false;      // float values decoded (FLOAT or DOUBLE, stored in the file)
  std::vector<float> data;    // numel(dims) values when has_data
};

struct Node {
  std::string name, op_type;
  std::vector<std::string> inputs, outputs;  // Conv: inputs = [x, weight, bias?]
};

struct Model {
  std::vector<Tensor> initializers;  // file order
  std::vector<Node> nodes;           // graph order (topological for exported models)
  const Tensor* find(const std::string& name) const;  // nullptr when absent
};

// Parses serialized ModelProto bytes; `where` (the file) prefixes error messages.
Model parse_model(const std::string& bytes, const std::string& where);
// Reads and parses a file; throws gradnav::Error when it is missing, unreadable or not an ONNX model.
Model read_model(const std::string& path);
// True when the file's first byte could start a ModelProto (a field 1-8 varint or length-delimited tag),
// which a TorchScript zip ("PK") or text cannot; used to pick the format of extension-less weight files.
bool looks_like_onnx(const std::string& path);

// Serializes a valid ModelProto (ir_version 8, opset 13, producer "gradnav") whose graph holds `model`'s nodes
// and initializers, one graph input "input" and the last node's first output as the graph output. Tensors are
// written FLOAT with raw_data, or float_data when `float_data` is true. For tests and seed files.
std::string serialize_model(const Model& model, bool float_data = false);
void write_model(const std::string& path, const Model& model, bool float_data = false);  // atomic (temp + rename)

// A parameter the caller wants, in the order of its network: `name` like "features.3.squeeze.weight"; the
// weights and biases of one layer share the prefix before the last '.', and layers are Conv nodes in order.
struct ParamSpec {
  std::string name;
  std::vector<int64_t> shape;
};
// For each spec, the initializer named exactly `name` (or `name` without a leading "features.", as a model
// exported from the `features` module alone names it); for a spec without one, the weight (input 1) or bias
// (input 2) initializer of the k-th Conv node when its layer is the k-th layer of `specs` (anonymous exports,
// "onnx::Conv_123"). Every shape is checked. Throws gradnav::Error naming `where`, the parameter and the
// tensor for a missing tensor, a wrong shape or a tensor without float data.
std::vector<const Tensor*> match_parameters(const Model& model, const std::vector<ParamSpec>& specs,
                                            const std::string& where);

std::string shape_string(const std::vector<int64_t>& dims);  // "[64, 3, 3, 3]"

}  // namespace gradnav::learn::onnx
