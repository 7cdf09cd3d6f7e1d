/* The IMU's increments over one interval on plain doubles: the same arithmetic in the same
 * order as uuv_mujoco.sensors.imu_increment.increment_python (built with -ffp-contract=off,
 * the two agree to the bit). Shared by uuv_mujoco.sensors._imu and mission._imu_step. */
#ifndef UUV_IMU_INCREMENT_H
#define UUV_IMU_INCREMENT_H

#include <math.h>

/* The record of one sample (RECORD_WIDTH = 19 doubles at w): t, delta_theta, delta_v, the
 * accelerometer and the gyro of sensordata sd at acc and gyro in FRD (NaN at an index < 0),
 * delta_r, rate. The caller checks the indices against sd's length. */
static inline void imu_record(double t, const double *out, const double *sd, Py_ssize_t acc,
                              Py_ssize_t gyro, double *w) {
  w[0] = t;
  for (int i = 0; i < 6; i++) w[1 + i] = out[i];
  for (int i = 0; i < 3; i++) { /* FLU -> FRD: y and z change sign */
    w[7 + i] = acc < 0 ? NAN : i == 0 ? sd[acc] : -sd[acc + i];
    w[10 + i] = gyro < 0 ? NAN : i == 0 ? sd[gyro] : -sd[gyro + i];
  }
  for (int i = 0; i < 6; i++) w[13 + i] = out[6 + i];
}

/* The increments of one interval: now[10] always, out[12] (delta_theta, delta_v, delta_r,
 * rate) when has_prev. */
static inline void imu_compute(const double *s, const double *pr, const double *l,
                               const double *e, int has_prev, int has_lever, double g_dt, double dt,
                               double *now, double *out) {
  double px = s[1], py = s[2], pz = s[3], phi = s[4], theta = s[5], psi = s[6];
  double u = s[7], v = s[8], ww = s[9], p = s[10], q = s[11], r = s[12];
  double cf = cos(0.5 * phi), sf = sin(0.5 * phi);
  double ct = cos(0.5 * theta), st = sin(0.5 * theta);
  double cp = cos(0.5 * psi), sp = sin(0.5 * psi);
  double ctcp = ct * cp, stsp = st * sp, ctsp = ct * sp, stcp = st * cp;
  double w = cf * ctcp + sf * stsp, x = sf * ctcp - cf * stsp;
  double y = cf * stcp + sf * ctsp, z = cf * ctsp - sf * stcp;
  if (has_lever) {
    double un = u + q * l[2] - r * l[1], vn = v + r * l[0] - p * l[2];
    double wn = ww + p * l[1] - q * l[0];
    u = un, v = vn, ww = wn;
  }
  now[0] = w, now[1] = x, now[2] = y, now[3] = z, now[4] = u, now[5] = v, now[6] = ww;
  now[7] = px, now[8] = py, now[9] = pz;
  if (!has_prev) return;

  double w0 = pr[0], x0 = pr[1], y0 = pr[2], z0 = pr[3], u0 = pr[4], v0 = pr[5], ww0 = pr[6];
  double px0 = pr[7], py0 = pr[8], pz0 = pr[9];
  double dw = w0 * w + x0 * x + y0 * y + z0 * z;
  double dx = w0 * x - w * x0 - (y0 * z - z0 * y);
  double dy = w0 * y - w * y0 - (z0 * x - x0 * z);
  double dz = w0 * z - w * z0 - (x0 * y - y0 * x);
  if (dw < 0.0) dw = -dw, dx = -dx, dy = -dy, dz = -dz;
  double n = sqrt(dx * dx + dy * dy + dz * dz);
  double k = n > 0.0 ? 2.0 * atan2(n, dw) / n : 2.0;
  double tx = 2.0 * (dy * ww - dz * v), ty = 2.0 * (dz * u - dx * ww);
  double tz = 2.0 * (dx * v - dy * u);
  double g2 = 2.0 * g_dt;
  double gx = g2 * (x0 * z0 - w0 * y0), gy = g2 * (y0 * z0 + w0 * x0);
  double gz = g2 * (0.5 - x0 * x0 - y0 * y0);
  double ddx = px - px0, ddy = py - py0, ddz = pz - pz0;
  double sx = 2.0 * (z0 * ddy - y0 * ddz), sy = 2.0 * (x0 * ddz - z0 * ddx);
  double sz = 2.0 * (y0 * ddx - x0 * ddy);
  double bx = ddx + w0 * sx - (y0 * sz - z0 * sy);
  double by = ddy + w0 * sy - (z0 * sx - x0 * sz);
  double bz = ddz + w0 * sz - (x0 * sy - y0 * sx);
  if (has_lever) {
    double tx2 = 2.0 * (dy * l[2] - dz * l[1]), ty2 = 2.0 * (dz * l[0] - dx * l[2]);
    double tz2 = 2.0 * (dx * l[1] - dy * l[0]);
    bx += dw * tx2 + (dy * tz2 - dz * ty2);
    by += dw * ty2 + (dz * tx2 - dx * tz2);
    bz += dw * tz2 + (dx * ty2 - dy * tx2);
  }
  double h = 0.5 * dt, c = 1.0 / dt;
  out[0] = k * dx + e[0];
  out[1] = k * dy + e[1];
  out[2] = k * dz + e[2];
  out[3] = u + dw * tx + (dy * tz - dz * ty) - u0 - gx + e[3];
  out[4] = v + dw * ty + (dz * tx - dx * tz) - v0 - gy + e[4];
  out[5] = ww + dw * tz + (dx * ty - dy * tx) - ww0 - gz + e[5];
  out[6] = bx - u0 * dt - h * gx + h * e[3];
  out[7] = by - v0 * dt - h * gy + h * e[4];
  out[8] = bz - ww0 * dt - h * gz + h * e[5];
  out[9] = p + c * e[0];
  out[10] = q + c * e[1];
  out[11] = r + c * e[2];
}

#endif
