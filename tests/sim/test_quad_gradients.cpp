// Autograd Jacobians of one policy step, d s_{t+1} / d s_t and d s_{t+1} / d a_t, against central finite
// differences in double precision at random states (paper eq. 1: the simulator is differentiable w.r.t. state and
// action), and through a multi-step rollout.
#include "tests/sim/torch_catch.h"

#include <random>


#include "sim/quad_dynamics.h"
#include "tests/sim/quad_test_util.h"

using namespace gradnav::sim;

namespace {

using gradnav::test::quiet_config;
using gradnav::test::randomized_params;

// Random packed input states [n, kStateInputDim]: moving, spinning, tilted, mid-command.
at::Tensor random_states(int64_t n, uint64_t seed) {
  at::manual_seed(seed);
  const auto d = at::kDouble;
  const at::Tensor p = at::rand({n, 3}, d) * 4.0 - 2.0;
  const at::Tensor v = at::rand({n, 3}, d) * 6.0 - 3.0;
  at::Tensor q = at::randn({n, 4}, d);
  q = q / q.norm(2, {1}, true);
  const at::Tensor w = at::rand({n, 3}, d) * 2.0 - 1.0;
  const at::Tensor alpha = at::rand({n, 3}, d) * 4.0 - 2.0;
  const at::Tensor cmd_rate = at::rand({n, 3}, d) - 0.5;
  const at::Tensor cmd_thrust = at::rand({n, 1}, d) * 0.6 + 0.2;
  return at::cat({p, v, q, w, alpha, cmd_rate, cmd_thrust}, 1);
}

struct Jacobians {
  at::Tensor d_state;   // [n, kStateDim, kStateInputDim]
  at::Tensor d_action;  // [n, kStateDim, 4]
};

// f(x, a) = pack_state(step(unpack_state(x), a)); envs are independent, so one backward pass per output row
// gives that row of every env's Jacobian.
Jacobians autograd_jacobians(QuadDynamics& dyn, const QuadParams& params, const at::Tensor& x0, const at::Tensor& a0,
                             int steps) {
  const at::Tensor x = x0.clone().requires_grad_(true);
  const at::Tensor a = a0.clone().requires_grad_(true);
  QuadState s = unpack_state(x);
  for (int t = 0; t < steps; ++t) s = dyn.step(s, params, t == 0 ? a : a0);
  const at::Tensor y = pack_state(s);
  std::vector<at::Tensor> rows_x, rows_a;
  for (int64_t k = 0; k < kStateDim; ++k) {
    const auto g = torch::autograd::grad({y.select(1, k).sum()}, {x, a}, {}, /*retain_graph=*/true,
                                         /*create_graph=*/false, /*allow_unused=*/true);
    rows_x.push_back(g[0].defined() ? g[0] : at::zeros_like(x));
    rows_a.push_back(g[1].defined() ? g[1] : at::zeros_like(a));
  }
  return {at::stack(rows_x, 1), at::stack(rows_a, 1)};
}

Jacobians finite_difference_jacobians(QuadDynamics& dyn, const QuadParams& params, const at::Tensor& x0,
                                      const at::Tensor& a0, int steps, double h) {
  auto f = [&](const at::Tensor& x, const at::Tensor& a) {
    QuadState s = unpack_state(x);
    for (int t = 0; t < steps; ++t) s = dyn.step(s, params, t == 0 ? a : a0);
    return pack_state(s);
  };
  std::vector<at::Tensor> cols_x, cols_a;
  for (int64_t j = 0; j < kStateInputDim; ++j) {
    at::Tensor xp = x0.clone(), xm = x0.clone();
    xp.select(1, j).add_(h);
    xm.select(1, j).sub_(h);
    cols_x.push_back((f(xp, a0) - f(xm, a0)) / (2.0 * h));
  }
  for (int64_t j = 0; j < 4; ++j) {
    at::Tensor ap = a0.clone(), am = a0.clone();
    ap.select(1, j).add_(h);
    am.select(1, j).sub_(h);
    cols_a.push_back((f(x0, ap) - f(x0, am)) / (2.0 * h));
  }
  return {at::stack(cols_x, 2), at::stack(cols_a, 2)};
}

double max_relative_error(const at::Tensor& ad, const at::Tensor& fd) {
  return ((ad - fd).abs() / (fd.abs() + 1.0)).max().item<double>();
}

// Autograd against finite differences (h = 1e-6) for `n` randomized drones (parameters of `param_seed`) from random
// states of `state_seed` and actions inside (-1, 1), away from the clamp, over `steps` steps: both Jacobians agree
// within `tol` (relative). Returns the autograd ones for further checks.
Jacobians checked_jacobians(int64_t n, uint64_t param_seed, uint64_t state_seed, int steps, double tol) {
  QuadDynamics dyn(quiet_config());
  const QuadParams params = randomized_params(dyn, n, param_seed, at::kDouble);
  const at::Tensor x0 = random_states(n, state_seed);
  const at::Tensor a0 = at::rand({n, 4}, at::kDouble) * 1.6 - 0.8;
  const Jacobians ad = autograd_jacobians(dyn, params, x0, a0, steps);
  const Jacobians fd = finite_difference_jacobians(dyn, params, x0, a0, steps, 1e-6);
  CHECK(max_relative_error(ad.d_state, fd.d_state) < tol);
  CHECK(max_relative_error(ad.d_action, fd.d_action) < tol);
  return ad;
}

}  // namespace

TEST_CASE("one-step Jacobians match central finite differences in double precision", "[sim][gradients]") {
  const Jacobians ad = checked_jacobians(6, 21, 5, 1, 1e-7);
  // The Jacobians are not trivially zero: position depends on velocity and thrust, thrust on the action.
  const at::Tensor dz_dvz = ad.d_state.select(1, 2).select(1, 5);  // ~ dt, slightly less with drag
  CHECK(dz_dvz.min().item<double>() > 0.045);
  CHECK(dz_dvz.max().item<double>() < 0.0501);
  CHECK(ad.d_action.select(1, 19).select(1, 3).abs().min().item<double>() > 0.1);  // d cmd_thrust / d a_T
  CHECK(ad.d_action.select(1, 5).select(1, 3).abs().min().item<double>() > 1e-3);  // d v_z / d a_T
}

TEST_CASE("Jacobians through an 8-step rollout match finite differences", "[sim][gradients]") {
  const Jacobians ad = checked_jacobians(3, 4, 8, 8, 1e-6);
  // The first action's pitch rate moves x later on.
  CHECK(ad.d_action.select(1, 0).abs().max().item<double>() > 1e-3);
}

TEST_CASE("gradients flow in float32 and are finite at rest", "[sim][gradients]") {
  QuadDynamics dyn(quiet_config());
  const QuadParams params = make_params(dyn.config(), DomainRandomizationConfig{}, 2, nullptr, at::kFloat);
  const at::Tensor a = at::zeros({2, 4}).requires_grad_(true);
  QuadState s = hover_state(params, at::zeros({2, 3}), at::tensor({1.0f, 0.0f, 0.0f, 0.0f}).repeat({2, 1}));
  for (int t = 0; t < 32; ++t) s = dyn.step(s, params, a);
  (s.p_W.sum() + s.v_W.sum()).backward();
  REQUIRE(a.grad().defined());
  CHECK(at::isfinite(a.grad()).all().item<bool>());
  CHECK(a.grad().select(1, 3).abs().min().item<float>() > 0.0f);
}
