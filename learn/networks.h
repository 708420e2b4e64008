// GRaD-Nav networks (paper Sec. III-B, reference §7), LibTorch modules on the CPU, float32, batch-first.
//
//   Actor       pi(a | o, z, e): x = [o_t (16), z_t (16), e_t (24)] (normalized) -> MLP 512-256-128 (Linear, ELU,
//               LayerNorm) -> mu [N, 4]; a = tanh(mu + exp(log_std) eps), log_std [4] learnable and state-independent
//               (init -1, reference §7.2). Deterministic evaluation uses tanh(mu).
//   Critic      V(s, z): x = [s_t (46), z_t (16)] (normalized) -> MLP 512-256-128 -> [N]. Orthogonal init, gain sqrt 2.
//   CENet       beta-VAE (Sec. III-B.4, reference §7.4): encoder over a history [N, H, D] (H = 5 steps of
//               [o_t, e_t], D = 16 + 24, oldest first) -> 256-256-256 -> (mu, logvar) [N, 16]; decoder 32-64-128-256
//               -> o_{t+1} [N, 16]. Loss = MSE(recon, o_{t+1}) + beta KL(q(z|H) || N(0, I)), mean over samples.
//   VisualEncoder  frozen conv backbone -> average pool -> 512 -> frozen Linear -> e [N, 24]; input rgb
//               [N, H, W, 3] in [0, 1]. Backbones: "small_cnn" (4 stride-2 convs, CPU-sized, frozen random, pooled
//               to a 2 x 2 grid of 128 channels), "small_cnn_global" (512 channels, global average) and
//               "squeezenet" (SqueezeNet 1.1 features; weights from a TorchScript or ONNX file with torchvision's
//               parameter names, e.g. features.3.squeeze.weight, or an anonymous ONNX export). No gradient
//               reaches the pixels or the encoder (DESIGN §4); weights come from init or a file
//               (visual.weights; `gradnav pretrain-encoder` writes one for small_cnn).
//   RunningMeanStd  per-feature running mean/variance (parallel merge, count init 1e-4, var init 1), normalize
//               (x - mu) / sqrt(var + 1e-5), differentiable in x (reference §4.6).
// All parameters and buffers are registered, so torch::save/torch::load of a module round-trips it.
#pragma once

#include <string>
#include <vector>

#include <torch/torch.h>

#include "learn/policy_inputs.h"

