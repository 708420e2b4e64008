#include "learn/evaluate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>


#include "learn/envs.h"
#include "learn/ppo.h"
#include "render/image_io.h"
#include "learn/trainer.h"
#include "core/error.h"

namespace gradnav::learn {

namespace {

cv::Mat to_bgr(const at::Tensor& rgb_hw3) {
  const at::Tensor f = rgb_hw3.to(at::kFloat).contiguous();
  return rgb_to_mat(f.data_ptr<float>(), int(f.size(1)), int(f.size(0)));
}

// Drone 0's pictures of an observation for the video (black RGB when only depth is rendered).
VideoFrame video_frame(const sim::Observation& o, double depth_max) {
  VideoFrame v;
  const at::Tensor d = o.depth[0].to(at::kFloat).contiguous();
  const int w = int(d.size(1)), h = int(d.size(0));
  v.depth = depth_to_mat(d.data_ptr<float>(), w, h, float(depth_max));
  v.rgb = o.rgb.defined() ? to_bgr(o.rgb[0]) : cv::Mat::zeros(h, w, CV_8UC3);
  return v;
}

// n, k and the reward's mean and population std from the traces' episode summaries (what evaluate() and
// pool_results() report).
void summarize_traces(EvalResult* r) {
  r->n = int(r->traces.size());
  r->k = 0;
  double mean = 0, sq = 0;
  for (const DroneTrace& t : r->traces) {
    r->k += t.summary.success;
    mean += t.summary.episode_return;
    sq += t.summary.episode_return * t.summary.episode_return;
  }
  if (r->n == 0) return;
  mean /= double(r->n);
  r->reward_mean = mean;
  r->reward_std = std::sqrt(std::max(0.0, sq / double(r->n) - mean * mean));
}

}  // namespace

std::pair<double, double> wilson_interval(int k, int n) {
  if (n <= 0) return {0.0, 1.0};
  const double z = 1.959963984540054, p = double(k) / n, z2n = z * z / n;
  const double centre = (p + z2n / 2) / (1 + z2n);
  const double half = z * std::sqrt(p * (1 - p) / n + z2n / (4.0 * n)) / (1 + z2n);
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

std::string eval_summary_line(const EvalResult& r) {
  const auto [lo, hi] = wilson_interval(r.k, r.n);
  char b[200];
  std::snprintf(b, sizeof b, "success %d/%d (95 %% CI %.2f-%.2f), reward %.1f ± %.1f", r.k, r.n, lo, hi,
                r.reward_mean, r.reward_std);
  return b;
}

std::string per_seed_line(const EvalResult& r) {
  std::string s;
  for (const SeedResult& p : r.per_seed)
    s += (s.empty() ? "" : "; ") + std::to_string(p.seed) + ": " + std::to_string(p.k) + "/" + std::to_string(p.n);
  return s;
}

std::string seed_list(const std::vector<std::uint64_t>& seeds) {
  std::string s;
  for (const std::uint64_t v : seeds) s += (s.empty() ? "" : ", ") + std::to_string(v);
  return s;
}

EvalResult pool_results(std::vector<EvalResult> results) {
  if (results.empty()) return {};
  EvalResult out = std::move(results[0]);
  for (std::size_t i = 1; i < results.size(); ++i) {
    EvalResult& r = results[i];
    out.per_seed.insert(out.per_seed.end(), r.per_seed.begin(), r.per_seed.end());
    for (DroneTrace& t : r.traces) out.traces.push_back(std::move(t));
  }
  summarize_traces(&out);
  return out;
}

std::vector<std::uint64_t> eval_seeds(const TrainConfig& cfg, const EvalOptions& opt) {
  return opt.seeds.empty() ? cfg.eval_seeds : opt.seeds;
}

sim::NavEnvConfig eval_env_config(const TrainConfig& cfg, const EvalOptions& opt, std::uint64_t seed) {
  sim::NavEnvConfig e = cfg.env;
  if (!opt.scene.empty()) e.scene = opt.scene;
  e.num_envs = opt.num_envs > 0 ? opt.num_envs : cfg.eval_num_envs;
  e.seed = seed;
  if (opt.episode_length > 0) e.episode_length = opt.episode_length;
  return e;
}

std::unique_ptr<NavEnvAdapter> make_eval_env(const TrainConfig& cfg, const EvalOptions& opt) {
  return std::make_unique<NavEnvAdapter>(make_nav_env(eval_env_config(cfg, opt, eval_seeds(cfg, opt)[0])));
}

EvalResult evaluate_seeds(const Agent& agent, const TrainConfig& cfg, const EvalOptions& opt, TrainEnv* first) {
  std::vector<EvalResult> results;
  for (const std::uint64_t seed : eval_seeds(cfg, opt)) {
    std::unique_ptr<TrainEnv> own;
    TrainEnv* env = results.empty() ? first : nullptr;
    if (!env) {
      TrainConfig c = cfg;
      c.env = eval_env_config(cfg, opt, seed);
      c.scenes.clear();  // evaluation flies one scene (a mixture's: options.scene or env.scene)
      c.hover.num_envs = c.env.num_envs;
      c.hover.seed = seed;
      own = make_env(c);
      env = own.get();
    }
    const int length = env->nav() ? env->nav()->config().episode_length
                                  : opt.episode_length > 0 ? opt.episode_length : cfg.hover.episode_length;
    EvalOptions o = opt;
    o.frames = opt.frames && results.empty();  // pictures of the first seed's drone 0 only
    o.video = opt.video && results.empty();
    results.push_back(evaluate(agent, *env, length, o));
    results.back().per_seed = {{seed, results.back().k, results.back().n}};
  }
  return pool_results(std::move(results));
}

EvalResult evaluate(const Agent& agent, sim::NavEnv& env, const EvalOptions& opt) {
  NavEnvAdapter adapter(env);
  return evaluate(agent, adapter, env.config().episode_length, opt);
}

EvalResult evaluate(const Agent& agent, TrainEnv& env, int episode_length, const EvalOptions& opt) {
  const int64_t n = env.num_envs();
  sim::NavEnv* nav = env.nav();
  const std::vector<Eigen::Vector3d> wps = nav ? nav->waypoints() : std::vector<Eigen::Vector3d>{};
  EvalResult res;
  if (nav) res.scene = nav->scene().name;
  res.n = int(n);
  res.traces.resize(std::size_t(n));
  for (DroneTrace& t : res.traces) t.closest_approach.assign(wps.size(), std::numeric_limits<double>::infinity());
  if (opt.latent && !agent.use_cenet()) throw Error("evaluate: latent recording needs a policy with CENet enabled");
  auto record = [&](DroneTrace& t, const Eigen::Vector3f& p, float speed) {
    t.p_W.push_back(p);
    t.speed.push_back(speed);
    for (std::size_t w = 0; w < wps.size(); ++w)
      t.closest_approach[w] = std::min(t.closest_approach[w], (p.cast<double>() - wps[w]).norm());
  };
  auto positions = [](const at::Tensor& priv) {
    return priv.slice(1, sim::obs_layout::kPrivPosition, sim::obs_layout::kPrivPosition + 3).to(at::kFloat).contiguous();
  };
  // Building a NavEnv sets its own render thread count: acting uses the training's LibTorch thread count.
  if (opt.num_threads > 0) torch::set_num_threads(opt.num_threads);
  torch::NoGradGuard ng;
  sim::Observation obs = env.reset();
  Agent::State state = agent.initial_state(n);
  if (nav) {
    const at::Tensor p = positions(obs.privileged);
    for (int64_t i = 0; i < n; ++i) {
      const float* q = p.data_ptr<float>() + 3 * i;
      record(res.traces[std::size_t(i)], Eigen::Vector3f(q[0], q[1], q[2]), 0.0f);
    }
  }
  CENet cenet = agent.cenet;
  int finished = 0;
  const bool video = opt.video && nav && nav->config().render.enabled;
  for (int t = 0; t < episode_length + 1 && finished < n; ++t) {
    if (opt.frames && obs.rgb.defined() && !res.traces[0].done && t % 4 == 0) res.frames.push_back(to_bgr(obs.rgb[0]));
    if (video && !res.traces[0].done) {
      VideoFrame v = video_frame(obs, nav->config().render.depth_max);
      v.step = t;
      v.waypoints_reached = nav->waypoints_reached()[0];
      v.reference_index = nav->reference_index()[0];
      res.video.push_back(std::move(v));
    }
    const torch::Tensor a_f = agent.act(obs, state);
    if (opt.latent) {
      const torch::Tensor z = cenet->forward(state.history, false).mu.to(torch::kFloat).contiguous();
      const int64_t L = z.size(1);
      for (int64_t i = 0; i < n; ++i) {
        DroneTrace& tr = res.traces[std::size_t(i)];
        if (tr.done) continue;
        const float* zi = z.data_ptr<float>() + L * i;
        tr.z.emplace_back(zi, zi + L);
      }
    }
    sim::StepResult r = env.step(a_f);
    if (nav) {
      const at::Tensor p = positions(r.final.privileged);
      const at::Tensor v = r.final.privileged.slice(1, sim::obs_layout::kVelocity, sim::obs_layout::kVelocity + 3)
                               .norm(2, 1)
                               .to(at::kFloat)
                               .contiguous();
      for (int64_t i = 0; i < n; ++i) {
        DroneTrace& tr = res.traces[std::size_t(i)];
        if (tr.done) continue;
        const float* q = p.data_ptr<float>() + 3 * i;
        record(tr, Eigen::Vector3f(q[0], q[1], q[2]), v.data_ptr<float>()[i]);
      }
    }
    for (const sim::EpisodeSummary& s : r.finished) {
      DroneTrace& tr = res.traces[std::size_t(s.env)];
      if (tr.done) continue;
      tr.summary = s;
      tr.done = true;
      ++finished;
      // The state that ended drone 0's episode, from the observation before the automatic reset.
      if (video && s.env == 0 && !res.video.empty()) {
        VideoFrame v = video_frame(r.final, nav->config().render.depth_max);
        v.step = s.length;
        v.waypoints_reached = s.waypoints_reached;
        v.reference_index = res.video.back().reference_index;
        res.video.push_back(std::move(v));
      }
    }
    Agent::reset_done(state, r.terminated.logical_or(r.truncated));
    obs = r.next;
  }
  summarize_traces(&res);
  res.per_seed = {{nav ? nav->config().seed : 0, res.k, res.n}};
  return res;
}

LoadedPolicy load_policy(const std::string& checkpoint, const std::string& config_path, const EvalOptions& opt) {
  namespace fs = std::filesystem;
  const fs::path run = fs::path(checkpoint).parent_path().parent_path();
  LoadedPolicy lp;
  // PpoConfig reads a TrainConfig and a PPO run's `ppo:` section (any algorithm's checkpoint evaluates alike).
  lp.cfg = config_path.empty()
               ? PpoConfig::parse(Trainer::read_config_text(checkpoint), (run / "config.yaml").string()).train
               : PpoConfig::load(config_path).train;
  if (lp.cfg.task != "nav")
    throw Error(checkpoint + ": evaluation needs a nav-task checkpoint (this one is " + lp.cfg.task + ")");
  lp.env = make_eval_env(lp.cfg, opt);
  torch::manual_seed(lp.cfg.seed);  // the weights come from the file; seeded only so that nothing else differs
  lp.agent = std::make_unique<Agent>(lp.cfg, lp.env->obs_dim());
  lp.agent->load_weights(checkpoint);
  torch::set_num_threads(lp.cfg.num_threads);  // acting as in training (building the env set its own count)
  return lp;
}

}  // namespace gradnav::learn
