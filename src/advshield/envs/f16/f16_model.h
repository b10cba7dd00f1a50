// The F-16 plant of AeroBench v1 (Stevens & Lewis 13-state rigid-body model with the Morelli
// polynomial aerodynamics, or the Stevens look-up tables), written from the equations of
// docs/envs.md and docs/f16.md Units: ft, s, rad (angles inside the Stevens
// tables in degrees), lbf; control u = [throttle (0..1), elevator, aileron, rudder (deg)].
#pragma once

namespace advshield::f16 {

/// Plant state indices (13 states) and the three controller integrators.
enum StateIndex : int {
  kVt = 0,
  kAlpha,
  kBeta,
  kPhi,
  kTheta,
  kPsi,
  kP,
  kQ,
  kR,
  kPn,
  kPe,
  kH,
  kPow,
  kIntNz,
  kIntPs,
  kIntNyR,
};
constexpr int kPlantStates = 13;
constexpr int kStates = 16;

/// Aerodynamic model of the plant.
enum class AeroModel { kMorelli, kStevens };

/// Air data: Mach number and dynamic pressure (lbf/ft^2) for true airspeed vt (ft/s) at
/// altitude h (ft); standard atmosphere below/above 35000 ft.
struct AirData {
  double mach = 0.0;
  double qbar = 0.0;
};
AirData Adc(double vt, double h);

/// Commanded engine power (percent) for throttle thr in [0, 1] (throttle gearing).
double Tgear(double thr);
/// Reciprocal time constant (1/s) of the engine for a power difference dp (percent).
double Rtau(double dp);
/// Rate of the engine power state (percent/s) at power `pow` with commanded power `cpow`.
double Pdot(double pow, double cpow);
/// Engine thrust (lbf) at power `pow` (percent), altitude (ft) and Mach (bilinear in the tables,
/// linear extrapolation beyond them).
double Thrust(double pow, double alt, double mach);

/// The nine damping derivatives at alpha (deg): CXq CYr CYp CZq Clr Clp Cmq Cnr Cnp.
void Dampp(double alpha_deg, double d[9]);

/// Body-axis force and moment coefficients.
struct AeroCoefficients {
  double cx = 0.0, cy = 0.0, cz = 0.0, cl = 0.0, cm = 0.0, cn = 0.0;
};

/// Morelli (1998) global polynomial model. Angles in rad, rates in rad/s, v in ft/s,
/// cbar and b in ft; xcg, xcgref as fractions of cbar. Includes its own rate terms.
AeroCoefficients Morelli(double alpha, double beta, double de, double da, double dr, double p, double q, double r,
                         double cbar, double b, double v, double xcg, double xcgref);

/// Stevens & Lewis table coefficients: CX, CY, CZ, CL+DLDA+DLDR, CM, CN+DNDA+DNDR at
/// alpha, beta, elevator, aileron, rudder (all deg). No rate terms.
AeroCoefficients Stevens(double alpha_deg, double beta_deg, double el_deg, double ail_deg, double rdr_deg);

/// Individual Stevens tables (deg in, coefficient out), exposed for tests.
double StevensCx(double alpha_deg, double el_deg);
double StevensCz(double alpha_deg, double beta_deg, double el_deg);
double StevensCm(double alpha_deg, double el_deg);
double StevensCl(double alpha_deg, double beta_deg);
double StevensCn(double alpha_deg, double beta_deg);

/// Outputs of the plant besides the state derivative.
struct PlantOutputs {
  double nz = 0.0;  ///< Normal load factor at the pilot station (g, 0 in level flight).
  double ny = 0.0;  ///< Side load factor at the pilot station (g).
};

/// State derivative xd (13) of the plant at state x (13) and control u (4, clipped by the
/// caller), with AeroBench's quirks: the damping table is added on top of Morelli's rate
/// terms, alpha/beta reach the coefficients via x * 57.29578 (deg) and back via pi/180.
PlantOutputs PlantDerivatives(const double* x, const double* u, AeroModel model, double* xd);

}  // namespace advshield::f16
