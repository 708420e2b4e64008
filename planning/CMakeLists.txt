# gradnav_planning: splat geometry (obstacles, FCL world, distance field), OMPL path search, Ceres trajectory
# optimization, validation and figures. No LibTorch here (DESIGN §1).
find_package(Ceres REQUIRED)
find_package(fcl REQUIRED)
find_package(octomap REQUIRED)
find_package(ompl REQUIRED)

file(GLOB GRADNAV_PLANNING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(gradnav_planning STATIC ${GRADNAV_PLANNING_SOURCES})
target_include_directories(gradnav_planning SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS} ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(gradnav_planning
  PUBLIC gradnav_core gradnav_render
  PRIVATE Ceres::ceres fcl ${OMPL_LIBRARIES} ${OCTOMAP_LIBRARIES})
