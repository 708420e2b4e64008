find_package(CLI11 QUIET)
# Programs: the `gradnav` CLI and the benchmarks. Command families are added as their modules land.
set(GRADNAV_CLI_SOURCES gradnav_main.cpp cli_scene.cpp cli_render.cpp)
set(GRADNAV_CLI_LIBS gradnav_core gradnav_render)
if(TARGET gradnav_planning)
  list(APPEND GRADNAV_CLI_SOURCES cli_plan.cpp)
  list(APPEND GRADNAV_CLI_LIBS gradnav_planning)
  target_compile_definitions(gradnav_render INTERFACE GRADNAV_HAVE_PLANNING=1)
endif()
add_executable(gradnav ${GRADNAV_CLI_SOURCES})
target_link_libraries(gradnav PRIVATE ${GRADNAV_CLI_LIBS})
if(TARGET gradnav_learn)
  # Training commands, the shared train/eval library (run_lib) and the paper-experiment programs (exp_*.cpp).
  target_sources(gradnav PRIVATE cli_learn.cpp cli_experiment.cpp cli_encoder.cpp run_lib.cpp exp_common.cpp
                                 exp_sim_timing.cpp exp_ablation.cpp exp_curriculum.cpp exp_latent_pca.cpp
                                 exp_trajectories.cpp)
  target_link_libraries(gradnav PRIVATE gradnav_learn gradnav_sim_timing)
  target_compile_definitions(gradnav PRIVATE GRADNAV_HAVE_LEARN=1)
  # These sources include <torch/torch.h> (~20 s each to parse): precompile it once for them.
  target_precompile_headers(gradnav PRIVATE <torch/torch.h>)
  set_source_files_properties(${GRADNAV_CLI_SOURCES} PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
  # GCC 12 reports false -Wmaybe-uninitialized inside Eigen's AVX-512 packet code (the PCA's SVD and reductions).
  set_source_files_properties(exp_latent_pca.cpp PROPERTIES COMPILE_OPTIONS -Wno-maybe-uninitialized)
endif()

add_executable(bench_render bench_render.cpp)
target_link_libraries(bench_render PRIVATE gradnav_render)

if(TARGET gradnav_planning)
  add_executable(bench_plan bench_plan.cpp)
  target_link_libraries(bench_plan PRIVATE gradnav_planning)
endif()

if(TARGET gradnav_sim)
  # The step-time measurement, shared by bench_sim and `gradnav experiment sim-timing`.
  add_library(gradnav_sim_timing STATIC sim_timing.cpp)
  target_link_libraries(gradnav_sim_timing PUBLIC gradnav_sim)
  add_executable(bench_sim bench_sim.cpp)
  target_link_libraries(bench_sim PRIVATE gradnav_sim_timing)
endif()
