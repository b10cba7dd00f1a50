#include "advshield/envs/f16/f16_model.h"

#include <cmath>

#include "advshield/envs/f16/f16_tables.h"

namespace advshield::f16 {

namespace {

constexpr double kPi = 3.141592653589793;

// Truncation toward zero (Fortran INT / Python int()). Non-finite or huge inputs (a diverging
// state) map to a large or zero index that the callers clamp into their tables.
inline int Fix(double v) {
  if (std::abs(v) < 1e9) return static_cast<int>(v);
  return v > 0.0 ? 1000000000 : (v < 0.0 ? -1000000000 : 0);
}
inline double Sign(double v) { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0); }

// The alpha axis of every Stevens table (grid -10:5:45 deg): 0-based rows k, l and weight |da|.
struct AlphaIndex {
  int k, l;
  double w;
};
inline AlphaIndex AlphaAxis(double alpha_deg) {
  const double s = 0.2 * alpha_deg;
  int k = Fix(s);
  if (k <= -2) k = -1;
  if (k >= 9) k = 8;
  const double da = s - k;
  const int l = k + Fix(1.1 * Sign(da));
  return {k + 2, l + 2, std::abs(da)};
}

// Bilinear table lookup along alpha (rows) and a second axis (0-based columns m, n, weight w2).
template <int N>
inline double Bilinear(const double (&t)[12][N], const AlphaIndex& a, int m, int n, double w2) {
  const double v = t[a.k][m] + a.w * (t[a.l][m] - t[a.k][m]);
  const double w = t[a.k][n] + a.w * (t[a.l][n] - t[a.k][n]);
  return v + (w - v) * w2;
}

// Elevator axis (grid -24:12:24 deg) of CX and CM.
inline double ElevatorTable(const double (&t)[12][5], double alpha_deg, double el_deg) {
  const AlphaIndex a = AlphaAxis(alpha_deg);
  const double s = el_deg / 12.0;
  int m = Fix(s);
  if (m <= -2) m = -1;
  if (m >= 2) m = 1;
  const double de = s - m;
  const int n = m + Fix(1.1 * Sign(de));
  return Bilinear(t, a, m + 2, n + 2, std::abs(de));
}

// |beta| axis (grid 0:5:30 deg) of CL and CN, odd in beta.
inline double AbsBetaTable(const double (&t)[12][7], double alpha_deg, double beta_deg) {
  const AlphaIndex a = AlphaAxis(alpha_deg);
  const double s = 0.2 * std::abs(beta_deg);
  int m = Fix(s);
  if (m == 0) m = 1;
  if (m >= 6) m = 5;
  const double db = s - m;
  const int n = m + Fix(1.1 * Sign(db));
  return Bilinear(t, a, m, n, std::abs(db)) * Sign(beta_deg);
}

// Signed beta axis (grid -30:10:30 deg) of the control-derivative tables.
inline double BetaTable(const double (&t)[12][7], double alpha_deg, double beta_deg) {
  const AlphaIndex a = AlphaAxis(alpha_deg);
  const double s = 0.1 * beta_deg;
  int m = Fix(s);
  if (m <= -3) m = -2;
  if (m >= 3) m = 2;
  const double db = s - m;
  const int n = m + Fix(1.1 * Sign(db));
  return Bilinear(t, a, m + 3, n + 3, std::abs(db));
}

// One of the 6x6 thrust tables at (altitude row i, weight dh; Mach column m, weight dm).
inline double ThrustTable(const double (&t)[6][6], int i, double dh, int m, double dm) {
  const double cdh = 1.0 - dh;
  const double s = t[i][m] * cdh + t[i + 1][m] * dh;
  const double u = t[i][m + 1] * cdh + t[i + 1][m + 1] * dh;
  return s + (u - s) * dm;
}

}  // namespace

AirData Adc(double vt, double h) {
  const double r0 = 2.377e-3;
  const double tfac = 1.0 - 0.703e-5 * h;
  const double temp = h >= 35000.0 ? 390.0 : 519.0 * tfac;
  const double rho = r0 * std::pow(tfac, 4.14);
  AirData a;
  a.mach = vt / std::sqrt(1.4 * 1716.3 * temp);
  a.qbar = 0.5 * rho * vt * vt;
  return a;
}

double Tgear(double thr) { return thr <= 0.77 ? 64.94 * thr : 217.38 * thr - 117.38; }

double Rtau(double dp) {
  if (dp <= 25.0) return 1.0;
  if (dp >= 50.0) return 0.1;
  return 1.9 - 0.036 * dp;
}