namespace gradnav::learn {

// Linear -> ELU -> LayerNorm blocks, then a Linear output (reference §7.2/7.3).
struct MlpImpl : torch::nn::Module {
  MlpImpl(int64_t in, const std::vector<int64_t>& units, int64_t out, bool layer_norm = true);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Sequential body{nullptr};
  torch::nn::Linear head{nullptr};
};
TORCH_MODULE(Mlp);

struct ActorImpl : torch::nn::Module {
  ActorImpl(int64_t in, const std::vector<int64_t>& units, int64_t action_dim, double log_std_init);
  torch::Tensor mean(const torch::Tensor& x);  // pre-tanh mean
  // tanh(mu + sigma eps) (reparameterized) when stochastic, tanh(mu) otherwise. `gen` may be undefined.
  torch::Tensor act(const torch::Tensor& x, bool stochastic, c10::optional<at::Generator> gen = c10::nullopt);
  // tanh(mu + sigma eps) for given standard-normal noise eps [N, action_dim] (the trainers draw it: learn/trainer.h).
  torch::Tensor sample(const torch::Tensor& x, const torch::Tensor& eps);
  Mlp mlp{nullptr};
  torch::Tensor log_std;
};
TORCH_MODULE(Actor);

struct CriticImpl : torch::nn::Module {
  CriticImpl(int64_t in, const std::vector<int64_t>& units);
  torch::Tensor forward(const torch::Tensor& x);  // [N]
  Mlp mlp{nullptr};
};
TORCH_MODULE(Critic);

struct CENetImpl : torch::nn::Module {
  CENetImpl(int64_t history, int64_t step_dim, int64_t target_dim, int64_t latent, const std::vector<int64_t>& enc_units,
            const std::vector<int64_t>& dec_units);
  struct Out {
    torch::Tensor z, mu, logvar, recon;
  };
  // hist [N, history, step_dim]; z sampled with `gen` (mu when !sample).
  Out forward(const torch::Tensor& hist, bool sample, c10::optional<at::Generator> gen = c10::nullopt);
  // z = mu + sigma eps for given standard-normal noise eps [N, latent] (mu when eps is undefined).
  Out forward_with_noise(const torch::Tensor& hist, const torch::Tensor& eps);
  // MSE(recon, target) + beta KL, averaged over rows where mask (bool [N]) is true; also returns the parts.
  static torch::Tensor loss(const Out& out, const torch::Tensor& target, double beta, double* recon_out = nullptr,
                            double* kl_out = nullptr);
  int64_t history, step_dim, latent;
  Mlp encoder{nullptr};
  torch::nn::Linear mu_head{nullptr}, logvar_head{nullptr};
  Mlp decoder{nullptr};
};
TORCH_MODULE(CENet);

// SqueezeNet 1.1 `features` (torchvision layout and parameter names): 3 -> 512 channels.
torch::nn::Sequential squeezenet11_features();
// A CPU-sized backbone: 4 convs (5x5 s2, 3x3 s2 x3) with ReLU, 3 -> 32 -> 64 -> 128 -> 128 channels pooled to a
// 2 x 2 grid (grid = true, "small_cnn") or -> 512 channels averaged globally ("small_cnn_global").
torch::nn::Sequential small_cnn_features(bool grid = true);

struct VisualEncoderImpl : torch::nn::Module {
  // backbone: "small_cnn" | "small_cnn_global" | "squeezenet" | "none" (e = 0, for state-only tasks).
  VisualEncoderImpl(const std::string& backbone, int64_t embedding_dim);
  torch::Tensor forward(const torch::Tensor& rgb_nhwc);  // [N, H, W, 3] -> [N, embedding_dim], no grad
  // The backbone's pooled features [N, 512] (what `fc` projects), with autograd where the parameters require
  // it (encoder pretraining, learn/encoder_pretrain.h); forward() is fc(pooled()) without gradient.
  // Without autograd the batch goes through the backbone in chunks of kChunk images (a chunk's features do not
  // depend on the rest of the batch), up to `threads` of them side by side, so the result is the same for any
  // thread count; with autograd as one batch.
  torch::Tensor pooled(const torch::Tensor& rgb_nhwc);
  static constexpr int64_t kChunk = 16;
  int threads = 1;  // see pooled(); the Agent sets the env's render thread count (idle while it encodes)
  // fc(features) -> [N, embedding_dim], recording a graph to fc's parameters when they require grad
  // (visual.train_projection: fc learns with the actor, the backbone stays frozen).
  torch::Tensor project(const torch::Tensor& features);
  // Copies the backbone's parameters (and an optional `fc` of the right shape) from a weights file:
  //   TorchScript  named parameters `features.*` with the backbone's names and shapes (torchvision's scripted
  //                squeezenet1_1 qualifies, and what save_backbone writes);
  //   ONNX         (extension .onnx, or a file that starts like a ModelProto) initializers named like the
  //                parameters (features.0.weight, or 0.weight from an export of `features` alone); where a name
  //                is missing (anonymous exports, onnx::Conv_123), the weight/bias inputs of the graph's Conv
  //                nodes in order, matched to the backbone's convs in order (learn/onnx_io.h). Every shape is
  //                checked.
  // Throws gradnav::Error naming the file and the parameter otherwise; nothing is changed then.
  void load_backbone(const std::string& path);
  // Writes the backbone (`features.*`) and `fc` as a TorchScript module that load_backbone reads.
  void save_backbone(const std::string& path);
  std::string backbone_name;
  int64_t embedding_dim;
  bool grid = false;  // 2 x 2 average pooling instead of global
  torch::nn::Sequential features{nullptr};
  torch::nn::Linear fc{nullptr};
};
TORCH_MODULE(VisualEncoder);

struct RunningMeanStdImpl : torch::nn::Module {
  explicit RunningMeanStdImpl(int64_t dim);
  void update(const torch::Tensor& x);  // x [N, dim], detached inside
  // The same merge from a batch's mean and (biased) variance [dim] over n rows (learn/distributed.h combines
  // ranks' batches into these).
  void update_moments(const torch::Tensor& batch_mean, const torch::Tensor& batch_var, double n);
  torch::Tensor normalize(const torch::Tensor& x) const;
  // Normalizes with explicit statistics (a snapshot taken at epoch start).
  static torch::Tensor normalize_with(const torch::Tensor& x, const torch::Tensor& mean, const torch::Tensor& var);
  torch::Tensor mean, var, count;  // [dim], [dim], [1] (float64)
};
TORCH_MODULE(RunningMeanStd);

// The deterministic policy step (evaluation and export share it): o = inputs.obs(obs) (velocity columns zeroed
// when inputs.velocity is false), f = [o, e(image)], history <- push(history, f) (oldest dropped),
// z = CENet mu(history) (zeros when use_cenet is false), a = tanh(actor mu(norm([o, z, e]))).
// obs [N, obs_dim] raw; image [N, H, W, 3] in [0, 1] = inputs.image(observation) (rgb, or the scaled depth) or
// undefined (e = 0); history [N, H, obs_dim + e_dim]. rms may be null (no normalization). Returns a [N, 4] in
// [-1, 1], before the trainer's low-pass filter.
torch::Tensor policy_act(Actor& actor, CENet& cenet, VisualEncoder& visual, RunningMeanStd* rms, bool use_cenet,
                         const torch::Tensor& obs, const torch::Tensor& image, torch::Tensor& history,
                         const PolicyInputs& inputs = {});

// Writes the policy (visual encoder + CENet + actor + normalizer + action filter) as one TorchScript module,
// loadable with torch.jit.load (Python) or torch::jit::load (C++):
//   forward(obs: Tensor[N, obs_dim] float32 raw, rgb: Tensor[N, H, W, 3] float32 in [0, 1],
//           state: (history Tensor[N, H, D], prev Tensor[N, 4])) -> (action Tensor[N, 4] in [-1, 1], new state)
//       policy_act above, then the low-pass filter a = lpf a + (1 - lpf) prev except where prev is NaN (an episode
//       start): learn/agent.h Agent::act, the same float operations. The module zeroes the velocity columns itself
//       (inputs.velocity false); with inputs.depth_image `rgb` is the image PolicyInputs::image makes (depth /
//       depth_max in [0, 1], 3 channels)
//   initial_state(n: int) -> (zeros [n, H, D], NaN [n, 4]) (n new episodes)
//   reset(state, done: Tensor[N] bool) -> state with the rows of `done` restarted
//   attribute `contract` (str): this contract with the dimensions filled in.
// lpf 1 = no filter. Supported backbones: small_cnn, squeezenet, none (rgb is then ignored). Throws gradnav::Error
// on write failure.
void export_policy(const std::string& path, Actor& actor, CENet& cenet, VisualEncoder& visual, RunningMeanStd* rms,
                   bool use_cenet, int64_t obs_dim, const PolicyInputs& inputs = {}, double lpf = 1.0);

// Parameter count of a module (tests, logs).
int64_t num_parameters(torch::nn::Module& m);

}  // namespace gradnav::learn
