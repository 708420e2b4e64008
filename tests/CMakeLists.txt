# One test executable per module; tests/<module>/*.cpp, sharing one Catch2 main.
add_library(gradnav_test_main STATIC test_main.cpp)
target_link_libraries(gradnav_test_main PUBLIC Catch2::Catch2 gradnav_core)
foreach(module core render planning sim learn)
  file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*.cpp)
  if(_srcs AND TARGET gradnav_${module})
    add_executable(test_${module} ${_srcs})
    target_link_libraries(test_${module} PRIVATE gradnav_test_main gradnav_${module})
    target_compile_definitions(test_${module} PRIVATE GRADNAV_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
    # A case that cannot run here (a tool or Python package missing) says GRADNAV_SKIPPED and counts as skipped.
    catch_discover_tests(test_${module} TEST_PREFIX "${module}: "
                         PROPERTIES TIMEOUT 600 SKIP_REGULAR_EXPRESSION "GRADNAV_SKIPPED")
  endif()
endforeach()

# learn/'s data-parallel tests launch `gradnav train` as several processes (tests/learn/test_distributed.cpp).
if(TARGET gradnav AND TARGET test_learn)
  target_compile_definitions(test_learn PRIVATE GRADNAV_BIN="$<TARGET_FILE:gradnav>")
  add_dependencies(test_learn gradnav)
endif()
# tests/render/test_splat_formats.cpp writes gzip and zstd streams with its own encoders.
if(TARGET test_render)
  target_link_libraries(test_render PRIVATE ZLIB::ZLIB PkgConfig::LIBZSTD)
endif()

# Smoke tests of the experiment programs at --budget tiny: each runs end to end and must write its table.
# They share one scene cache in the build tree (named scenes are synthesized on first use).
if(TARGET gradnav)
  set(GRADNAV_SMOKE_DIR ${CMAKE_BINARY_DIR}/smoke)
  file(MAKE_DIRECTORY ${GRADNAV_SMOKE_DIR})
  function(gradnav_smoke_test name)
    set(_out ${GRADNAV_SMOKE_DIR}/${name})
    add_test(NAME "experiments: ${name} --budget tiny"
             COMMAND sh -c "\"$<TARGET_FILE:gradnav>\" experiment ${name} --budget tiny -o ${_out} ${ARGN} && test -s ${_out}/table.md && test -s ${_out}/table.csv"
             WORKING_DIRECTORY ${GRADNAV_SMOKE_DIR})
    set_tests_properties("experiments: ${name} --budget tiny" PROPERTIES TIMEOUT 600
                         ENVIRONMENT GRADNAV_SCENE_DIR=${GRADNAV_SMOKE_DIR}/scenes)
  endfunction()
  gradnav_smoke_test(sim-timing)
  # A sweep split over two jobs (--shard 0/2, 1/2) and the table built from their runs (--collect).
  set(_out ${GRADNAV_SMOKE_DIR}/ablation_shards)
  add_test(NAME "experiments: ablation --shard I/2 + --collect"
           COMMAND sh -c "rm -rf ${_out} && for s in 0/2 1/2; do \"$<TARGET_FILE:gradnav>\" experiment ablation --budget tiny --config ${CMAKE_SOURCE_DIR}/experiments/configs/default.yaml --scenes long_traj_mid --only no_cenet,proposed -o ${_out} -q --shard $s || exit 1; test ! -e ${_out}/table.md || exit 1; done && \"$<TARGET_FILE:gradnav>\" experiment ablation --budget tiny --config ${CMAKE_SOURCE_DIR}/experiments/configs/default.yaml --scenes long_traj_mid --only no_cenet,proposed -o ${_out} -q --collect && test -s ${_out}/table.md && test -s ${_out}/runs/long_traj_mid/proposed/eval/eval.md"
           WORKING_DIRECTORY ${GRADNAV_SMOKE_DIR})
  set_tests_properties("experiments: ablation --shard I/2 + --collect" PROPERTIES TIMEOUT 600
                       ENVIRONMENT GRADNAV_SCENE_DIR=${GRADNAV_SMOKE_DIR}/scenes)
endif()

# docs/own-scene.md end to end at a tiny budget (1 epoch, 8 envs, 100-step episodes, 2 eval drones), in every
# capture format (~30 s of CPU): a
# generated capture-like file -> scene import -> route -> validate -> plan -> render -> train -> eval.
if(TARGET gradnav)
  add_test(NAME "experiments: own-scene walkthrough (tiny)"
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/experiments/own_scene_walkthrough.sh $<TARGET_FILE:gradnav>
                   ${CMAKE_BINARY_DIR}/own_scene 1)
  set_tests_properties("experiments: own-scene walkthrough (tiny)" PROPERTIES TIMEOUT 600 ENVIRONMENT
    "GRADNAV_CONFIG=${CMAKE_SOURCE_DIR}/experiments/configs/default.yaml;GRADNAV_TRAIN_SET={env: {num_envs: 8, episode_length: 100}, validation: {interval: 0}};GRADNAV_EVAL_ARGS=--num-envs 2")
endif()
