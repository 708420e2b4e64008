# gradnav_core: what every module shares and none of them is about: the error type, strict YAML reading, atomic
# file writes and the project's conventions (frames, quaternion order, dt, gravity). No LibTorch, no OpenCV.
file(GLOB GRADNAV_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(gradnav_core STATIC ${GRADNAV_CORE_SOURCES})
target_link_libraries(gradnav_core PUBLIC Eigen3::Eigen yaml-cpp)
