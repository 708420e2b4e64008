// gradnav: the project's one command-line program. `gradnav --help` lists the subcommands.
#include <cstdio>
#include <exception>

#include "core/allocator.h"
#include "core/error.h"
#include "experiments/commands.h"

int main(int argc, char** argv) {
  gradnav::retain_freed_memory();
  CLI::App app{"gradnav: vision-based drone navigation in Gaussian-splat scenes (GRaD-Nav in C++)"};
  app.require_subcommand(1);
  gradnav::cli::register_scene_commands(app);
  gradnav::cli::register_render_commands(app);
#ifdef GRADNAV_HAVE_PLANNING
  gradnav::cli::register_plan_commands(app);
#endif
#ifdef GRADNAV_HAVE_LEARN
  gradnav::cli::register_learn_commands(app);
  gradnav::cli::register_experiment_commands(app);
  gradnav::cli::register_encoder_commands(app);
#endif
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const gradnav::Error& e) {
    std::fprintf(stderr, "gradnav: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gradnav: internal error: %s\n", e.what());
    return 3;
  }
  return 0;
}
