#include "planning/planner_kind.h"

#include "core/error.h"

namespace gradnav::planning {

PlannerKind parse_planner_kind(const std::string& name) {
  if (name == "rrtstar") return PlannerKind::kRRTstar;
  if (name == "informed") return PlannerKind::kInformedRRTstar;
  if (name == "bitstar") return PlannerKind::kBITstar;
  throw Error("unknown planner '" + name + "'; valid: rrtstar, informed, bitstar");
}

std::string planner_kind_name(PlannerKind kind) {
  switch (kind) {
    case PlannerKind::kRRTstar: return "rrtstar";
    case PlannerKind::kInformedRRTstar: return "informed";
    case PlannerKind::kBITstar: return "bitstar";
  }
  return "?";
}

}  // namespace gradnav::planning
