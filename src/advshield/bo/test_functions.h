// Standard global-optimisation test functions with known optima, for `advshield bench bo` and
// the BO tests. Definitions follow Surjanovic & Bingham's Virtual Library of Simulation
// Experiments (sfu.ca/~ssurjano); the shifted variants move the optimum away from the box centre.
#pragma once

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "advshield/core/types.h"

namespace advshield::bo {

/// A test function f: R^d -> R on a box, with its global minimum.
struct TestFunction {
  std::string name;
  int dim = 0;
  Vec low, high;                                     ///< Search box (size dim).
  double optimum = 0;                                ///< Global minimum value f*.
  Vec argmin;                                        ///< One global minimiser (size dim), inside the box.
  double (*f)(std::span<const double> x) = nullptr;  ///< The function (x of size dim).

  double operator()(std::span<const double> x) const { return f(x); }
};

/// Branin-Hoo on [-5, 10] x [0, 15]; f* = 0.397887 at (-pi, 12.275), (pi, 2.275), (9.42478, 2.475).
double Branin(std::span<const double> x);
/// Hartmann-6 on [0, 1]^6; f* = -3.32237 at (0.20169, 0.150011, 0.476874, 0.275332, 0.311652, 0.6573).
double Hartmann6(std::span<const double> x);
/// Rosenbrock sum_{i<d} 100 (x_{i+1} - x_i^2)^2 + (1 - x_i)^2 (any d >= 2); f* = 0 at (1, ..., 1).
double Rosenbrock(std::span<const double> x);
/// Ackley -20 exp(-0.2 sqrt(mean x^2)) - exp(mean cos(2 pi x)) + 20 + e (any d); f* = 0 at 0.
double Ackley(std::span<const double> x);
/// Rosenbrock in 10-d with its minimiser moved to kRosenbrock10Shift: Rosenbrock(x - shift + 1).
double Rosenbrock10Shifted(std::span<const double> x);
/// Ackley in 20-d with its minimiser moved to kAckley20Shift: Ackley(x - shift).
double Ackley20Shifted(std::span<const double> x);

/// The 4 dims of 40 that Rosenbrock4In40 reads.
inline constexpr int kRosenbrock4In40Active[4] = {3, 14, 25, 36};
/// Rosenbrock in 4-d of x[3], x[14], x[25], x[36] of a 40-d x (the other 36 dims do nothing);
/// f* = 0 where those four are 1.
double Rosenbrock4In40(std::span<const double> x);

/// Names accepted by MakeTestFunction.
std::vector<std::string> TestFunctionNames();
/// branin, hartmann6, rosenbrock10 and rosenbrock20 ([-5, 10]^d), ackley20 and ackley50
/// ([-32.768, 32.768]^d), rosenbrock10s (the 10-d box, minimiser kRosenbrock10Shift), ackley20s
/// (the 20-d box, minimiser kAckley20Shift), rosenbrock4in40 ([-5, 10]^40, 4 active dims).
/// Throws InputError naming `name` and the accepted names.
TestFunction MakeTestFunction(std::string_view name);

}  // namespace advshield::bo
