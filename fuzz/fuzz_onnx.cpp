// libFuzzer target: ONNX ModelProto reader (learn/onnx_io.h, read_model) and the weight matcher
// (match_parameters, by name or by Conv order) on a tiny two-conv backbone that the seeds carry.
#include "fuzz/fuzz_common.h"
#include "learn/onnx_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace onnx = gradnav::learn::onnx;
  return gradnav::fuzz::run_reader(data, size, ".onnx", [](const std::string& path) {
    const onnx::Model model = onnx::read_model(path);
    // A decoded tensor holds exactly numel(dims) values.
    for (const onnx::Tensor& t : model.initializers) {
      if (!t.has_data) continue;
      std::size_t numel = 1;
      for (int64_t d : t.dims) numel *= std::size_t(d);
      if (t.data.size() != numel) {
        std::fprintf(stderr, "FINDING: tensor '%s' has %zu values for dims %s\n", t.name.c_str(), t.data.size(),
                     onnx::shape_string(t.dims).c_str());
        std::abort();
      }
    }
    static const std::vector<onnx::ParamSpec> specs = {{"features.0.weight", {2, 3, 3, 3}},
                                                       {"features.0.bias", {2}},
                                                       {"features.2.weight", {4, 2, 1, 1}},
                                                       {"features.2.bias", {4}}};
    const std::vector<const onnx::Tensor*> found = onnx::match_parameters(model, specs, path);
    for (std::size_t i = 0; i < specs.size(); ++i)
      if (!found[i] || found[i]->dims != specs[i].shape || !found[i]->has_data) {
        std::fprintf(stderr, "FINDING: match_parameters returned a wrong tensor for %s\n", specs[i].name.c_str());
        std::abort();
      }
  });
}
