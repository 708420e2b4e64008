// gradnav scene make | info  (scene validate is registered by cli_plan.cpp: it needs planning/'s geometry).
#include <cstdio>
#include <memory>

#include "experiments/commands.h"
#include "render/scene_synth.h"
#include "render/splat_io.h"

namespace gradnav::cli {

void register_scene_commands(CLI::App& app) {
  CLI::App* scene = app.add_subcommand("scene", "Make, inspect and validate scenes");
  scene->require_subcommand(1);

  struct MakeArgs {
    std::vector<std::string> names;
    std::string out_dir = "scenes";
    int seed = 1;
    int gaussians = SynthOptions{}.target_gaussians;
    int sh_degree = 0;
  };
  auto make = std::make_shared<MakeArgs>();
  CLI::App* mk = scene->add_subcommand("make", "Synthesize named scenes (PLY + scene YAML)");
  mk->add_option("names", make->names, "Scene names, or 'all'")->required();
  mk->add_option("-o,--out", make->out_dir, "Output folder")->capture_default_str();
  mk->add_option("--seed", make->seed, "Synthesis seed")->capture_default_str();
  mk->add_option("--gaussians", make->gaussians, "Approximate number of Gaussians")
      ->check(CLI::Range(1000, 5000000))
      ->capture_default_str();
  mk->add_option("--sh-degree", make->sh_degree, "SH degree of the written scene")->check(CLI::Range(0, 3));
  mk->callback([make] {
    std::vector<std::string> names = make->names;
    if (names.size() == 1 && names[0] == "all") names = named_scene_names();
    for (const auto& name : names) {
      SynthOptions o;
      o.seed = make->seed;
      o.target_gaussians = make->gaussians;
      o.sh_degree = make->sh_degree;
      const SynthScene s = synthesize_scene(name, o);
      const std::string yaml = write_scene(s, make->out_dir);
      std::printf("%s: %zu Gaussians -> %s\n", name.c_str(), s.cloud.size(), yaml.c_str());
    }
  });

  auto info_file = std::make_shared<std::string>();
  CLI::App* info = scene->add_subcommand("info", "Statistics of a splat file (.ply, .splat) or scene YAML");
  info->add_option("file", *info_file, "Splat file or scene YAML")->required();
  info->callback([info_file] {
    std::string path = *info_file;
    const bool is_yaml = path.size() > 5 && (path.substr(path.size() - 5) == ".yaml" || path.substr(path.size() - 4) == ".yml");
    if (is_yaml) {
      const SceneSpec spec = SceneSpec::load(path);
      std::printf("scene %s: splat %s, %zu waypoints%s\n", spec.name.c_str(), spec.splat_path.c_str(),
                  spec.waypoints_W.size(), spec.gate ? ", gate" : "");
      path = spec.splat_path;
    }
    SplatReadReport report;
    const GaussianCloud cloud = read_splat_file(path, &report);
    std::printf("%s\n%s", path.c_str(), format_stats(compute_stats(cloud)).c_str());
    if (report.num_dropped_nonfinite) std::printf("dropped (non-finite): %zu\n", report.num_dropped_nonfinite);
  });
}

}  // namespace gradnav::cli
