# gradnav_learn: GRaD-Nav networks (actor, critic, CENet, visual encoder), the SHAC trainer, the state-only hover
# task, training configuration. <torch/torch.h> costs ~22 s per translation unit, so the module keeps few .cpp
# files and precompiles the header once.
if(NOT TARGET gradnav_sim)
  message(WARNING "learn/ needs sim/: gradnav_learn is not built")
  return()
endif()
file(GLOB GRADNAV_LEARN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(gradnav_learn STATIC ${GRADNAV_LEARN_SOURCES})
find_package(ZLIB REQUIRED)  # archive_check.cpp: CRC-32 and inflate of checkpoint records
target_link_libraries(gradnav_learn PUBLIC gradnav_core gradnav_sim torch ZLIB::ZLIB)
target_precompile_headers(gradnav_learn PRIVATE <torch/torch.h>)
