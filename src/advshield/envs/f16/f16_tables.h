// Numeric tables of the F-16 GCAS model as C++ data (defined in the generated
// f16_tables.cc; provenance in its header). Layouts follow docs/envs.md and docs/f16.md:
// thrust T[i_alt][j_mach] (altitude 0..50000 ft step 10000, Mach 0..1 step 0.2, lbf);
// alpha-indexed tables T[k][...] with alpha = -10:5:45 deg (12 rows).
#pragma once

namespace advshield::f16 {

/// Engine thrust at idle, military and maximum power (lbf), [altitude][Mach].
extern const double kThrustIdle[6][6];
extern const double kThrustMil[6][6];
extern const double kThrustMax[6][6];

/// Damping derivatives [alpha][i], i = CXq CYr CYp CZq Clr Clp Cmq Cnr Cnp (per rad-normalised rate).
extern const double kDamping[12][9];

/// Morelli (1998) polynomial coefficients a0..s5 (110 numbers), grouped by letter.
struct MorelliCoefficients {
  double a[7], b[5], c[3], d[4], e[4], f[6], g[5], h[8], i[4], j[5], k[7], l[7], m[8], n[6], o[7], p[5], q[3], r[10],
      s[6];
};
/// The coefficients of AeroBench v1 Morellif16.py.
extern const MorelliCoefficients kMorelli;

/// Stevens & Lewis tables [alpha][second axis]: CX, CM over elevator -24:12:24 deg;
/// CL, CN over |beta| 0:5:30 deg; DLDA, DLDR, DNDA, DNDR over beta -30:10:30 deg.
extern const double kCx[12][5];
extern const double kCm[12][5];
extern const double kCl[12][7];
extern const double kCn[12][7];
extern const double kDlda[12][7];
extern const double kDldr[12][7];
extern const double kDnda[12][7];
extern const double kDndr[12][7];
/// CZ over alpha (1-D).
extern const double kCz[12];

/// Trim state (13 plant states; VT ft/s, angles rad, h ft, pow percent) of the LQR design.
extern const double kXequil[13];
/// Trim control: throttle (0..1), elevator, aileron, rudder (deg).
extern const double kUequil[4];
/// LQR gain (3 x 8): rows elevator, aileron, rudder (deg); columns x_ctrl.
extern const double kKlqr[3][8];

}  // namespace advshield::f16
