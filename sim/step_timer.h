// Wall-clock accounting of the environment step by stage (the paper's simulation-time table: dynamics,
// rendering, collision check), plus the rest (rewards, observations, resets).
#pragma once

#include <chrono>
#include <cstdint>

namespace gradnav::sim {

struct StepTimings {
  double dynamics_s = 0.0;   // QuadDynamics::step (autograd recording included)
  double render_s = 0.0;     // splat rendering and depth pooling, resets' re-renders included
  double collision_s = 0.0;  // KD-tree queries: clearance/collision and the FOV obstacle distance
  double other_s = 0.0;      // rewards, terminations, observations, bookkeeping, resets
  std::int64_t steps = 0;    // env.step() calls (each advances every env)

  double total_s() const { return dynamics_s + render_s + collision_s + other_s; }
};

// Adds the time from construction to destruction (or stop()) to *slot.
class ScopedTimer {
 public:
  explicit ScopedTimer(double* slot) : slot_(slot), start_(std::chrono::steady_clock::now()) {}
  ~ScopedTimer() { stop(); }
  void stop() {
    if (!slot_) return;
    *slot_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    slot_ = nullptr;
  }
  ScopedTimer(const ScopedTimer&) = delete;
  ScopedTimer& operator=(const ScopedTimer&) = delete;

 private:
  double* slot_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace gradnav::sim
