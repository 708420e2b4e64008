# gradnav_learn: GRaD-Nav networks (actor, critic, CENet, visual encoder), the SHAC trainer, the state-only hover
# task, training configuration. <torch/torch.h> costs ~22 s per translation unit, so the module keeps few .cpp
# files and precompiles the header once.
if(NOT TARGET gradnav_sim)
  message(WARNING "learn/ needs sim/: gradnav_learn is not built")
  return()
endif()
file(GLOB GRADNAV_LEARN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# The ONNX reader needs no LibTorch: its own library, so that neither the <torch/torch.h> precompiled header nor
# the ONNX target's definitions (ONNX_NAMESPACE, ONNX_ML) reach the other side.
list(REMOVE_ITEM GRADNAV_LEARN_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/onnx_io.cpp)
add_library(gradnav_onnx_io STATIC onnx_io.cpp)
target_link_libraries(gradnav_onnx_io PRIVATE gradnav_core onnx_proto)
add_library(gradnav_learn STATIC ${GRADNAV_LEARN_SOURCES})
target_link_libraries(gradnav_learn PUBLIC gradnav_core gradnav_sim torch gradnav_onnx_io PkgConfig::LIBZIP)
target_precompile_headers(gradnav_learn PRIVATE <torch/torch.h>)