double Pdot(double pow, double cpow) {
  double p2, tau;
  if (cpow >= 50.0) {
    if (pow >= 50.0) {
      tau = 5.0;
      p2 = cpow;
    } else {
      p2 = 60.0;
      tau = Rtau(p2 - pow);
    }
  } else {
    if (pow >= 50.0) {
      tau = 5.0;
      p2 = 40.0;
    } else {
      p2 = cpow;
      tau = Rtau(p2 - pow);
    }
  }
  return tau * (p2 - pow);
}

double Thrust(double pow, double alt, double mach) {
  if (alt < 0.0) alt = 0.01;
  const double hh = 1.0e-4 * alt;
  int i = Fix(hh);
  if (i >= 5) i = 4;
  const double dh = hh - i;
  const double rm = 5.0 * mach;
  int m = Fix(rm);
  if (m >= 5) m = 4;
  if (m <= 0) m = 0;
  const double dm = rm - m;
  const double tmil = ThrustTable(kThrustMil, i, dh, m, dm);
  if (pow < 50.0) {
    const double tidl = ThrustTable(kThrustIdle, i, dh, m, dm);
    return tidl + (tmil - tidl) * pow * 0.02;
  }
  const double tmax = ThrustTable(kThrustMax, i, dh, m, dm);
  return tmil + (tmax - tmil) * (pow - 50.0) * 0.02;
}

void Dampp(double alpha_deg, double d[9]) {
  const AlphaIndex a = AlphaAxis(alpha_deg);
  for (int i = 0; i < 9; ++i) d[i] = kDamping[a.k][i] + a.w * (kDamping[a.l][i] - kDamping[a.k][i]);
}

AeroCoefficients Morelli(double alpha, double beta, double de, double da, double dr, double p, double q, double r,
                         double cbar, double b, double v, double xcg, double xcgref) {
  const MorelliCoefficients& c = kMorelli;
  const double phat = p * b / (2.0 * v);
  const double qhat = q * cbar / (2.0 * v);
  const double rhat = r * b / (2.0 * v);
  const double a1 = alpha, a2 = alpha * alpha, a3 = a2 * alpha, a4 = a3 * alpha, a5 = a4 * alpha;
  const double b2 = beta * beta, b3 = b2 * beta;

  const double cx0 =
      c.a[0] + c.a[1] * a1 + c.a[2] * de * de + c.a[3] * de + c.a[4] * a1 * de + c.a[5] * a2 + c.a[6] * a3;
  const double cxq = c.b[0] + c.b[1] * a1 + c.b[2] * a2 + c.b[3] * a3 + c.b[4] * a4;
  const double cy0 = c.c[0] * beta + c.c[1] * da + c.c[2] * dr;
  const double cyp = c.d[0] + c.d[1] * a1 + c.d[2] * a2 + c.d[3] * a3;
  const double cyr = c.e[0] + c.e[1] * a1 + c.e[2] * a2 + c.e[3] * a3;
  const double cz0 = (c.f[0] + c.f[1] * a1 + c.f[2] * a2 + c.f[3] * a3 + c.f[4] * a4) * (1.0 - b2) + c.f[5] * de;
  const double czq = c.g[0] + c.g[1] * a1 + c.g[2] * a2 + c.g[3] * a3 + c.g[4] * a4;
  const double cl0 = c.h[0] * beta + c.h[1] * a1 * beta + c.h[2] * a2 * beta + c.h[3] * b2 + c.h[4] * a1 * b2 +
                     c.h[5] * a3 * beta + c.h[6] * a4 * beta + c.h[7] * a2 * b2;
  const double clp = c.i[0] + c.i[1] * a1 + c.i[2] * a2 + c.i[3] * a3;
  const double clr = c.j[0] + c.j[1] * a1 + c.j[2] * a2 + c.j[3] * a3 + c.j[4] * a4;
  const double clda =
      c.k[0] + c.k[1] * a1 + c.k[2] * beta + c.k[3] * a2 + c.k[4] * a1 * beta + c.k[5] * a2 * beta + c.k[6] * a3;
  const double cldr =
      c.l[0] + c.l[1] * a1 + c.l[2] * beta + c.l[3] * a1 * beta + c.l[4] * a2 * beta + c.l[5] * a3 * beta + c.l[6] * b2;
  const double cm0 = c.m[0] + c.m[1] * a1 + c.m[2] * de + c.m[3] * a1 * de + c.m[4] * de * de + c.m[5] * a2 * de +
                     c.m[6] * de * de * de + c.m[7] * a1 * de * de;
  const double cmq = c.n[0] + c.n[1] * a1 + c.n[2] * a2 + c.n[3] * a3 + c.n[4] * a4 + c.n[5] * a5;
  const double cn0 = c.o[0] * beta + c.o[1] * a1 * beta + c.o[2] * b2 + c.o[3] * a1 * b2 + c.o[4] * a2 * beta +
                     c.o[5] * a2 * b2 + c.o[6] * a3 * beta;
  const double cnp = c.p[0] + c.p[1] * a1 + c.p[2] * a2 + c.p[3] * a3 + c.p[4] * a4;
  const double cnr = c.q[0] + c.q[1] * a1 + c.q[2] * a2;
  const double cnda = c.r[0] + c.r[1] * a1 + c.r[2] * beta + c.r[3] * a1 * beta + c.r[4] * a2 * beta +
                      c.r[5] * a3 * beta + c.r[6] * a2 + c.r[7] * a3 + c.r[8] * b3 + c.r[9] * a1 * b3;
  const double cndr = c.s[0] + c.s[1] * a1 + c.s[2] * beta + c.s[3] * a1 * beta + c.s[4] * a2 * beta + c.s[5] * a2;

  AeroCoefficients out;
  out.cx = cx0 + cxq * qhat;
  out.cy = cy0 + cyp * phat + cyr * rhat;
  out.cz = cz0 + czq * qhat;
  out.cl = cl0 + clp * phat + clr * rhat + clda * da + cldr * dr;
  out.cm = cm0 + cmq * qhat + out.cz * (xcgref - xcg);
  out.cn = cn0 + cnp * phat + cnr * rhat + cnda * da + cndr * dr - out.cy * (xcgref - xcg) * (cbar / b);
  return out;
}

