#include "learn/networks.h"

#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <functional>
#include <map>
#include <sstream>

#include <torch/script.h>

#include "core/error.h"
#include "core/file_io.h"
#include "learn/onnx_io.h"

namespace gradnav::learn {

namespace nn = torch::nn;

MlpImpl::MlpImpl(int64_t in, const std::vector<int64_t>& units, int64_t out, bool layer_norm) {
  body = register_module("body", nn::Sequential());
  int64_t d = in;
  for (int64_t u : units) {
    body->push_back(nn::Linear(d, u));
    body->push_back(nn::ELU());
    if (layer_norm) body->push_back(nn::LayerNorm(nn::LayerNormOptions({u})));
    d = u;
  }
  head = register_module("head", nn::Linear(d, out));
}

torch::Tensor MlpImpl::forward(const torch::Tensor& x) { return head->forward(body->forward(x)); }

ActorImpl::ActorImpl(int64_t in, const std::vector<int64_t>& units, int64_t action_dim, double log_std_init) {
  mlp = register_module("mlp", Mlp(in, units, action_dim, true));
  log_std = register_parameter("log_std", torch::full({action_dim}, log_std_init));
}

torch::Tensor ActorImpl::mean(const torch::Tensor& x) { return mlp->forward(x); }

torch::Tensor ActorImpl::act(const torch::Tensor& x, bool stochastic, c10::optional<at::Generator> gen) {
  if (!stochastic) return torch::tanh(mean(x));
  return sample(x, at::normal(0.0, 1.0, {x.size(0), log_std.size(0)}, gen, torch::TensorOptions().dtype(torch::kFloat)));
}

torch::Tensor ActorImpl::sample(const torch::Tensor& x, const torch::Tensor& eps) {
  return torch::tanh(mean(x) + log_std.exp() * eps);
}

CriticImpl::CriticImpl(int64_t in, const std::vector<int64_t>& units) {
  mlp = register_module("mlp", Mlp(in, units, 1, true));
  // Orthogonal init with gain sqrt(2) and zero bias on every Linear, the output included (reference §7.3).
  torch::NoGradGuard ng;
  for (auto& m : modules(false)) {
    if (auto* lin = m->as<nn::Linear>()) {
      nn::init::orthogonal_(lin->weight, std::sqrt(2.0));
      nn::init::zeros_(lin->bias);
    }
  }
}

torch::Tensor CriticImpl::forward(const torch::Tensor& x) { return mlp->forward(x).squeeze(-1); }

CENetImpl::CENetImpl(int64_t history_, int64_t step_dim_, int64_t target_dim, int64_t latent_,
                     const std::vector<int64_t>& enc_units, const std::vector<int64_t>& dec_units)
    : history(history_), step_dim(step_dim_), latent(latent_) {
  // The encoder ends in a 4L-wide linear layer without activation, then the mu/logvar heads (reference §7.4).
  encoder = register_module("encoder", Mlp(history * step_dim, enc_units, 4 * latent, false));
  mu_head = register_module("mu_head", nn::Linear(4 * latent, latent));
  logvar_head = register_module("logvar_head", nn::Linear(4 * latent, latent));
  decoder = register_module("decoder", Mlp(latent, dec_units, target_dim, false));
  torch::NoGradGuard ng;
  for (auto& m : modules(false)) {
    if (auto* lin = m->as<nn::Linear>()) {
      nn::init::xavier_uniform_(lin->weight);
      nn::init::zeros_(lin->bias);
    }
  }
}

CENetImpl::Out CENetImpl::forward(const torch::Tensor& hist, bool sample, c10::optional<at::Generator> gen) {
  torch::Tensor eps;
  if (sample) eps = at::normal(0.0, 1.0, {hist.size(0), latent}, gen, torch::TensorOptions().dtype(torch::kFloat));
  return forward_with_noise(hist, eps);
}

CENetImpl::Out CENetImpl::forward_with_noise(const torch::Tensor& hist, const torch::Tensor& eps) {
  const torch::Tensor h = encoder->forward(hist.reshape({hist.size(0), history * step_dim}));
  Out o;
  o.mu = mu_head->forward(h).clamp(-1e3, 1e3);
  o.logvar = logvar_head->forward(h).clamp(-20.0, 10.0);
  o.z = eps.defined() ? o.mu + (0.5 * o.logvar).exp() * eps : o.mu;
  o.recon = decoder->forward(o.z).clamp(-1e3, 1e3);
  return o;
}

torch::Tensor CENetImpl::loss(const Out& out, const torch::Tensor& target, double beta, double* recon_out,
                              double* kl_out) {
  const torch::Tensor recon = (out.recon - target).pow(2).mean(1);
  const torch::Tensor kl = -0.5 * (1 + out.logvar - out.mu.pow(2) - out.logvar.exp()).sum(1);
  if (recon_out) *recon_out = recon.mean().item<double>();
  if (kl_out) *kl_out = kl.mean().item<double>();
  return (recon + beta * kl).clamp_max(1e4).mean();
}

// ------------------------------------------------------------------------------------------------ backbones

namespace {

struct FireImpl : nn::Module {
  FireImpl(int64_t in, int64_t squeeze_ch, int64_t e1, int64_t e3) {
    squeeze = register_module("squeeze", nn::Conv2d(nn::Conv2dOptions(in, squeeze_ch, 1)));
    expand1x1 = register_module("expand1x1", nn::Conv2d(nn::Conv2dOptions(squeeze_ch, e1, 1)));
    expand3x3 = register_module("expand3x3", nn::Conv2d(nn::Conv2dOptions(squeeze_ch, e3, 3).padding(1)));
  }
  torch::Tensor forward(const torch::Tensor& x) {
    const torch::Tensor s = torch::relu(squeeze->forward(x));
    return torch::cat({torch::relu(expand1x1->forward(s)), torch::relu(expand3x3->forward(s))}, 1);
  }
  nn::Conv2d squeeze{nullptr}, expand1x1{nullptr}, expand3x3{nullptr};
};
TORCH_MODULE(Fire);

nn::MaxPool2d pool() { return nn::MaxPool2d(nn::MaxPool2dOptions(3).stride(2).ceil_mode(true)); }

}  // namespace

nn::Sequential squeezenet11_features() {
  // torchvision squeezenet1_1().features, index for index, so parameter names match (features.0.weight,
  // features.3.squeeze.weight, ...).
  return nn::Sequential(nn::Conv2d(nn::Conv2dOptions(3, 64, 3).stride(2)), nn::ReLU(), pool(), Fire(64, 16, 64, 64),
                        Fire(128, 16, 64, 64), pool(), Fire(128, 32, 128, 128), Fire(256, 32, 128, 128), pool(),
                        Fire(256, 48, 192, 192), Fire(384, 48, 192, 192), Fire(384, 64, 256, 256),
                        Fire(512, 64, 256, 256));
}

nn::Sequential small_cnn_features(bool grid) {
  const int64_t last = grid ? 128 : 512;
  return nn::Sequential(nn::Conv2d(nn::Conv2dOptions(3, 32, 5).stride(2).padding(2)), nn::ReLU(),
                        nn::Conv2d(nn::Conv2dOptions(32, 64, 3).stride(2).padding(1)), nn::ReLU(),
                        nn::Conv2d(nn::Conv2dOptions(64, 128, 3).stride(2).padding(1)), nn::ReLU(),
                        nn::Conv2d(nn::Conv2dOptions(128, last, 3).stride(2).padding(1)), nn::ReLU());
}

VisualEncoderImpl::VisualEncoderImpl(const std::string& backbone, int64_t embedding_dim_)
    : backbone_name(backbone), embedding_dim(embedding_dim_) {
  if (backbone == "small_cnn" || backbone == "small_cnn_global") {
    grid = backbone == "small_cnn";
    features = register_module("features", small_cnn_features(grid));
    torch::NoGradGuard ng;
    // Kaiming init keeps the frozen random features' scale through the ReLUs.
    for (auto& m : features->modules(false)) {
      if (auto* c = m->as<nn::Conv2d>()) {
        nn::init::kaiming_normal_(c->weight, 0.0, torch::kFanIn, torch::kReLU);
        nn::init::zeros_(c->bias);
      }
    }
  } else if (backbone == "squeezenet") {
    features = register_module("features", squeezenet11_features());
  } else if (backbone != "none") {
    throw Error("visual.backbone: expected small_cnn, small_cnn_global, squeezenet or none, got '" + backbone + "'");
  }
  fc = register_module("fc", nn::Linear(512, embedding_dim));
  // Frozen: the backbone and the projection are never trained (reference §7.1, B11).
  for (auto& p : parameters()) p.set_requires_grad(false);
}

torch::Tensor VisualEncoderImpl::forward(const torch::Tensor& rgb_nhwc) {
  torch::NoGradGuard ng;
  if (!features || !rgb_nhwc.defined()) {
    const int64_t n = rgb_nhwc.defined() ? rgb_nhwc.size(0) : 0;
    return torch::zeros({n, embedding_dim});
  }
  return fc->forward(pooled(rgb_nhwc));
}

torch::Tensor VisualEncoderImpl::pooled(const torch::Tensor& rgb_nhwc) {
  if (!features) throw Error("visual encoder: backbone 'none' has no features");
  auto chunk = [&](int64_t first, int64_t count) {
    const torch::Tensor x = rgb_nhwc.narrow(0, first, count).to(torch::kFloat).permute({0, 3, 1, 2}).contiguous();
    const torch::Tensor y = features->forward(x);
    // -> [n, 512]: a 2 x 2 grid of 128 channels (keeps where things are in the view) or the global average.
    return grid ? at::adaptive_avg_pool2d(y, {2, 2}).flatten(1) : y.mean({2, 3});
  };
  const int64_t n = rgb_nhwc.size(0), chunks = (n + kChunk - 1) / kChunk;
  // With autograd (encoder pretraining) the batch goes through as one: grad mode is per thread, and the graph of
  // one batch is what that training has always used.
  if (chunks <= 1 || torch::GradMode::is_enabled()) return chunk(0, n);
  std::vector<torch::Tensor> out(static_cast<size_t>(chunks));
  // The chunks go to the OpenMP team the renderer uses, whose threads are idle (and spinning) while the policy
  // encodes; LibTorch runs inline inside the parallel region, so each chunk's arithmetic is the one-thread one.
  const int workers = int(std::max<int64_t>(1, std::min<int64_t>(threads, chunks)));
  std::exception_ptr failure;
#pragma omp parallel for num_threads(workers) schedule(static, 1)
  for (int64_t c = 0; c < chunks; ++c) {
    try {
      const torch::NoGradGuard no_grad;  // per thread
      out[size_t(c)] = chunk(c * kChunk, std::min(kChunk, n - c * kChunk));
    } catch (...) {
#pragma omp critical(gradnav_encoder_failure)
      failure = std::current_exception();
    }
  }
  if (failure) std::rethrow_exception(failure);
  return torch::cat(out, 0);
}

torch::Tensor VisualEncoderImpl::project(const torch::Tensor& f) { return fc->forward(f); }

namespace {

// Named tensors of a TorchScript file (parameters and buffers).
std::map<std::string, torch::Tensor> torchscript_tensors(const std::string& path) {
  torch::jit::Module m;
  try {
    m = torch::jit::load(path);
  } catch (const std::exception& e) {
    throw Error(path + ": not a TorchScript file (" + std::string(e.what()).substr(0, 200) + ")");
  }
  std::map<std::string, torch::Tensor> src;
  for (const auto& p : m.named_parameters(true)) src[p.name] = p.value;
  for (const auto& b : m.named_buffers(true)) src[b.name] = b.value;
  return src;
}

torch::Tensor to_tensor(const onnx::Tensor& t) {
  return torch::from_blob(const_cast<float*>(t.data.data()), t.dims, torch::kFloat).clone();
}

// The backbone's parameters from an ONNX file (learn/onnx_io.h match_parameters: exact names, else Conv order),
// keyed by the encoder's names; `fc.*` too when the file has both under those names with float data.
std::map<std::string, torch::Tensor> onnx_tensors(const std::string& path, nn::Sequential& features) {
  const onnx::Model model = onnx::read_model(path);
  std::vector<onnx::ParamSpec> specs;
  for (const auto& p : features->named_parameters(true))
    specs.push_back({"features." + p.key(), p.value().sizes().vec()});
  const std::vector<const onnx::Tensor*> found = onnx::match_parameters(model, specs, path);
  std::map<std::string, torch::Tensor> src;
  for (std::size_t i = 0; i < specs.size(); ++i) src[specs[i].name] = to_tensor(*found[i]);
  for (const char* name : {"fc.weight", "fc.bias"})
    if (const onnx::Tensor* t = model.find(name); t && t->has_data) src[name] = to_tensor(*t);
  return src;
}

}  // namespace

void VisualEncoderImpl::load_backbone(const std::string& path) {
  if (!features) throw Error("visual.weights: backbone 'none' has no weights to load (" + path + ")");
  if (!std::filesystem::exists(path)) throw Error(path + ": backbone weights file not found");
  // ONNX by extension, or by content: a TorchScript file is a zip ("PK"), which no ModelProto starts like.
  const bool is_onnx = std::filesystem::path(path).extension() == ".onnx" || onnx::looks_like_onnx(path);
  const std::map<std::string, torch::Tensor> src = is_onnx ? onnx_tensors(path, features) : torchscript_tensors(path);
  // Check everything first, then copy: a refused file leaves the encoder as it was.
  std::vector<std::pair<torch::Tensor, torch::Tensor>> copies;
  for (auto& p : features->named_parameters(true)) {
    const std::string name = "features." + p.key();
    auto it = src.find(name);
    if (it == src.end()) throw Error(path + ": missing parameter '" + name + "' for backbone " + backbone_name);
    if (it->second.sizes() != p.value().sizes())
      throw Error(path + ": parameter '" + name + "' has shape " + c10::str(it->second.sizes()) + ", expected " +
                  c10::str(p.value().sizes()));
    copies.emplace_back(p.value(), it->second);
  }
  // An optional `fc` (512 -> embedding) in the file replaces the random projection.
  auto w = src.find("fc.weight");
  auto b = src.find("fc.bias");
  if (w != src.end() && b != src.end() && w->second.sizes() == fc->weight.sizes() &&
      b->second.sizes() == fc->bias.sizes()) {
    copies.emplace_back(fc->weight, w->second);
    copies.emplace_back(fc->bias, b->second);
  }
  torch::NoGradGuard ng;
  for (auto& [dst, from] : copies) dst.copy_(from);
}

void VisualEncoderImpl::save_backbone(const std::string& path) {
  if (!features) throw Error(path + ": backbone 'none' has no weights to save");
  torch::NoGradGuard ng;
  // The module tree mirrors the parameter names (features.<i>[.<child>].weight), as a scripted model has it.
  std::function<torch::jit::Module(const nn::Module&, const std::string&)> to_jit = [&](const nn::Module& m,
                                                                                     const std::string& qual) {
    torch::jit::Module j(c10::QualifiedName("__torch__.gradnav." + qual));
    for (const auto& p : m.named_parameters(false)) j.register_parameter(p.key(), p.value().detach().clone(), false);
    for (const auto& c : m.named_children()) j.register_module(c.key(), to_jit(*c.value(), qual + "_" + c.key()));
    return j;
  };
  torch::jit::Module root(c10::QualifiedName("__torch__.gradnav.VisualBackbone"));
  root.register_module("features", to_jit(*features, "Features"));
  root.register_module("fc", to_jit(*fc, "Fc"));
  root.register_attribute("backbone", c10::StringType::get(), backbone_name);
  write_file_atomic(path, [&](const std::string& tmp) {
    try {
      root.save(tmp);
    } catch (const std::exception& e) {
      throw Error(path + ": cannot write the backbone weights (" + std::string(e.what()).substr(0, 200) + ")");
    }
  });
}

// ------------------------------------------------------------------------------------------------ normalizer

RunningMeanStdImpl::RunningMeanStdImpl(int64_t dim) {
  mean = register_buffer("mean", torch::zeros({dim}, torch::kFloat64));
  var = register_buffer("var", torch::ones({dim}, torch::kFloat64));
  count = register_buffer("count", torch::full({1}, 1e-4, torch::kFloat64));
}

void RunningMeanStdImpl::update(const torch::Tensor& x_in) {
  torch::NoGradGuard ng;
  const torch::Tensor x = x_in.detach().to(torch::kFloat64).reshape({-1, mean.size(0)});
  const double n = double(x.size(0));
  if (n == 0) return;
  update_moments(x.mean(0), x.var(0, /*unbiased=*/false), n);
}

void RunningMeanStdImpl::update_moments(const torch::Tensor& bmean, const torch::Tensor& bvar, double n) {
  torch::NoGradGuard ng;
  const double c = count.item<double>();
  const double tot = c + n;
  const torch::Tensor delta = bmean - mean;
  const torch::Tensor m2 = var * c + bvar * n + delta.pow(2) * (c * n / tot);
  mean.copy_(mean + delta * (n / tot));
  var.copy_(m2 / tot);
  count.fill_(tot);
}

torch::Tensor RunningMeanStdImpl::normalize(const torch::Tensor& x) const { return normalize_with(x, mean, var); }

torch::Tensor RunningMeanStdImpl::normalize_with(const torch::Tensor& x, const torch::Tensor& m,
                                                 const torch::Tensor& v) {
  return (x - m.to(x.scalar_type())) / (v.to(x.scalar_type()) + 1e-5).sqrt();
}

torch::Tensor policy_act(Actor& actor, CENet& cenet, VisualEncoder& visual, RunningMeanStd* rms, bool use_cenet,
                         const torch::Tensor& obs_in, const torch::Tensor& rgb, torch::Tensor& history,
                         const PolicyInputs& inputs) {
  torch::NoGradGuard ng;
  const torch::Tensor obs = inputs.obs(obs_in.to(torch::kFloat));
  const int64_t n = obs.size(0);
  const torch::Tensor e = rgb.defined() && visual->features ? visual->forward(rgb) : torch::zeros({n, visual->embedding_dim});
  history = torch::cat({history.slice(1, 1), torch::cat({obs, e}, 1).unsqueeze(1)}, 1);
  const torch::Tensor z = use_cenet ? cenet->forward(history, false).z : torch::zeros({n, cenet->latent});
  torch::Tensor xa = torch::cat({obs, z, e}, 1);
  if (rms) xa = (*rms)->normalize(xa);
  return actor->act(xa, false);
}

// ------------------------------------------------------------------------------------------------ export

namespace {

// Emits TorchScript for a module tree into `code`, registering its weights on `m` under `prefix`_<k>.
struct ScriptGen {
  torch::jit::Module& m;
  std::string code;
  int counter = 0;

