file(GLOB GRADNAV_RENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(gradnav_render STATIC ${GRADNAV_RENDER_SOURCES})
target_link_libraries(gradnav_render PUBLIC gradnav_core Eigen3::Eigen yaml-cpp OpenMP::OpenMP_CXX ${OpenCV_LIBS}
                      PRIVATE ZLIB::ZLIB PkgConfig::LIBZSTD)
target_include_directories(gradnav_render PUBLIC ${OpenCV_INCLUDE_DIRS})
# The compositing kernel is written for 16-lane vectors: let the compiler use 512-bit registers when it may.
if(GRADNAV_NATIVE)
  set_source_files_properties(rasterizer.cpp PROPERTIES COMPILE_OPTIONS "-mprefer-vector-width=512")
endif()
# 64-byte vector values cross no ABI boundary here (all inline); silence GCC's note about their ABI.
target_compile_options(gradnav_render PRIVATE -Wno-psabi)
# The named-scene catalogue (render/scenes/*.yaml) is read from this checkout at run time; $GRADNAV_SCENE_CATALOG
# overrides the folder for a binary run elsewhere (render/scene_catalog.h).
set_source_files_properties(scene_catalog.cpp PROPERTIES
  COMPILE_DEFINITIONS GRADNAV_SCENE_CATALOG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/scenes")
# GCC 12 reports false -Wmaybe-uninitialized inside Eigen's AVX-512 packet code (FromTwoVectors' SVD), as for
# experiments/exp_latent_pca.cpp.
set_source_files_properties(capture_import.cpp PROPERTIES COMPILE_OPTIONS -Wno-maybe-uninitialized)
