#include "planning/path_search.h"

#include <chrono>
#include <cmath>
#include <sstream>

#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/base/terminationconditions/IterationTerminationCondition.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/planners/informedtrees/BITstar.h>
#include <ompl/geometric/planners/rrt/InformedRRTstar.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include "core/error.h"

namespace gradnav::planning {

namespace ob = ompl::base;
namespace og = ompl::geometric;

unsigned default_iterations(PlannerKind kind) { return kind == PlannerKind::kBITstar ? 20000u : 1500u; }

double polyline_length(const std::vector<Eigen::Vector3d>& path_W) {
  double L = 0.0;
  for (std::size_t i = 1; i < path_W.size(); ++i) L += (path_W[i] - path_W[i - 1]).norm();
  return L;
}

namespace {

std::string fmt_point(const Eigen::Vector3d& p) {
  std::ostringstream s;
  s.precision(3);
  s << std::fixed << "(" << p.x() << ", " << p.y() << ", " << p.z() << ")";
  return s.str();
}

std::string route_name(std::size_t m, std::size_t n) {
  if (m == 0) return "start";
  if (m + 1 == n) return "goal";
  return "waypoint " + std::to_string(m);
}

// Restores OMPL's log level on scope exit.
struct OmplLogLevel {
  ompl::msg::LogLevel saved = ompl::msg::getLogLevel();
  explicit OmplLogLevel(ompl::msg::LogLevel level) { ompl::msg::setLogLevel(level); }
  ~OmplLogLevel() { ompl::msg::setLogLevel(saved); }
};

}  // namespace

PathSearchResult search_path(const std::vector<Eigen::Vector3d>& route, const Eigen::AlignedBox3d& bounds,
                             const DistanceField& field, const PathSearchOptions& o) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  if (route.size() < 2) throw Error("path search: the route needs at least a start and a goal");
  if (o.seed == 0) throw Error("path search: seed must be > 0 (OMPL rejects 0)");
  if (!(o.check_resolution > 0.0)) throw Error("path search: check_resolution must be > 0");
  if (field.empty()) throw Error("path search: the distance field is empty");

