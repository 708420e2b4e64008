#include "sim/nav_env_config.h"

#include <filesystem>
#include <sstream>
#include <type_traits>
#include <vector>

#include "core/conventions.h"
#include "core/error.h"
#include "sim/reward_terms.h"

namespace gradnav::sim {

namespace fs = std::filesystem;

namespace {

std::string resolve_relative(const yaml::Reader& node, const std::string& path) {
  if (path.empty()) return path;  // "" keeps its meaning (the default)
  const fs::path p(path);
  if (p.is_absolute() || node.file.empty()) return p.lexically_normal().string();
  return (fs::path(node.file).parent_path() / p).lexically_normal().string();
}

void read(const yaml::Reader& r, const char* key, double* v, double lo, double hi) {
  if (r.has(key)) *v = r.child(key).as_double_in(lo, hi);
}

// Every reference.plan key with its PlanOptions field and range, the one list that the parser reads and
// reference_plan_key() writes: a key added here is parsed and keys the reference cache.
template <class Options, class Visit>
void for_each_plan_key(Options& o, Visit&& f) {
  f("drone_radius", o.drone_radius, 0.0, 5.0);
  f("margin", o.margin, 0.0, 5.0);
  f("search_slack", o.search_slack, 0.0, 5.0);
  f("v_max", o.v_max, 0.05, 50.0);
  f("a_max", o.a_max, 0.05, 100.0);
  f("waypoint_tolerance", o.waypoint_tolerance, 0.01, 100.0);
  f("pass_gate_centre", o.pass_gate_centre, 0, 1);
  f("max_attempts", o.max_attempts, 1, 100);
  f("planner", o.search.planner, 0, 0);
  f("seed", o.search.seed, 1, 2147483647);
  f("iterations", o.search.iterations_per_leg, 0, 10000000);
  f("time_limit", o.search.time_limit, 0.01, 3600.0);
  f("resolution", o.field.resolution, 0.01, 1.0);
  f("k_sigma", o.obstacles.k_sigma, 0.1, 10.0);
  f("min_radius", o.obstacles.min_radius, 1e-4, 1.0);
}

void read_plan_options(const yaml::Reader& r, planning::PlanOptions* o) {
  std::vector<const char*> keys;
  for_each_plan_key(*o, [&](const char* key, auto&, auto, auto) { keys.push_back(key); });
  r.check_keys(keys);
  for_each_plan_key(*o, [&](const char* key, auto& field, [[maybe_unused]] auto lo, [[maybe_unused]] auto hi) {
    if (!r.has(key)) return;
    const yaml::Reader v = r.child(key);
    using T = std::decay_t<decltype(field)>;
    if constexpr (std::is_same_v<T, bool>) {
      field = v.as_bool();
    } else if constexpr (std::is_same_v<T, planning::PlannerKind>) {
      try {
        field = planning::parse_planner_kind(v.as_string());
      } catch (const Error& e) {
        v.fail(e.what());
      }
    } else if constexpr (std::is_floating_point_v<T>) {
      field = v.as_double_in(lo, hi);
    } else {
      field = T(v.as_int_in(int(lo), int(hi)));
    }
  });
}

}  // namespace

planning::PlanOptions reference_plan_options(const NavEnvConfig& c) {
  planning::PlanOptions o = c.reference.plan;
  static_cast<planning::SolidGaussianFilter&>(o.obstacles) = c.obstacles;
  return o;
}

std::string reference_plan_key(const NavEnvConfig& c) {
  const planning::PlanOptions o = reference_plan_options(c);
  std::ostringstream s;
  s << std::hexfloat;  // exact: two values that print alike are equal
  for_each_plan_key(o, [&](const char* key, const auto& field, auto, auto) {
    using T = std::decay_t<decltype(field)>;
    if constexpr (std::is_enum_v<T>) s << key << '=' << int(field) << ';';
    else s << key << '=' << field << ';';
  });
  s << "min_opacity=" << o.obstacles.min_opacity << ";min_scale=" << o.obstacles.min_scale
    << ";max_scale=" << o.obstacles.max_scale << ';';
  return s.str();
}

NavEnvConfig NavEnvConfig::from_yaml(const yaml::Reader& root) {
  root.check_keys({"scene", "scene_cache_dir", "num_envs", "episode_length", "seed", "dtype", "num_threads",
                   "render", "reference", "start", "observation_noise", "dynamics", "domain_randomization",
                   "rewards", "termination", "success", "obstacles"});
  NavEnvConfig c;
  if (root.has("scene")) {
    c.scene = root.child("scene").as_string();
    const bool is_yaml = c.scene.size() > 5 && (c.scene.substr(c.scene.size() - 5) == ".yaml" ||
                                                c.scene.substr(c.scene.size() - 4) == ".yml");
    if (is_yaml) c.scene = resolve_relative(root, c.scene);
  }
  if (root.has("scene_cache_dir")) c.scene_cache_dir = resolve_relative(root, root.child("scene_cache_dir").as_string());
  if (root.has("num_envs")) c.num_envs = root.child("num_envs").as_int_in(1, 65536);
  if (root.has("episode_length")) c.episode_length = root.child("episode_length").as_int_in(1, 10000000);
  if (root.has("seed")) c.seed = std::uint64_t(root.child("seed").as_int_in(0, 2147483647));
  if (root.has("dtype")) {
    const std::string d = root.child("dtype").as_string();
    if (d != "float32" && d != "float64") root.child("dtype").fail("expected float32 or float64, got '" + d + "'");
    c.float64 = d == "float64";
  }
  if (root.has("num_threads")) c.num_threads = root.child("num_threads").as_int_in(0, 1024);
  if (root.has("render")) {
    const yaml::Reader r = root.child("render");
    r.check_keys({"enabled", "rgb", "width", "height", "depth_max"});
    c.render.enabled = r.get("enabled", c.render.enabled);
    c.render.rgb = r.get("rgb", c.render.rgb);
    if (r.has("width")) c.render.width = r.child("width").as_int_in(0, 4096);
    if (r.has("height")) c.render.height = r.child("height").as_int_in(0, 4096);
    if ((c.render.width == 0) != (c.render.height == 0)) r.fail("give both width and height, or neither");
    read(r, "depth_max", &c.render.depth_max, 0.1, 1e4);
  }
  if (root.has("reference")) {
    const yaml::Reader r = root.child("reference");
    r.check_keys({"source", "csv", "speed", "position_gain", "plan"});
    const std::string src = r.get("source", std::string(r.has("csv") ? "csv" : "plan"));
    if (src == "plan") c.reference.source = ReferenceConfig::Source::kPlan;
    else if (src == "csv") c.reference.source = ReferenceConfig::Source::kCsv;
    else if (src == "route") c.reference.source = ReferenceConfig::Source::kRoute;
    else r.child("source").fail("expected plan, csv or route, got '" + src + "'");
    if (r.has("csv")) c.reference.csv = resolve_relative(r, r.child("csv").as_string());
    if (c.reference.source == ReferenceConfig::Source::kCsv && c.reference.csv.empty())
      r.fail("source csv needs a 'csv' path");
    read(r, "speed", &c.reference.speed, 0.01, 100.0);
    read(r, "position_gain", &c.reference.position_gain, 0.0, 100.0);
    if (r.has("plan")) read_plan_options(r.child("plan"), &c.reference.plan);
  }
  if (root.has("start")) {
    const yaml::Reader r = root.child("start");
    r.check_keys({"position_range", "attitude_range", "velocity_range", "body_rate_range"});
    read(r, "position_range", &c.start.position_range, 0.0, 100.0);
    read(r, "attitude_range", &c.start.attitude_range, 0.0, 1.5);
    read(r, "velocity_range", &c.start.velocity_range, 0.0, 20.0);
    read(r, "body_rate_range", &c.start.body_rate_range, 0.0, 20.0);
  }
  read(root, "observation_noise", &c.observation_noise, 0.0, 10.0);
  if (root.has("dynamics")) c.dynamics = QuadConfig::from_yaml(root.child("dynamics"));
  if (root.has("domain_randomization"))
    c.domain_randomization = DomainRandomizationConfig::from_yaml(root.child("domain_randomization"));
  if (c.domain_randomization.enabled &&
      c.domain_randomization.max_thrust.lo * c.dynamics.thrust_range.hi <= c.domain_randomization.mass.hi * kGravity) {
    std::ostringstream s;
    s << "domain randomization can draw a vehicle that cannot hover: max_thrust " << c.domain_randomization.max_thrust.lo
      << " N x thrust_range.hi " << c.dynamics.thrust_range.hi << " <= mass " << c.domain_randomization.mass.hi
      << " kg x g";
    root.fail(s.str());
  }
  if (root.has("rewards")) {
    const yaml::Reader r = root.child("rewards");
    // The weights' keys are the reward table's term names.
    std::vector<const char*> keys{"obstacle_threshold", "fov_deg", "target_height", "velocity_eps", "waypoint_advance"};
    for (const RewardTerm& t : reward_terms()) keys.push_back(t.name);
    r.check_keys(keys);
    RewardConfig& w = c.rewards;
    for (const RewardTerm& t : reward_terms()) read(r, t.name, &(w.*t.weight), -1e4, 1e4);
    read(r, "obstacle_threshold", &w.obstacle_threshold, 0.01, 100.0);
    read(r, "fov_deg", &w.fov_deg, 1.0, 359.0);
    if (r.has("target_height")) {
      const yaml::Reader t = r.child("target_height");
      if (t.node.IsScalar() && t.node.Scalar() == "reference") {
        w.target_height_from_reference = true;
      } else {
        double parsed = 0.0;
        if (!t.node.IsScalar() || !YAML::convert<double>::decode(t.node, parsed))
          t.fail("expected a height in m, null or reference");
        w.has_target_height = true;
        w.target_height = t.as_double_in(-1e3, 1e3);
      }
    }
    read(r, "velocity_eps", &w.velocity_eps, 1e-4, 10.0);
    if (r.has("waypoint_advance")) {
      const std::string a = r.child("waypoint_advance").as_string();
      if (a != "passed" && a != "reached")
        r.child("waypoint_advance").fail("expected passed or reached, got '" + a + "'");
      w.waypoint_advance_on_pass = a == "passed";
    }
  }
  if (root.has("termination")) {
    const yaml::Reader r = root.child("termination");
    r.check_keys({"ceiling", "floor", "max_speed", "out_of_map", "drone_radius", "collision"});
    read(r, "ceiling", &c.termination.ceiling, -1e3, 1e3);
    read(r, "floor", &c.termination.floor, -1e3, 1e3);
    read(r, "max_speed", &c.termination.max_speed, 0.1, 1e3);
    read(r, "out_of_map", &c.termination.out_of_map, 0.0, 1e3);
    read(r, "drone_radius", &c.termination.drone_radius, 0.0, 10.0);
    c.termination.collision = r.get("collision", c.termination.collision);
    if (c.termination.floor >= c.termination.ceiling) r.fail("floor must lie below ceiling");
  }
  if (root.has("success")) {
    const yaml::Reader r = root.child("success");
    r.check_keys({"waypoint_radius", "min_clearance", "end_on_goal"});
    read(r, "waypoint_radius", &c.success.waypoint_radius, 0.01, 100.0);
    read(r, "min_clearance", &c.success.min_clearance, 0.0, 100.0);
    c.success.end_on_goal = r.get("end_on_goal", c.success.end_on_goal);
  }
  if (root.has("obstacles")) {
    const yaml::Reader r = root.child("obstacles");
    r.check_keys({"min_opacity", "min_scale", "max_scale"});
    read(r, "min_opacity", &c.obstacles.min_opacity, 0.0, 1.0);
    read(r, "min_scale", &c.obstacles.min_scale, 0.0, 1e4);
    read(r, "max_scale", &c.obstacles.max_scale, 1e-4, 1e4);
    if (c.obstacles.min_scale >= c.obstacles.max_scale) r.fail("min_scale must lie below max_scale");
  }
  return c;
}

NavEnvConfig NavEnvConfig::load(const std::string& yaml_path) { return from_yaml(yaml::reader(yaml_path)); }

}  // namespace gradnav::sim
