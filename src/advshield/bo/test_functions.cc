#include "advshield/bo/test_functions.h"

#include <cmath>
#include <numbers>

#include "advshield/core/error.h"

namespace advshield::bo {
namespace {

using std::numbers::pi;

// Minimiser of rosenbrock10s: every coordinate 2.5 to 7 away from the centre 2.5 of [-5, 10], signs
// mixed, so neither the box centre nor the unshifted (1, ..., 1) is near it.
constexpr double kRosenbrock10Shift[10] = {7.5, -2.5, 8.0, -3.5, 6.0, -4.0, 9.0, -1.5, 5.5, -3.0};
// Minimiser of ackley20s: coordinates of magnitude 8 to 26 with mixed signs in [-32.768, 32.768]^20
// (the unshifted minimiser 0 is the box centre).
constexpr double kAckley20Shift[20] = {12.5, -18.0, 22.0, -9.5,  15.0, -25.0, 8.0,  -14.5, 19.5, -11.0,
                                       26.0, -16.5, 10.5, -21.0, 13.5, -8.5,  24.0, -12.0, 17.0, -20.5};

double Rosenbrock10ShiftedImpl(std::span<const double> x) {
  double z[10];
  for (int i = 0; i < 10; ++i) z[i] = x[i] - kRosenbrock10Shift[i] + 1.0;
  return Rosenbrock(std::span<const double>(z, 10));
}

}  // namespace

double Branin(std::span<const double> x) {
  const double b = 5.1 / (4.0 * pi * pi), c = 5.0 / pi, t = 1.0 / (8.0 * pi);
  const double q = x[1] - b * x[0] * x[0] + c * x[0] - 6.0;
  return q * q + 10.0 * (1.0 - t) * std::cos(x[0]) + 10.0;
}

double Hartmann6(std::span<const double> x) {
  static constexpr double alpha[4] = {1.0, 1.2, 3.0, 3.2};
  static constexpr double a[4][6] = {
      {10, 3, 17, 3.5, 1.7, 8}, {0.05, 10, 17, 0.1, 8, 14}, {3, 3.5, 1.7, 10, 17, 8}, {17, 8, 0.05, 10, 0.1, 14}};
  static constexpr double p[4][6] = {{0.1312, 0.1696, 0.5569, 0.0124, 0.8283, 0.5886},
                                     {0.2329, 0.4135, 0.8307, 0.3736, 0.1004, 0.9991},
                                     {0.2348, 0.1451, 0.3522, 0.2883, 0.3047, 0.6650},
                                     {0.4047, 0.8828, 0.8732, 0.5743, 0.1091, 0.0381}};
  double s = 0.0;
  for (int i = 0; i < 4; ++i) {
    double e = 0.0;
    for (int j = 0; j < 6; ++j) e += a[i][j] * (x[j] - p[i][j]) * (x[j] - p[i][j]);
    s += alpha[i] * std::exp(-e);
  }
  return -s;
}

double Rosenbrock(std::span<const double> x) {
  double s = 0.0;
  for (size_t i = 0; i + 1 < x.size(); ++i) {
    s += 100.0 * (x[i + 1] - x[i] * x[i]) * (x[i + 1] - x[i] * x[i]) + (1.0 - x[i]) * (1.0 - x[i]);
  }
  return s;
}

double Ackley(std::span<const double> x) {
  const double n = static_cast<double>(x.size());
  double sq = 0.0, cs = 0.0;
  for (double v : x) {
    sq += v * v;
    cs += std::cos(2.0 * pi * v);
  }
  return -20.0 * std::exp(-0.2 * std::sqrt(sq / n)) - std::exp(cs / n) + 20.0 + std::numbers::e;
}

double Rosenbrock10Shifted(std::span<const double> x) { return Rosenbrock10ShiftedImpl(x); }

double Ackley20Shifted(std::span<const double> x) {
  double z[20];
  for (int i = 0; i < 20; ++i) z[i] = x[i] - kAckley20Shift[i];
  return Ackley(std::span<const double>(z, 20));
}

double Rosenbrock4In40(std::span<const double> x) {
  const double z[4] = {x[kRosenbrock4In40Active[0]], x[kRosenbrock4In40Active[1]], x[kRosenbrock4In40Active[2]],
                       x[kRosenbrock4In40Active[3]]};
  return Rosenbrock(std::span<const double>(z, 4));
}

std::vector<std::string> TestFunctionNames() {
  return {"branin",   "hartmann6",     "rosenbrock10", "rosenbrock20",   "ackley20",
          "ackley50", "rosenbrock10s", "ackley20s",    "rosenbrock4in40"};
}

TestFunction MakeTestFunction(std::string_view name) {
  TestFunction t;
  t.name = std::string(name);
  if (name == "branin") {
    t.dim = 2;
    t.low = Vec{{-5.0, 0.0}};
    t.high = Vec{{10.0, 15.0}};
    t.optimum = 0.39788735772973816;
    t.argmin = Vec{{pi, 2.275}};
    t.f = Branin;
  } else if (name == "hartmann6") {
    t.dim = 6;
    t.low = Vec::Zero(6);
    t.high = Vec::Ones(6);
    t.optimum = -3.3223680114155147;
    t.argmin = Vec{{0.20168951, 0.15001069, 0.47687398, 0.27533243, 0.31165162, 0.65730053}};
    t.f = Hartmann6;
  } else if (name == "rosenbrock20" || name == "rosenbrock4in40") {
    t.dim = name == "rosenbrock20" ? 20 : 40;
    t.low = Vec::Constant(t.dim, -5.0);
    t.high = Vec::Constant(t.dim, 10.0);
    t.optimum = 0.0;
    t.argmin = Vec::Ones(t.dim);
    t.f = name == "rosenbrock20" ? Rosenbrock : Rosenbrock4In40;
  } else if (name == "ackley50") {
    t.dim = 50;
    t.low = Vec::Constant(50, -32.768);
    t.high = Vec::Constant(50, 32.768);
    t.optimum = 0.0;
    t.argmin = Vec::Zero(50);
    t.f = Ackley;
  } else if (name == "rosenbrock10" || name == "rosenbrock10s") {
    t.dim = 10;
    t.low = Vec::Constant(10, -5.0);
    t.high = Vec::Constant(10, 10.0);
    t.optimum = 0.0;
    if (name == "rosenbrock10") {
      t.argmin = Vec::Ones(10);
      t.f = Rosenbrock;
    } else {
      t.argmin = Eigen::Map<const Vec>(kRosenbrock10Shift, 10);
      t.f = Rosenbrock10Shifted;
    }
  } else if (name == "ackley20" || name == "ackley20s") {
    t.dim = 20;
    t.low = Vec::Constant(20, -32.768);
    t.high = Vec::Constant(20, 32.768);
    t.optimum = 0.0;
    if (name == "ackley20") {
      t.argmin = Vec::Zero(20);
      t.f = Ackley;
    } else {
      t.argmin = Eigen::Map<const Vec>(kAckley20Shift, 20);
      t.f = Ackley20Shifted;
    }
  } else {
    std::string names;
    for (const auto& n : TestFunctionNames()) names += (names.empty() ? "" : ", ") + n;
    ThrowInput("function '{}' is not known; use one of {}", name, names);
  }
  return t;
}

}  // namespace advshield::bo
