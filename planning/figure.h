// The plan figure (PNG, OpenCV drawing): a top view (x-y) and a side view (x-z) of the obstacle points, the
// OMPL path (thin black), the optimized trajectory coloured by speed (with a colour bar), the route points
// (start green, waypoints red, gate centre orange, goal blue). Obstacle points are sliced to the flight's
// height band (top view) and lateral band (side view), so floor, ceiling and side walls do not hide the path.
#pragma once

#include <string>

#include "planning/planner.h"

namespace gradnav::planning {

// Throws gradnav::Error naming the path when the image cannot be written.
void write_plan_figure(const std::string& png_path, const PlanningScene& scene, const PlanResult& plan,
                       double v_max);

}  // namespace gradnav::planning
