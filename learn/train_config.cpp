#include "learn/train_config.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "core/error.h"

namespace gradnav::learn {

namespace {

std::vector<int64_t> read_units(const yaml::Reader& r) {
  const std::vector<double> v = r.as_doubles(0);
  if (v.empty() || v.size() > 8) r.fail("expected 1 to 8 layer widths");
  std::vector<int64_t> out;
  for (double d : v) {
    if (d < 1 || d > 8192 || d != std::floor(d)) r.fail("layer widths must be integers in [1, 8192]");
    out.push_back(int64_t(d));
  }
  return out;
}

void rd(const yaml::Reader& r, const char* key, double* v, double lo, double hi) {
  if (r.has(key)) *v = r.child(key).as_double_in(lo, hi);
}
void ri(const yaml::Reader& r, const char* key, int* v, int lo, int hi) {
  if (r.has(key)) *v = r.child(key).as_int_in(lo, hi);
}
// The keys the actor and critic sections share: the hidden layer widths and the learning rate.
void read_network(const yaml::Reader& r, std::vector<int64_t>* units, double* lr) {
  if (r.has("units")) *units = read_units(r.child("units"));
  rd(r, "lr", lr, 0.0, 1.0);
}

bool is_eval_seed(const TrainConfig& c, std::uint64_t seed) {
  return std::find(c.eval_seeds.begin(), c.eval_seeds.end(), seed) != c.eval_seeds.end();
}

}  // namespace

double TrainConfig::lr_at(double lr0, int epoch, int length) const {
  const int n = length > 0 ? length : max_epochs;
  const double f = n > 0 ? std::min(1.0, double(epoch) / double(n)) : 0.0;
  if (lr_schedule == "cosine") return lr_min + (lr0 - lr_min) * 0.5 * (1.0 + std::cos(M_PI * f));
  if (lr_schedule == "linear") return lr_min + (lr0 - lr_min) * (1.0 - f);
  return lr0;
}

TrainConfig TrainConfig::from_yaml(const yaml::Reader& root) {
  root.check_keys({"seed", "num_threads", "max_epochs", "horizon", "gamma", "lambda", "lpf", "obs_rms",
                   "save_interval", "actor", "critic", "cenet", "visual", "observation", "optim", "eval",
                   "validation", "env", "task", "hover", "scenes"});
  TrainConfig c;
  if (root.has("seed")) c.seed = std::uint64_t(root.child("seed").as_int_in(0, 2147483647));
  ri(root, "num_threads", &c.num_threads, 1, 256);
  ri(root, "max_epochs", &c.max_epochs, 1, 10000000);
  ri(root, "horizon", &c.horizon, 1, 10000);
  rd(root, "gamma", &c.gamma, 0.0, 1.0);
  rd(root, "lambda", &c.lambda, 0.0, 0.999999);
  rd(root, "lpf", &c.lpf, 0.01, 1.0);
  c.obs_rms = root.get("obs_rms", c.obs_rms);
  ri(root, "save_interval", &c.save_interval, 0, 10000000);
  if (root.has("actor")) {
    const yaml::Reader r = root.child("actor");
    r.check_keys({"units", "lr", "log_std_init"});
    read_network(r, &c.actor_units, &c.actor_lr);
    rd(r, "log_std_init", &c.log_std_init, -20.0, 5.0);
  }
  if (root.has("critic")) {
    const yaml::Reader r = root.child("critic");
    r.check_keys({"units", "lr", "iterations", "num_batch", "target_alpha"});
    read_network(r, &c.critic_units, &c.critic_lr);
    ri(r, "iterations", &c.critic_iterations, 0, 10000);
    ri(r, "num_batch", &c.critic_batches, 1, 10000);
    rd(r, "target_alpha", &c.target_alpha, 0.0, 1.0);
  }
  if (root.has("cenet")) {
    const yaml::Reader r = root.child("cenet");
    r.check_keys({"enabled", "history", "latent", "encoder_units", "decoder_units", "kl_weight", "lr", "weight_decay",
                  "iterations"});
    c.cenet_enabled = r.get("enabled", c.cenet_enabled);
    ri(r, "history", &c.history, 1, 1000);
    ri(r, "latent", &c.latent, 1, 4096);
    if (r.has("encoder_units")) c.cenet_encoder_units = read_units(r.child("encoder_units"));
    if (r.has("decoder_units")) c.cenet_decoder_units = read_units(r.child("decoder_units"));
    rd(r, "kl_weight", &c.kl_weight, 0.0, 1e4);
    rd(r, "lr", &c.cenet_lr, 0.0, 1.0);
    rd(r, "weight_decay", &c.cenet_weight_decay, 0.0, 10.0);
    ri(r, "iterations", &c.cenet_iterations, 0, 10000);
  }
  if (root.has("visual")) {
    const yaml::Reader r = root.child("visual");
    r.check_keys({"backbone", "weights", "embedding", "train_projection", "input", "aux_waypoint", "aux_samples",
                  "aux_iterations", "aux_backbone"});
    c.backbone = r.get("backbone", c.backbone);
    if (c.backbone != "small_cnn" && c.backbone != "small_cnn_global" && c.backbone != "squeezenet" &&
        c.backbone != "none")
      r.child("backbone").fail("expected small_cnn, small_cnn_global, squeezenet or none, got '" + c.backbone + "'");
    if (r.has("weights")) {
      c.backbone_weights = r.child("weights").as_string();
      namespace fs = std::filesystem;
      if (!c.backbone_weights.empty() && fs::path(c.backbone_weights).is_relative() && !r.file.empty())
        c.backbone_weights = (fs::path(r.file).parent_path() / c.backbone_weights).lexically_normal().string();
    }
    ri(r, "embedding", &c.embedding, 1, 4096);
    c.train_projection = r.get("train_projection", c.train_projection);
    c.visual_input = r.get("input", c.visual_input);
    if (c.visual_input != "rgb" && c.visual_input != "depth")
      r.child("input").fail("expected rgb or depth, got '" + c.visual_input + "'");
    rd(r, "aux_waypoint", &c.aux_waypoint, 0.0, 1e6);
    ri(r, "aux_samples", &c.aux_samples, 1, 4096);
    ri(r, "aux_iterations", &c.aux_iterations, 1, 1000);
    if (c.aux_waypoint > 0 && c.backbone == "none")
      r.child("aux_waypoint").fail("needs a visual backbone (backbone is none)");
    c.aux_backbone = r.get("aux_backbone", c.aux_backbone);
    if (c.aux_backbone && c.aux_waypoint <= 0)
      r.child("aux_backbone").fail("trains the backbone with the auxiliary waypoint loss: set aux_waypoint > 0");
  }
  if (root.has("observation")) {
    const yaml::Reader r = root.child("observation");
    r.check_keys({"velocity"});
    c.obs_velocity = r.get("velocity", c.obs_velocity);
  }
  if (root.has("optim")) {
    const yaml::Reader r = root.child("optim");
    r.check_keys({"betas", "weight_decay", "grad_norm", "lr_schedule", "lr_min"});
    if (r.has("betas")) {
      const std::vector<double> b = r.child("betas").as_doubles(2);
      if (b[0] < 0 || b[0] >= 1 || b[1] < 0 || b[1] >= 1) r.child("betas").fail("betas must lie in [0, 1)");
      c.beta1 = b[0];
      c.beta2 = b[1];
    }
    rd(r, "weight_decay", &c.weight_decay, 0.0, 10.0);
    rd(r, "grad_norm", &c.grad_norm, 1e-6, 1e6);
    c.lr_schedule = r.get("lr_schedule", c.lr_schedule);
    if (c.lr_schedule != "cosine" && c.lr_schedule != "linear" && c.lr_schedule != "constant")
      r.child("lr_schedule").fail("expected cosine, linear or constant, got '" + c.lr_schedule + "'");
    rd(r, "lr_min", &c.lr_min, 0.0, 1.0);
  }
  if (root.has("eval")) {
    const yaml::Reader r = root.child("eval");
    r.check_keys({"num_envs", "seed", "seeds"});
    ri(r, "num_envs", &c.eval_num_envs, 1, 4096);
    if (r.has("seed") && r.has("seeds")) r.fail("give seed (one) or seeds (a list), not both");
    if (r.has("seed")) c.eval_seeds = {std::uint64_t(r.child("seed").as_int_in(0, 2147483647))};
    if (r.has("seeds")) {
      const yaml::Reader s = r.child("seeds");
      if (!s.node.IsSequence() || s.node.size() == 0) s.fail("expected a non-empty list of seeds");
      c.eval_seeds.clear();
      for (std::size_t i = 0; i < s.node.size(); ++i) {
        const std::uint64_t v = std::uint64_t(yaml::Reader{s.node[i], s.file, s.path + "[" + std::to_string(i) + "]"}
                                                   .as_int_in(0, 2147483647));
        if (std::find(c.eval_seeds.begin(), c.eval_seeds.end(), v) != c.eval_seeds.end())
          s.fail("seed " + std::to_string(v) + " is listed twice");
        c.eval_seeds.push_back(v);
      }
    }
  }
  if (root.has("validation")) {
    const yaml::Reader r = root.child("validation");
    r.check_keys({"interval", "num_envs", "seed"});
    ri(r, "interval", &c.validation_interval, 0, 10000000);
    ri(r, "num_envs", &c.validation_num_envs, 1, 4096);
    if (r.has("seed")) c.validation_seed = std::uint64_t(r.child("seed").as_int_in(0, 2147483647));
    if (c.validation_interval > 0 && is_eval_seed(c, c.validation_seed))
      (r.has("seed") ? r.child("seed") : r).fail("seed " + std::to_string(c.validation_seed) +
                                                 " is an evaluation seed (eval.seeds): selecting on the evaluation's "
                                                 "own starts would overstate its result");
  }
  c.task = root.get("task", c.task);
  if (c.task != "nav" && c.task != "hover") root.child("task").fail("expected nav or hover, got '" + c.task + "'");
  if (root.has("env")) c.env = sim::NavEnvConfig::from_yaml(root.child("env"));
  if (root.has("scenes")) {
    const yaml::Reader s = root.child("scenes");
    if (!s.node.IsSequence() || s.node.size() == 0) s.fail("expected a non-empty list of scenes");
    for (std::size_t i = 0; i < s.node.size(); ++i)
      c.scenes.push_back(yaml::Reader{s.node[i], s.file, s.path + "[" + std::to_string(i) + "]"}.as_string());
    if (c.task != "nav") s.fail("a scene mixture needs task: nav");
    if (int(c.scenes.size()) > c.env.num_envs)
      s.fail(std::to_string(c.scenes.size()) + " scenes for env.num_envs " + std::to_string(c.env.num_envs) +
             ": every scene needs an env");
  }
  if (c.task == "nav" && is_eval_seed(c, c.env.seed))
    (root.has("env") ? root.child("env") : root)
        .fail("seed " + std::to_string(c.env.seed) + " is an evaluation seed (eval.seeds): training on the "
              "evaluation's starts would overstate its result");
  if (root.has("hover")) c.hover = HoverEnvConfig::from_yaml(root.child("hover"));
  return c;
}

PolicyInputs TrainConfig::policy_inputs() const {
  PolicyInputs in;
  in.velocity = obs_velocity;
  in.velocity_col = task == "hover" ? HoverEnv::kVelocityCol : sim::obs_layout::kVelocity;
  in.depth_image = visual_input == "depth";
  in.depth_max = env.render.depth_max;
  return in;
}

TrainConfig TrainConfig::load(const std::string& path) { return from_yaml(yaml::reader(path)); }

yaml::Reader TrainConfig::reader_of_text(const std::string& text, const std::string& file) {
  YAML::Node node;
  try {
    node = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error(file + ": " + e.what());
  }
  if (node.IsNull()) node = YAML::Node(YAML::NodeType::Map);
  return yaml::Reader{node, file, ""};
}

TrainConfig TrainConfig::parse(const std::string& text, const std::string& file) {
  return from_yaml(reader_of_text(text, file));
}

}  // namespace gradnav::learn