  auto valid_point = [&](const Eigen::Vector3d& p) { return bounds.contains(p) && field.distance(p) >= o.clearance; };
  for (std::size_t m = 0; m < route.size(); ++m) {
    const Eigen::Vector3d& p = route[m];
    if (!bounds.contains(p))
      throw Error("path search: " + route_name(m, route.size()) + " " + fmt_point(p) + " lies outside the scene bounds " +
                  fmt_point(bounds.min()) + " - " + fmt_point(bounds.max()));
    const double d = field.distance(p);
    if (d < o.clearance) {
      std::ostringstream s;
      s.precision(3);
      s << "path search: " << route_name(m, route.size()) << " " << fmt_point(p) << " is too close to an obstacle: clearance "
        << d << " m < required " << o.clearance << " m";
      throw Error(s.str());
    }
  }
  auto valid_segment = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    const int n = std::max(1, int(std::ceil((b - a).norm() / o.check_resolution)));
    for (int i = 0; i <= n; ++i)
      if (!valid_point(a + (b - a) * (double(i) / n))) return false;
    return true;
  };

  // Quiet OMPL's informational chatter; re-seed its global seed generator (it logs an error when seeds were
  // already handed out, which is exactly the re-seeding we want, so silence it for that call).
  OmplLogLevel quiet(ompl::msg::LOG_WARN);
  {
    OmplLogLevel silent(ompl::msg::LOG_NONE);
    ompl::RNG::setSeed(o.seed);
  }

  PathSearchResult result;
  result.path_W.push_back(route.front());
  result.route_index.push_back(0);
  for (std::size_t m = 0; m + 1 < route.size(); ++m) {
    const Eigen::Vector3d& a = route[m];
    const Eigen::Vector3d& b = route[m + 1];
    std::vector<Eigen::Vector3d> leg;
    if (o.try_straight_first && valid_segment(a, b)) {
      leg = {a, b};
    } else {
      ++result.legs_planned;
      auto space = std::make_shared<ob::RealVectorStateSpace>(3);
      ob::RealVectorBounds rb(3);
      for (int i = 0; i < 3; ++i) {
        rb.setLow(i, bounds.min()[i]);
        rb.setHigh(i, bounds.max()[i]);
      }
      space->setBounds(rb);
      auto si = std::make_shared<ob::SpaceInformation>(space);
      si->setStateValidityChecker([&](const ob::State* s) {
        const double* x = s->as<ob::RealVectorStateSpace::StateType>()->values;
        return valid_point(Eigen::Vector3d(x[0], x[1], x[2]));
      });
      si->setStateValidityCheckingResolution(o.check_resolution / space->getMaximumExtent());
      si->setup();
      ob::ScopedState<ob::RealVectorStateSpace> start(space), goal(space);
      for (int i = 0; i < 3; ++i) {
        start[i] = a[i];
        goal[i] = b[i];
      }
      auto pdef = std::make_shared<ob::ProblemDefinition>(si);
      pdef->setStartAndGoalStates(start, goal, 1e-6);
      pdef->setOptimizationObjective(std::make_shared<ob::PathLengthOptimizationObjective>(si));
      ob::PlannerPtr planner;
      switch (o.planner) {
        case PlannerKind::kRRTstar: planner = std::make_shared<og::RRTstar>(si); break;
        case PlannerKind::kInformedRRTstar: planner = std::make_shared<og::InformedRRTstar>(si); break;
        case PlannerKind::kBITstar: planner = std::make_shared<og::BITstar>(si, "kBITstar"); break;
      }
      planner->setProblemDefinition(pdef);
      planner->setup();
      const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
      const double remaining = std::max(0.05, o.time_limit - elapsed);
      ob::IterationTerminationCondition iterations(o.iterations_per_leg ? o.iterations_per_leg : default_iterations(o.planner));
      const Clock::time_point deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                                            std::chrono::duration<double>(remaining));
      bool timed_out = false;
      const ob::PlannerTerminationCondition ptc([&] {
        if (iterations.eval()) return true;
        if (Clock::now() > deadline) return timed_out = true;
        return false;
      });
      planner->solve(ptc);
      result.hit_time_limit |= timed_out;
      if (!pdef->hasExactSolution()) {
        std::ostringstream s;
        s << "path search: no collision-free path from " << route_name(m, route.size()) << " " << fmt_point(a) << " to "
          << route_name(m + 1, route.size()) << " " << fmt_point(b) << " (planner " << planner_kind_name(o.planner) << ", "
          << iterations.getTimesCalled() << " iterations" << (timed_out ? ", time limit reached" : "")
          << ", required clearance " << o.clearance << " m); the target may be enclosed by obstacles";
        throw Error(s.str());
      }
      auto* path = pdef->getSolutionPath()->as<og::PathGeometric>();
      og::PathSimplifier simplifier(si);
      // Fixed step counts (not time) keep simplification deterministic.
      for (int pass = 0; pass < 3; ++pass) {
        simplifier.reduceVertices(*path, 200, 50);
        simplifier.shortcutPath(*path, 200, 50);
      }
      for (std::size_t i = 0; i < path->getStateCount(); ++i) {
        const double* x = path->getState(i)->as<ob::RealVectorStateSpace::StateType>()->values;
        leg.emplace_back(x[0], x[1], x[2]);
      }
      leg.front() = a;  // exact end points (the goal region tolerance is tiny anyway)
      leg.back() = b;
    }
    result.path_W.insert(result.path_W.end(), leg.begin() + 1, leg.end());
    result.route_index.push_back(result.path_W.size() - 1);
  }
  result.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return result;
}

}  // namespace gradnav::planning
