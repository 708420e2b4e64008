# gradnav_sim: the batched differentiable quadrotor and the visual navigation environment.
# LibTorch headers are heavy (~6 s per translation unit for <ATen/ATen.h>, ~22 s for <torch/torch.h>), so only the
# .cpp files that run tensor code include ATen, and public headers stop at <ATen/core/Tensor.h>.
if(NOT TARGET gradnav_planning)
  message(WARNING "sim/ needs planning/ (reference trajectories): gradnav_sim is not built")
  return()
endif()
find_package(Torch REQUIRED)
find_package(Threads REQUIRED)

file(GLOB GRADNAV_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(gradnav_sim STATIC ${GRADNAV_SIM_SOURCES})
target_link_libraries(gradnav_sim PUBLIC gradnav_core gradnav_render gradnav_planning torch Threads::Threads OpenMP::OpenMP_CXX)

# Imported targets are local to the directory that found them; tests/ and experiments/ link gradnav_sim, so
# the Torch targets (and what they pull in) must be visible there too.
get_property(_sim_imported DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_t IN LISTS _sim_imported)
  get_target_property(_global ${_t} IMPORTED_GLOBAL)
  if(NOT _global)
    set_target_properties(${_t} PROPERTIES IMPORTED_GLOBAL TRUE)
  endif()
endforeach()