double StevensCx(double alpha_deg, double el_deg) { return ElevatorTable(kCx, alpha_deg, el_deg); }
double StevensCm(double alpha_deg, double el_deg) { return ElevatorTable(kCm, alpha_deg, el_deg); }
double StevensCl(double alpha_deg, double beta_deg) { return AbsBetaTable(kCl, alpha_deg, beta_deg); }
double StevensCn(double alpha_deg, double beta_deg) { return AbsBetaTable(kCn, alpha_deg, beta_deg); }

double StevensCz(double alpha_deg, double beta_deg, double el_deg) {
  const AlphaIndex a = AlphaAxis(alpha_deg);
  const double cz = kCz[a.k] + a.w * (kCz[a.l] - kCz[a.k]);
  const double bn = beta_deg / 57.3;
  return cz * (1.0 - bn * bn) - 0.19 * (el_deg / 25.0);
}

AeroCoefficients Stevens(double alpha_deg, double beta_deg, double el_deg, double ail_deg, double rdr_deg) {
  const double dail = ail_deg / 20.0;
  const double drdr = rdr_deg / 30.0;
  AeroCoefficients c;
  c.cx = StevensCx(alpha_deg, el_deg);
  c.cy = -0.02 * beta_deg + 0.021 * dail + 0.086 * drdr;
  c.cz = StevensCz(alpha_deg, beta_deg, el_deg);
  c.cl = StevensCl(alpha_deg, beta_deg) + BetaTable(kDlda, alpha_deg, beta_deg) * dail +
         BetaTable(kDldr, alpha_deg, beta_deg) * drdr;
  c.cm = StevensCm(alpha_deg, el_deg);
  c.cn = StevensCn(alpha_deg, beta_deg) + BetaTable(kDnda, alpha_deg, beta_deg) * dail +
         BetaTable(kDndr, alpha_deg, beta_deg) * drdr;
  return c;
}

