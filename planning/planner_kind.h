// The OMPL planners the path search offers, by the names configs use. Free of OMPL, so that config readers
// (sim/nav_env_config.h reference.plan.planner) and their fuzz targets need no planner library.
#pragma once

#include <string>

namespace gradnav::planning {

enum class PlannerKind { kRRTstar, kInformedRRTstar, kBITstar };
// "rrtstar" | "informed" | "bitstar"; throws gradnav::Error listing the valid names otherwise.
PlannerKind parse_planner_kind(const std::string& name);
std::string planner_kind_name(PlannerKind kind);

}  // namespace gradnav::planning
