file(GLOB GRADNAV_RENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(gradnav_render STATIC ${GRADNAV_RENDER_SOURCES})
target_link_libraries(gradnav_render PUBLIC Eigen3::Eigen yaml-cpp OpenMP::OpenMP_CXX ${OpenCV_LIBS})
target_include_directories(gradnav_render PUBLIC ${OpenCV_INCLUDE_DIRS})