PlantOutputs PlantDerivatives(const double* x, const double* u, AeroModel model, double* xd) {
  // Constants of Stevens & Lewis Appendix A as used by AeroBench v1.
  constexpr double s = 300.0, b = 30.0, cbar = 11.32, rm = 1.57e-3, xcgr = 0.35, xcg = 0.35, he = 160.0;
  constexpr double c1 = -0.770, c2 = 0.02755, c3 = 1.055e-4, c4 = 1.642e-6, c5 = 0.9604, c6 = 1.759e-2, c7 = 1.792e-5,
                   c8 = -0.7336, c9 = 1.587e-5;
  constexpr double rtod = 57.29578, g = 32.17;

  const double thtlc = u[0], el = u[1], ail = u[2], rdr = u[3];
  const double vt = x[kVt];
  const double alpha = x[kAlpha] * rtod;  // deg
  const double beta = x[kBeta] * rtod;    // deg
  const double phi = x[kPhi], theta = x[kTheta], psi = x[kPsi];
  const double p = x[kP], q = x[kQ], r = x[kR];
  const double alt = x[kH], power = x[kPow];

  const AirData ad = Adc(vt, alt);
  const double cpow = Tgear(thtlc);
  xd[kPow] = Pdot(power, cpow);
  const double thrust = Thrust(power, alt, ad.mach);

  AeroCoefficients c;
  if (model == AeroModel::kStevens) {
    c = Stevens(alpha, beta, el, ail, rdr);
  } else {
    c = Morelli(alpha * kPi / 180.0, beta * kPi / 180.0, el * kPi / 180.0, ail * kPi / 180.0, rdr * kPi / 180.0, p, q,
                r, cbar, b, vt, xcg, xcgr);
  }

  // Damping derivatives, added for both models (Morelli already has rate terms: the
  // double counting of AeroBench is kept on purpose).
  const double tvt = 0.5 / vt;
  const double b2v = b * tvt;
  const double cq = cbar * q * tvt;
  double d[9];
  Dampp(alpha, d);
  const double cxt = c.cx + cq * d[0];
  const double cyt = c.cy + b2v * (d[1] * r + d[2] * p);
  const double czt = c.cz + cq * d[3];
  const double clt = c.cl + b2v * (d[4] * r + d[5] * p);
  const double cmt = c.cm + cq * d[6] + czt * (xcgr - xcg);
  const double cnt = c.cn + b2v * (d[7] * r + d[8] * p) - cyt * (xcgr - xcg) * cbar / b;

  const double cbta = std::cos(x[kBeta]);
  const double uu = vt * std::cos(x[kAlpha]) * cbta;
  const double v = vt * std::sin(x[kBeta]);
  const double w = vt * std::sin(x[kAlpha]) * cbta;
  const double sth = std::sin(theta), cth = std::cos(theta);
  const double sph = std::sin(phi), cph = std::cos(phi);
  const double spsi = std::sin(psi), cpsi = std::cos(psi);
  const double qs = ad.qbar * s;
  const double qsb = qs * b;
  const double rmqs = rm * qs;
  const double gcth = g * cth;
  const double qsph = q * sph;
  double ay = rmqs * cyt;
  double az = rmqs * czt;

  // Forces.
  const double udot = r * v - q * w - g * sth + rm * (qs * cxt + thrust);
  const double vdot = p * w - r * uu + gcth * sph + ay;
  const double wdot = q * uu - p * v + gcth * cph + az;
  const double dum = uu * uu + w * w;
  xd[kVt] = (uu * udot + v * vdot + w * wdot) / vt;
  xd[kAlpha] = (uu * wdot - w * udot) / dum;
  xd[kBeta] = (vt * vdot - v * xd[kVt]) * cbta / dum;

  // Kinematics.
  xd[kPhi] = p + (sth / cth) * (qsph + r * cph);
  xd[kTheta] = q * cph - r * sph;
  xd[kPsi] = (qsph + r * cph) / cth;

  // Moments.
  xd[kP] = (c2 * p + c1 * r + c4 * he) * q + qsb * (c3 * clt + c4 * cnt);
  xd[kQ] = (c5 * p - c7 * he) * r + c6 * (r * r - p * p) + qs * cbar * c7 * cmt;
  xd[kR] = (c8 * p - c2 * r + c9 * he) * q + qsb * (c4 * clt + c9 * cnt);

  // Navigation.
  const double t1 = sph * cpsi, t2 = cph * sth, t3 = sph * spsi;
  const double s1 = cth * cpsi, s2 = cth * spsi, s3 = t1 * sth - cph * spsi, s4 = t3 * sth + cph * cpsi;
  const double s5 = sph * cth, s6 = t2 * cpsi + t3, s7 = t2 * spsi - t1, s8 = cph * cth;
  xd[kPn] = uu * s1 + v * s3 + w * s6;
  xd[kPe] = uu * s2 + v * s4 + w * s7;
  xd[kH] = uu * sth - v * s5 - w * s8;

  // Accelerations at the pilot station, 15 ft ahead of the c.g.
  constexpr double xa = 15.0;
  az = az - xa * xd[kQ];
  ay = ay + xa * xd[kR];
  PlantOutputs out;
  out.nz = -az / g - 1.0;
  out.ny = ay / g;
  return out;
}

}  // namespace advshield::f16