  std::string param(const torch::Tensor& t) {
    const std::string name = "p" + std::to_string(counter++);
    m.register_parameter(name, t.detach().clone().contiguous(), false);
    return "self." + name;
  }
  void line(const std::string& s) { code += "    " + s + "\n"; }

  void conv(const std::string& x, nn::Conv2dImpl& c) {
    const auto& o = c.options;
    const auto pad = c10::get<torch::ExpandingArray<2>>(o.padding());
    line(x + " = torch.conv2d(" + x + ", " + param(c.weight) + ", " + (o.bias() ? param(c.bias) : "None") + ", [" +
         std::to_string((*o.stride())[0]) + ", " + std::to_string((*o.stride())[1]) + "], [" +
         std::to_string((*pad)[0]) + ", " + std::to_string((*pad)[1]) + "])");
  }
  void linear(const std::string& x, nn::LinearImpl& l) {
    line(x + " = torch.linear(" + x + ", " + param(l.weight) + ", " + param(l.bias) + ")");
  }
  void sequential(const std::string& x, nn::Sequential& seq) {
    for (const auto& child : seq->children()) {
      if (auto* c = child->as<nn::Conv2d>()) conv(x, *c);
      else if (child->as<nn::ReLU>()) line(x + " = torch.relu(" + x + ")");
      else if (child->as<nn::ELU>()) line(x + " = torch.elu(" + x + ")");
      else if (auto* l = child->as<nn::Linear>()) linear(x, *l);
      else if (auto* ln = child->as<nn::LayerNorm>())
        line(x + " = torch.layer_norm(" + x + ", [" + std::to_string(ln->options.normalized_shape()[0]) + "], " +
             param(ln->weight) + ", " + param(ln->bias) + ", " + std::to_string(ln->options.eps()) + ")");
      else if (auto* mp = child->as<nn::MaxPool2d>()) {
        const auto& o = mp->options;
        line(x + " = torch.max_pool2d(" + x + ", [" + std::to_string((*o.kernel_size())[0]) + ", " +
             std::to_string((*o.kernel_size())[1]) + "], [" + std::to_string((*o.stride())[0]) + ", " +
             std::to_string((*o.stride())[1]) + "], [0, 0], [1, 1], " + (o.ceil_mode() ? "True" : "False") + ")");
      } else if (auto* f = child->as<FireImpl>()) {
        const std::string s = x + "_s";
        line(s + " = " + x);
        conv(s, *f->squeeze);
        line(s + " = torch.relu(" + s + ")");
        const std::string a = x + "_a", b = x + "_b";
        line(a + " = " + s);
        conv(a, *f->expand1x1);
        line(b + " = " + s);
        conv(b, *f->expand3x3);
        line(x + " = torch.cat([torch.relu(" + a + "), torch.relu(" + b + ")], 1)");
      } else {
        throw Error("export: unsupported layer " + child->name());
      }
    }
  }
  void mlp(const std::string& x, MlpImpl& net) {
    sequential(x, net.body);
    linear(x, *net.head);
  }
};

}  // namespace

void export_policy(const std::string& path, Actor& actor, CENet& cenet, VisualEncoder& visual, RunningMeanStd* rms,
                   bool use_cenet, int64_t obs_dim, const PolicyInputs& inputs, double lpf) {
  torch::NoGradGuard ng;
  torch::jit::Module m(c10::QualifiedName("__torch__.gradnav.Policy"));
  ScriptGen g{m, "", 0};
  const int64_t emb = visual->embedding_dim, lat = cenet->latent, hist = cenet->history, D = cenet->step_dim;
  if (D != obs_dim + emb) throw Error("export: CENet step size " + std::to_string(D) + " != obs " +
                                      std::to_string(obs_dim) + " + embedding " + std::to_string(emb));
  g.code += "def forward(self, obs: Tensor, rgb: Tensor, state: Tuple[Tensor, Tensor]) -> "
            "Tuple[Tensor, Tuple[Tensor, Tensor]]:\n";
  g.line("history, prev = state");
  g.line("n = obs.size(0)");
  if (!inputs.velocity) {
    check_policy_inputs(inputs, obs_dim);
    torch::Tensor mask = torch::ones({obs_dim});
    mask.slice(0, inputs.velocity_col, inputs.velocity_col + 3).zero_();
    g.line("obs = obs * " + g.param(mask));
  }
  if (visual->features) {
    g.line("x = rgb.permute([0, 3, 1, 2]).contiguous()");
    g.sequential("x", visual->features);
    g.line(visual->grid ? "e = torch.adaptive_avg_pool2d(x, [2, 2]).flatten(1)" : "e = x.mean([2, 3])");
    g.linear("e", *visual->fc);
  } else {
    g.line("e = torch.zeros([n, " + std::to_string(emb) + "], dtype=obs.dtype)");
  }
  g.line("h = torch.cat([history[:, 1:], torch.cat([obs, e], 1).unsqueeze(1)], 1)");
  if (use_cenet) {
    g.line("z = h.reshape([n, " + std::to_string(hist * D) + "])");
    g.mlp("z", *cenet->encoder);
    g.linear("z", *cenet->mu_head);
    g.line("z = z.clamp(-1000.0, 1000.0)");
  } else {
    g.line("z = torch.zeros([n, " + std::to_string(lat) + "], dtype=obs.dtype)");
  }
  g.line("a = torch.cat([obs, z, e], 1)");
  if (rms) {
    const std::string mean = g.param((*rms)->mean.to(torch::kFloat)), var = g.param((*rms)->var.to(torch::kFloat));
    g.line("a = (a - " + mean + ") / torch.sqrt(" + var + " + 1e-05)");
  }
  g.mlp("a", *actor->mlp);
  g.line("a = torch.tanh(a)");
  // The action filter with the float operations of learn/agent.h Agent::act; NaN in prev marks an episode start.
  char coef[96];
  std::snprintf(coef, sizeof coef, "%.17g * a + %.17g * prev", lpf, 1.0 - lpf);
  if (lpf < 1.0) g.line(std::string("a = torch.where(torch.isnan(prev), a, ") + coef + ")");
  g.line("return a, (h, a)");
  g.code += "def initial_state(self, n: int) -> Tuple[Tensor, Tensor]:\n";
  g.line("return torch.zeros([n, " + std::to_string(hist) + ", " + std::to_string(D) + "]), torch.full([n, 4], " +
         "float('nan'))");
  g.code += "def reset(self, state: Tuple[Tensor, Tensor], done: Tensor) -> Tuple[Tensor, Tensor]:\n";
  g.line("history, prev = state");
  g.line("history = torch.where(done.view([-1, 1, 1]), torch.zeros_like(history), history)");
  g.line("prev = torch.where(done.view([-1, 1]), torch.full_like(prev, float('nan')), prev)");
  g.line("return history, prev");
  std::ostringstream contract;
  contract << "gradnav policy. forward(obs [N," << obs_dim << "] float32 raw o_t = [h, q_WB wxyz, v_W, u_t, u_{t-1}], "
           << (inputs.depth_image ? "rgb [N,H,W,3] float32 = depth (m) / " + std::to_string(inputs.depth_max) +
                                        " clamped to [0,1] in all 3 channels"
                                  : std::string("rgb [N,H,W,3] float32 in [0,1]"))
           << " (backbone " << visual->backbone_name << "), history [N," << hist << ","
           << D << "] = last " << hist << " [o, e] oldest first, zeros at an episode start; prev [N,4] = the last action, "
           << "NaN at an episode start) -> (action [N,4] in [-1,1] = (roll, pitch, yaw rate, thrust), new state). "
           << "The action is low-pass filtered, a = " << lpf << " tanh(mu) + " << 1.0 - lpf
           << " prev (a = tanh(mu) at an episode start). initial_state(n) starts n episodes; reset(state, done "
           << "[N] bool) restarts the rows of envs whose episode ended. "
           << "e in R^" << emb << ", z in R^" << lat << (use_cenet ? " (CENet mean)" : " (zeros: CENet off)")
           << (rms ? ", inputs normalized with the stored running mean/std" : ", no normalization")
           << (inputs.velocity ? "." : "; the velocity columns of obs are zeroed inside (velocity-ablated policy).");
  m.register_attribute("contract", c10::StringType::get(), contract.str());
  for (const auto& p : m.parameters()) p.set_requires_grad(false);
  try {
    m.define(g.code);
  } catch (const std::exception& e) {
    throw Error("export: TorchScript compilation failed (" + std::string(e.what()).substr(0, 300) + ")");
  }
  write_file_atomic(path, [&](const std::string& tmp) {
    try {
      m.save(tmp);
    } catch (const std::exception& e) {
      throw Error(path + ": cannot write the TorchScript policy (" + std::string(e.what()).substr(0, 200) + ")");
    }
  });
}

int64_t num_parameters(nn::Module& m) {
  int64_t n = 0;
  for (const auto& p : m.parameters()) n += p.numel();
  return n;
}

}  // namespace gradnav::learn
