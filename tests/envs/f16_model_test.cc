// Unit checks of the F-16 plant pieces against hand-computed values and the trim point.
#include "advshield/envs/f16/f16_model.h"

#include <gtest/gtest.h>

#include <cmath>

#include "advshield/envs/f16/f16_gcas.h"
#include "advshield/envs/f16/f16_tables.h"

namespace advshield::f16 {
namespace {

TEST(F16Model, AirDataAtSeaLevelAndInTheStratosphere) {
  const AirData a = Adc(500.0, 0.0);
  EXPECT_NEAR(a.qbar, 0.5 * 2.377e-3 * 500.0 * 500.0, 1e-12);  // 297.125 lbf/ft^2
  EXPECT_NEAR(a.mach, 500.0 / std::sqrt(1.4 * 1716.3 * 519.0), 1e-12);
  EXPECT_NEAR(a.mach, 0.44774, 1e-5);  // speed of sound 1116.7 ft/s
  // Above 35000 ft the temperature is constant (390 R) while the density keeps falling.
  const AirData b = Adc(800.0, 40000.0);
  const double tfac = 1.0 - 0.703e-5 * 40000.0;
  EXPECT_NEAR(b.mach, 800.0 / std::sqrt(1.4 * 1716.3 * 390.0), 1e-12);
  EXPECT_NEAR(b.qbar, 0.5 * 2.377e-3 * std::pow(tfac, 4.14) * 800.0 * 800.0, 1e-9);
}

TEST(F16Model, ThrottleGearingAndEngineLag) {
  EXPECT_NEAR(Tgear(0.5), 32.47, 1e-12);
  EXPECT_NEAR(Tgear(0.77), 64.94 * 0.77, 1e-12);  // 50.0038, the kink
  EXPECT_NEAR(Tgear(1.0), 100.0, 1e-12);
  EXPECT_DOUBLE_EQ(Rtau(10.0), 1.0);
  EXPECT_DOUBLE_EQ(Rtau(25.0), 1.0);
  EXPECT_NEAR(Rtau(30.0), 1.9 - 0.036 * 30.0, 1e-15);  // 0.82
  EXPECT_DOUBLE_EQ(Rtau(50.0), 0.1);
  // The four branches of pdot.
  EXPECT_NEAR(Pdot(60.0, 70.0), 5.0 * 10.0, 1e-12);           // both >= 50: tau 5 toward cpow
  EXPECT_NEAR(Pdot(40.0, 60.0), 1.0 * (60.0 - 40.0), 1e-12);  // afterburner request from below 50: toward 60
  EXPECT_NEAR(Pdot(10.0, 55.0), 0.1 * (60.0 - 10.0), 1e-12);  // dp = 50 -> rtau 0.1
  EXPECT_NEAR(Pdot(60.0, 30.0), 5.0 * (40.0 - 60.0), 1e-12);  // from above 50 toward 40
  EXPECT_NEAR(Pdot(10.0, 30.0), 1.0 * 20.0, 1e-12);
  EXPECT_NEAR(Pdot(9.0, Tgear(0.5)), Rtau(32.47 - 9.0) * (32.47 - 9.0), 1e-12);
}

TEST(F16Model, ThrustAtGridPointsAndBetween) {
  // pow 0 = idle, 50 = military, 100 = maximum; at table nodes the table value is returned.
  EXPECT_NEAR(Thrust(0.0, 0.0, 0.0), 1060.0, 1e-9);
  EXPECT_NEAR(Thrust(50.0, 10000.0, 0.4), 9312.0, 1e-9);
  EXPECT_NEAR(Thrust(100.0, 20000.0, 0.6), 13760.0, 1e-9);
  EXPECT_NEAR(Thrust(50.0, 50000.0, 1.0), 2310.0, 1e-9);
  EXPECT_NEAR(Thrust(0.0, 40000.0, 0.8), 600.0, 1e-9);
  // Bilinear between nodes: the mean of the four corners of the MIL cell.
  EXPECT_NEAR(Thrust(50.0, 5000.0, 0.1), (12680.0 + 12680.0 + 9150.0 + 9150.0) / 4.0, 1e-9);
  // Power interpolation: halfway between idle and MIL, and between MIL and MAX.
  EXPECT_NEAR(Thrust(25.0, 0.0, 0.0), 1060.0 + (12680.0 - 1060.0) * 0.5, 1e-9);
  EXPECT_NEAR(Thrust(75.0, 0.0, 0.2), 12680.0 + (21420.0 - 12680.0) * 0.5, 1e-9);
  // Below ground the altitude is taken as 0.01 ft; above Mach 1 the last cell extrapolates.
  EXPECT_NEAR(Thrust(50.0, -100.0, 0.0), Thrust(50.0, 0.01, 0.0), 1e-12);
  EXPECT_NEAR(Thrust(50.0, 0.0, 1.2), 11680.0 + (11680.0 - 12390.0), 1e-9);
}

TEST(F16Model, DampingTableRowsAndInterpolation) {
  double d[9];
  Dampp(-10.0, d);
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(d[i], kDamping[0][i], 1e-15) << i;
  Dampp(45.0, d);
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(d[i], kDamping[11][i], 1e-12) << i;
  Dampp(2.5, d);  // halfway between 0 and 5 deg
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(d[i], 0.5 * (kDamping[2][i] + kDamping[3][i]), 1e-12) << i;
  Dampp(-12.0, d);  // linear extrapolation below -10 deg
  EXPECT_NEAR(d[3], kDamping[0][3] + 0.4 * (kDamping[0][3] - kDamping[1][3]), 1e-12);
}

TEST(F16Model, MorelliCoefficientsAtAPoint) {
  // At zero angles, surfaces and rates only the constant terms remain.
  const AeroCoefficients z = Morelli(0, 0, 0, 0, 0, 0, 0, 0, 11.32, 30.0, 500.0, 0.35, 0.35);
  EXPECT_DOUBLE_EQ(z.cx, kMorelli.a[0]);
  EXPECT_DOUBLE_EQ(z.cz, kMorelli.f[0]);
  EXPECT_DOUBLE_EQ(z.cm, kMorelli.m[0]);
  EXPECT_DOUBLE_EQ(z.cy, 0.0);
  EXPECT_DOUBLE_EQ(z.cl, 0.0);
  EXPECT_DOUBLE_EQ(z.cn, 0.0);
  // Every term active; reference values from an independent transcription of the
  // polynomials of docs/envs.md and docs/f16.md (Python, double precision).
  const AeroCoefficients c = Morelli(0.2, 0.05, -0.1, 0.08, -0.06, 0.3, -0.2, 0.1, 11.32, 30.0, 500.0, 0.3, 0.35);
  EXPECT_NEAR(c.cx, 0.040656054720896, 1e-14);
  EXPECT_NEAR(c.cy, -0.057871885588, 1e-14);
  EXPECT_NEAR(c.cz, -0.7430871863609599, 1e-14);
  EXPECT_NEAR(c.cl, -0.0245733137546, 1e-14);
  EXPECT_NEAR(c.cm, 0.026510808608192007, 1e-14);
  EXPECT_NEAR(c.cn, 0.014514828760760266, 1e-14);
}

TEST(F16Model, StevensTablesAtNodesAndSymmetry) {
  EXPECT_NEAR(StevensCx(0.0, 0.0), kCx[2][2], 1e-15);
  EXPECT_NEAR(StevensCx(10.0, -24.0), kCx[4][0], 1e-15);
  EXPECT_NEAR(StevensCm(45.0, 24.0), kCm[11][4], 1e-12);
  EXPECT_NEAR(StevensCm(2.5, 6.0), 0.25 * (kCm[2][2] + kCm[3][2] + kCm[2][3] + kCm[3][3]), 1e-12);
  EXPECT_NEAR(StevensCz(5.0, 0.0, 0.0), kCz[3], 1e-15);
  EXPECT_NEAR(StevensCz(5.0, 10.0, 25.0), kCz[3] * (1.0 - (10.0 / 57.3) * (10.0 / 57.3)) - 0.19, 1e-12);
  EXPECT_NEAR(StevensCl(20.0, 10.0), kCl[6][2], 1e-15);
  EXPECT_NEAR(StevensCl(20.0, -10.0), -kCl[6][2], 1e-15);  // odd in beta
  EXPECT_DOUBLE_EQ(StevensCl(20.0, 0.0), 0.0);
  EXPECT_NEAR(StevensCn(0.0, 2.5), 0.5 * kCn[2][1], 1e-12);
}

TEST(F16Model, TrimPointIsAnEquilibriumOfTheStevensModel) {
  // The LQR trim (VT 502 ft/s, h 1000 ft, wings level, gamma 0) was computed on the Stevens
  // model: the longitudinal derivatives vanish there (up to the trim optimiser's accuracy).
  double x[kPlantStates], xd[kPlantStates];
  for (int i = 0; i < kPlantStates; ++i) x[i] = kXequil[i];
  PlantDerivatives(x, kUequil, AeroModel::kStevens, xd);
  EXPECT_NEAR(xd[kVt], 0.0, 1e-6);     // ft/s^2
  EXPECT_NEAR(xd[kAlpha], 0.0, 1e-8);  // rad/s
  EXPECT_NEAR(xd[kQ], 0.0, 1e-8);      // rad/s^2
  EXPECT_NEAR(xd[kTheta], 0.0, 1e-15);
  EXPECT_NEAR(xd[kH], 0.0, 1e-9);    // ft/s (gamma = theta - alpha = 0)
  EXPECT_NEAR(xd[kPow], 0.0, 1e-6);  // tgear(throttle) = pow
  for (int i : {kBeta, kPhi, kPsi, kP, kR}) EXPECT_NEAR(xd[i], 0.0, 1e-12) << i;
  EXPECT_NEAR(xd[kPn], 502.0, 1e-9);
  // The Morelli model is not trimmed there (different aerodynamics): alpha and q move.
  PlantDerivatives(x, kUequil, AeroModel::kMorelli, xd);
  EXPECT_GT(std::abs(xd[kQ]) + std::abs(xd[kAlpha]), 1e-4);
}

TEST(F16Model, AutopilotRoundsHalfToEven) {
  // Python 3 round(): phi/pi = 0.5 rounds to 0 and 1.5 to 2 (std::round would give 1 and 2).
  double x[kStates] = {};
  x[kVt] = 502.0;
  x[kPhi] = 0.5 * AutopilotPi(false);
  EXPECT_NEAR(GcasReferences(GcasMode::kRoll, x, AutopilotPi(false)).ps, -4.0 * x[kPhi], 1e-12);
  x[kPhi] = 1.5 * AutopilotPi(false);
  EXPECT_NEAR(GcasReferences(GcasMode::kRoll, x, AutopilotPi(false)).ps, -4.0 * (x[kPhi] - 2.0 * AutopilotPi(false)),
              1e-12);
  // Throttle command: -0.25 (VT - 502) in every mode.
  x[kVt] = 540.0;
  EXPECT_DOUBLE_EQ(GcasReferences(GcasMode::kStart, x, AutopilotPi(false)).throttle, -9.5);
  EXPECT_DOUBLE_EQ(GcasReferences(GcasMode::kPull, x, AutopilotPi(false)).nz, 5.0);
}

TEST(F16Model, ModeTransitions) {
  const double pi = AutopilotPi(false);
  double x[kStates] = {};
  EXPECT_EQ(GcasNextMode(GcasMode::kStart, 1.99, x, pi), GcasMode::kStart);
  EXPECT_EQ(GcasNextMode(GcasMode::kStart, 2.0, x, pi), GcasMode::kRoll);
  x[kPhi] = 4.0 * pi / 180.0;
  x[kP] = 0.5 * pi / 180.0;
  EXPECT_EQ(GcasNextMode(GcasMode::kRoll, 3.0, x, pi), GcasMode::kPull);
  x[kP] = 1.5 * pi / 180.0;
  EXPECT_EQ(GcasNextMode(GcasMode::kRoll, 3.0, x, pi), GcasMode::kRoll);
  x[kPhi] = pi - 0.01;  // inverted but level: also counts
  x[kP] = 0.0;
  EXPECT_EQ(GcasNextMode(GcasMode::kRoll, 3.0, x, pi), GcasMode::kPull);
  x[kTheta] = 0.1;
  x[kAlpha] = 0.05;
  EXPECT_EQ(GcasNextMode(GcasMode::kPull, 5.0, x, pi), GcasMode::kDone);
  x[kAlpha] = 0.15;
  EXPECT_EQ(GcasNextMode(GcasMode::kPull, 5.0, x, pi), GcasMode::kPull);
}

}  // namespace
}  // namespace advshield::f16
