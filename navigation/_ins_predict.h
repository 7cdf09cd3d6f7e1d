/* The strapdown mechanisation of one IMU sample on plain doubles: the same arithmetic in the
 * same order as navigation.ins_mechanisation.predict_python (built with -ffp-contract=off, the
 * two agree to the bit). Shared by navigation._ins and uuv_mujoco.mission._imu_step. */
#ifndef UUV_INS_PREDICT_H
#define UUV_INS_PREDICT_H

#include <math.h>

/* Below this angle^2 the Rodrigues coefficients use their series (as navigation.mat9). */
#define SMALL_ANGLE2 1e-4

static inline void exp9(double x, double y, double z, double *e) {
  double a2 = x * x + y * y + z * z, A, B;
  if (a2 < SMALL_ANGLE2) {
    A = 1.0 - a2 / 6.0 + a2 * a2 / 120.0;
    B = 0.5 - a2 / 24.0 + a2 * a2 / 720.0;
  } else {
    double a = sqrt(a2);
    A = sin(a) / a;
    double s = sin(0.5 * a);
    B = 2.0 * s * s / a2;
  }
  double bxy = B * x * y, bxz = B * x * z, byz = B * y * z;
  e[0] = 1.0 - B * (y * y + z * z);
  e[1] = bxy - A * z;
  e[2] = bxz + A * y;
  e[3] = bxy + A * z;
  e[4] = 1.0 - B * (x * x + z * z);
  e[5] = byz - A * x;
  e[6] = bxz - A * y;
  e[7] = byz + A * x;
  e[8] = 1.0 - B * (x * x + y * y);
}

static inline void mul9(const double *r, const double *e, double *out) {
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      out[3 * i + j] = r[3 * i] * e[j] + r[3 * i + 1] * e[3 + j] + r[3 * i + 2] * e[6 + j];
}

/* One sample: p' (pn), v' (w), R' (Rn), the corrected delta_theta (dth), the nav-frame
 * increment a = R (delta_v - ba dt), R'^T v' (body) and the ZYX Euler angles of R'. dr is
 * NULL for the trapezoid. */
static inline void ins_predict(const double *p, const double *v, const double *R,
                               const double *bg, const double *ba, const double *th,
                               const double *dv, const double *dr, double dt, double gdt,
                               double *pn, double *w, double *Rn, double *dth, double *a,
                               double *body, double *euler) {
  double x = th[0] - bg[0] * dt, y = th[1] - bg[1] * dt, z = th[2] - bg[2] * dt;
  double ux = dv[0] - ba[0] * dt, uy = dv[1] - ba[1] * dt, uz = dv[2] - ba[2] * dt;
  a[0] = R[0] * ux + R[1] * uy + R[2] * uz;
  a[1] = R[3] * ux + R[4] * uy + R[5] * uz;
  a[2] = R[6] * ux + R[7] * uy + R[8] * uz;
  w[0] = v[0] + a[0], w[1] = v[1] + a[1], w[2] = v[2] + a[2] + gdt;
  double h = 0.5 * dt;
  if (dr == NULL) {
    for (int i = 0; i < 3; i++) pn[i] = p[i] + h * (v[i] + w[i]);
  } else {
    double hh = h * dt;
    double qx = dr[0] - ba[0] * hh, qy = dr[1] - ba[1] * hh, qz = dr[2] - ba[2] * hh;
    pn[0] = p[0] + v[0] * dt + R[0] * qx + R[1] * qy + R[2] * qz;
    pn[1] = p[1] + v[1] * dt + R[3] * qx + R[4] * qy + R[5] * qz;
    pn[2] = p[2] + v[2] * dt + R[6] * qx + R[7] * qy + R[8] * qz + h * gdt;
  }
  double e[9];
  dth[0] = x, dth[1] = y, dth[2] = z;
  exp9(x, y, z, e);
  mul9(R, e, Rn);
  body[0] = Rn[0] * w[0] + Rn[3] * w[1] + Rn[6] * w[2];
  body[1] = Rn[1] * w[0] + Rn[4] * w[1] + Rn[7] * w[2];
  body[2] = Rn[2] * w[0] + Rn[5] * w[1] + Rn[8] * w[2];
  euler[0] = atan2(Rn[7], Rn[8]);
  euler[1] = -asin(fmax(-1.0, fmin(1.0, Rn[6])));
  euler[2] = atan2(Rn[3], Rn[0]);
}

#endif
