/* One control period of N vehicles' autopilot, compiled: LOS/ILOS/ALOS guidance (waypoint
 * switching and the laws' switch rule included), the yaw and pitch controllers (triangle or
 * gaussian FLC, or saturated PD, per vehicle) and the surge loop, from the (N, 13) states to
 * the (N, 3) controls. The same arithmetic in the same order as the numpy batch
 * (control.los_batch, control.fuzzy_batch, control.pd_batch, control.surge_batch), built with
 * -ffp-contract=off, so the two agree to the bit; atan, atan2, exp, pow, cos, sin, asin, fmod
 * are libm's, as numpy's are on this machine (control.batch_math). Every array is laid out by
 * control.autopilot_compiled; no state of its own. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <float.h>
#include <math.h>
#include <stdint.h>

/* Rows of the parameter arrays, in control.autopilot_compiled's order. */
enum { AX, AY, AZ, BX, BY, BZ, DX, DY, DZ, L2, PI_H, PI_V, CH, SH, CV, SV, L2_SAFE, N_TABLE };
enum { R2, DH, DV, LAW_DH, LAW_DV, GH, GV, HMAX, VMAX, SINB, SINA,
       UD, KP, KI, TMIN, TMAX, XU, XUU, N_PARAMS };
enum { LAST, KIND, POINT, SOP, GOP, ONSW, N_FLAGS };
enum { H, V, INTEGRAL, N_FSTATE };
enum { INDEX, DONE, N_ISTATE };
enum { PSI_D, THETA_D, CTE, YE, ZE, BETA, ALPHA, N_OUT };
enum { A_KIND, GE, GDE, WRAP, LIM, MIN, EC, DC = EC + 5, EINV = DC + 5, DINV = EINV + 4,
       KT = DINV + 4, GKE = KT + 25, GKD, KPD, KDD, N_ATT };

#include "_py_math.h"

typedef struct {
  Py_ssize_t n, stride;
  const double *table, *par, *pitch, *yaw, *los_dt, *st;
  const int64_t *flag;
  double *fs, *out, *ctrl;
  int64_t *is;
} Arrays;

#define AT(a, row, k) ((a)[(Py_ssize_t)(row) * n + (k)])

/* The scalar law's switch (control.los_laws._Law.switch) from segment i to i + 1. */
static void carry_law(const Arrays *A, Py_ssize_t k, Py_ssize_t col) {
  Py_ssize_t n = A->n, ns = n * A->stride;
  const double *t = A->table;
  int64_t mode = AT(A->flag, ONSW, k), kind = AT(A->flag, KIND, k);
  if (mode == 1) return;
  if (mode == 2) {
    AT(A->fs, H, k) = 0.0;
    AT(A->fs, V, k) = 0.0;
    return;
  }
  double h = AT(A->fs, H, k), v = AT(A->fs, V, k), c_h, c_v;
  double gh = AT(A->par, GH, k), gv = AT(A->par, GV, k);
  double dh = AT(A->par, LAW_DH, k), dv = AT(A->par, LAW_DV, k);
  if (kind == 1) {
    double eh = gh * h, ev = gv * v;
    c_h = eh / sqrt(eh * eh + dh * dh);
    c_v = ev / sqrt(ev * ev + dv * dv);
  } else {
    c_h = sin(h);
    c_v = sin(v);
  }
  double och = t[CH * ns + col], osh = t[SH * ns + col], ocv = t[CV * ns + col];
  double osv = t[SV * ns + col];
  double nch = t[CH * ns + col + 1], nsh = t[SH * ns + col + 1], ncv = t[CV * ns + col + 1];
  double nsv = t[SV * ns + col + 1];
  double hh = osh * nsh + och * nch;
  double vh = osv * (osh * nch - och * nsh);
  double hv = nsv * (och * nsh - osh * nch);
  double vv = osv * nsv * hh + ocv * ncv;
  double nh = py_clamp(c_h * hh + c_v * vh, AT(A->par, SINB, k));
  double nv = py_clamp(c_h * hv + c_v * vv, AT(A->par, SINA, k));
  if (kind == 1) {
    AT(A->fs, H, k) = dh * nh / sqrt(1.0 - nh * nh) / gh;
    AT(A->fs, V, k) = dv * nv / sqrt(1.0 - nv * nv) / gv;
  } else {
    AT(A->fs, H, k) = asin(nh);
    AT(A->fs, V, k) = asin(nv);
  }
}

/* Vehicle k's guidance (LOSBatch._switch, _command, _law_step); psi_d and theta_d in out. */
static void guide(const Arrays *A, Py_ssize_t k, double px, double py, double pz) {
  Py_ssize_t n = A->n, ns = n * A->stride;
  const double *t = A->table;
  int64_t *index = &AT(A->is, INDEX, k), last = AT(A->flag, LAST, k);
  int64_t kind = AT(A->flag, KIND, k);
  Py_ssize_t base = k * A->stride, col = base + *index;
  double tx = t[BX * ns + col] - px, ty = t[BY * ns + col] - py, tz = t[BZ * ns + col] - pz;
  int done = AT(A->is, DONE, k) != 0;
  if (!done) {
    double r2 = AT(A->par, R2, k);
    int sop = AT(A->flag, SOP, k) != 0, gop = AT(A->flag, GOP, k) != 0;
    for (;;) {
      int reached = tx * tx + ty * ty + tz * tz <= r2;
      int at_last = *index == last;
      int passing = sop && (!at_last || gop) && (t[L2 * ns + col] > 0.0);
      double along = tx * t[DX * ns + col] + ty * t[DY * ns + col] + tz * t[DZ * ns + col];
      reached |= passing && (along < 0.0);
      if (!reached) break;
      if (at_last) {
        done = 1;
        AT(A->is, DONE, k) = 1;
        break;
      }
      if (kind) carry_law(A, k, col);
      *index += 1;
      col = base + *index;
      tx = t[BX * ns + col] - px;
      ty = t[BY * ns + col] - py;
      tz = t[BZ * ns + col] - pz;
    }
  }
  double dx = t[DX * ns + col], dy = t[DY * ns + col], dz = t[DZ * ns + col];
  double rx = px - t[AX * ns + col], ry = py - t[AY * ns + col], rz = pz - t[AZ * ns + col];
  double u = (rx * dx + ry * dy + rz * dz) / t[L2_SAFE * ns + col];
  u = np_min(np_max(u, 0.0), 1.0);
  double qx = rx - u * dx, qy = ry - u * dy, qz = rz - u * dz;
  double cte = sqrt(qx * qx + qy * qy + qz * qz);
  double ch = t[CH * ns + col], sh = t[SH * ns + col];
  double ye = ry * ch - rx * sh;
  double ze = (rx * ch + ry * sh) * t[SV * ns + col] + rz * t[CV * ns + col];
  int overshot = (*index == last) && (tx * dx + ty * dy + tz * dz < 0.0);
  int aim = (AT(A->flag, POINT, k) != 0) || overshot;
  double bearing = atan2(ty, tx), pi_h = t[PI_H * ns + col];
  int vertical = isnan(pi_h), along_path = !done && !aim;
  /* The law (LOSBatch._law_step): steering angles and diagnostics, then the states' step. */
  double dh = AT(A->par, DH, k), dv = AT(A->par, DV, k);
  double *hp = &AT(A->fs, H, k), *vp = &AT(A->fs, V, k), h = *hp, v = *vp;
  double gh = AT(A->par, GH, k), gv = AT(A->par, GV, k), a_h, a_v, beta, alpha;
  if (kind == 1) {
    double eh = ye + gh * h, ev = ze + gv * v;
    a_h = atan(eh / dh);
    a_v = atan(ev / dv);
    beta = atan(gh * h / dh);
    alpha = atan(gv * v / dv);
    if (along_path) {
      double step = A->los_dt[k];
      double hn = np_clip(h + step * dh * ye / (eh * eh + dh * dh), -AT(A->par, HMAX, k),
                          AT(A->par, HMAX, k));
      double vn = np_clip(v + step * dv * ze / (ev * ev + dv * dv), -AT(A->par, VMAX, k),
                          AT(A->par, VMAX, k));
      if (!vertical) *hp = hn;
      *vp = vn;
    }
  } else if (kind == 2) {
    a_h = h + atan(ye / dh);
    a_v = v + atan(ze / dv);
    beta = h;
    alpha = v;
    if (along_path) {
      double step = A->los_dt[k];
      double hn = np_clip(h + step * (gh * dh / sqrt(dh * dh + ye * ye) * ye),
                          -AT(A->par, HMAX, k), AT(A->par, HMAX, k));
      double vn = np_clip(v + step * (gv * dv / sqrt(dv * dv + ze * ze) * ze),
                          -AT(A->par, VMAX, k), AT(A->par, VMAX, k));
      if (!vertical) *hp = hn;
      *vp = vn;
    }
  } else {
    a_h = atan(ye / dh);
    a_v = atan(ze / dv);
    beta = 0.0;
    alpha = 0.0;
  }
  double psi_d = vertical ? bearing : pi_h - a_h;
  double theta_d = np_min(np_max(t[PI_V * ns + col] + a_v, -HALF_PI), HALF_PI);
  if (aim) {
    psi_d = bearing;
    theta_d = atan2(-tz, py_hypot(tx, ty));
  }
  if (psi_d >= PI_) psi_d -= TWO_PI;
  if (psi_d < -PI_) psi_d += TWO_PI;
  if (done) {
    psi_d = vertical ? 0.0 : pi_h;
    theta_d = 0.0;
  }
  if (!(done || along_path)) beta = alpha = 0.0;
  double *o = A->out;
  AT(o, PSI_D, k) = psi_d;
  AT(o, THETA_D, k) = theta_d;
  AT(o, CTE, k) = cte;
  AT(o, YE, k) = ye;
  AT(o, ZE, k) = ze;
  AT(o, BETA, k) = beta;
  AT(o, ALPHA, k) = alpha;
}

/* Triangle membership pair (FuzzyController.__call__'s branches): set index and weight. */
static inline int locate(double x, const double *c, const double *inv, double *a) {
  if (x < c[2]) {
    if (x < c[1]) {
      *a = x <= c[0] ? 0.0 : (x - c[0]) * inv[0];
      return 0;
    }
    *a = (x - c[1]) * inv[1];
    return 1;
  }
  if (x < c[3]) {
    *a = (x - c[2]) * inv[2];
    return 2;
  }
  *a = x >= c[4] ? 1.0 : (x - c[3]) * inv[3];
  return 3;
}

static inline double tmin(double p, double q) { return p < q ? p : q; }

/* One attitude axis of vehicle k: column k of an (N_ATT, N) table. */
static double attitude(const double *c, Py_ssize_t n, Py_ssize_t k, double e, double de) {
  double p[N_ATT];
  for (int r = 0; r < N_ATT; r++) p[r] = c[(Py_ssize_t)r * n + k];
  if (p[WRAP] != 0.0) e = wrap(e);
  double lim = p[LIM];
  if (p[A_KIND] == 2.0) return np_clip(p[KPD] * e + p[KDD] * de, -lim, lim);
  double x = p[GE] * e, y = p[GDE] * de;
  int use_min = p[MIN] != 0.0;
  if (p[A_KIND] == 1.0) { /* gaussian: all 25 rules */
    double me[5], md[5], num = 0.0, den = 0.0;
    for (int i = 0; i < 5; i++) {
      me[i] = exp(p[GKE] * pow(x - p[EC + i], TWO));
      md[i] = exp(p[GKD] * pow(y - p[DC + i], TWO));
    }
    if (x <= p[EC]) me[0] = 1.0;
    if (x >= p[EC + 4]) me[4] = 1.0;
    if (y <= p[DC]) md[0] = 1.0;
    if (y >= p[DC + 4]) md[4] = 1.0;
    for (int i = 0; i < 5; i++)
      for (int j = 0; j < 5; j++) {
        double w = use_min ? tmin(me[i], md[j]) : me[i] * md[j];
        num = num + w * p[KT + 5 * i + j];
        den = den + w;
      }
    double out = num / den, low = out < lim ? out : lim;
    return low > -lim ? low : -lim;
  }
  double a, b;
  int i = locate(x, p + EC, p + EINV, &a), j = locate(y, p + DC, p + DINV, &b);
  double a0 = 1.0 - a, b0 = 1.0 - b, w00, w01, w10, w11;
  if (use_min) {
    w00 = tmin(a0, b0);
    w01 = tmin(a0, b);
    w10 = tmin(a, b0);
    w11 = tmin(a, b);
  } else {
    w00 = a0 * b0;
    w01 = a0 * b;
    w10 = a * b0;
    w11 = a * b;
  }
  const double *r0 = p + KT + 5 * i, *r1 = r0 + 5;
  double out = (w00 * r0[j] + w01 * r0[j + 1] + w10 * r1[j] + w11 * r1[j + 1]) /
               (w00 + w01 + w10 + w11);
  return np_clip(out, -lim, lim);
}

/* One surge loop (SurgeBatch.update's arithmetic for one vehicle); advances *integral. */
static double surge_loop(double u_d, double kp, double ki, double lo, double hi, double xu,
                         double xuu, double *integral, double u, double dt) {
  double e = u_d - u;
  double base = xu * u_d + xuu * fabs(u_d) * u_d + kp * e;
  double trial = *integral + ki * e * dt, out = base + trial;
  int hold = (out > hi && e >= 0.0) || (out < lo && e <= 0.0);
  if (!hold) *integral = trial;
  out = np_min(np_max(base + *integral, lo), hi);
  return isnan(out) ? 0.0 : out;
}

/* Vehicle k's surge loop. */
static double surge(const Arrays *A, Py_ssize_t k, double u, double dt) {
  Py_ssize_t n = A->n;
  const double *P = A->par;
  return surge_loop(AT(P, UD, k), AT(P, KP, k), AT(P, KI, k), AT(P, TMIN, k), AT(P, TMAX, k),
                    AT(P, XU, k), AT(P, XUU, k), &AT(A->fs, INTEGRAL, k), u, dt);
}

/* A C-contiguous buffer of `count` float64 (or int64) items; 0 on success. */
static int take(PyObject *obj, Py_buffer *view, int writable, int is_int, Py_ssize_t count,
                const char *name) {
  int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
  if (PyObject_GetBuffer(obj, view, flags) < 0) return -1;
  const char *f = view->format;
  int ok = view->itemsize == 8 &&
           (is_int ? (f[0] == 'l' || f[0] == 'q') && f[1] == 0 : f[0] == 'd' && f[1] == 0);
  if (!ok || view->len != count * 8) {
    PyErr_Format(PyExc_ValueError, "%s: expected %zd contiguous %s", name, count,
                 is_int ? "int64" : "float64");
    PyBuffer_Release(view);
    view->obj = NULL;
    return -1;
  }
  return 0;
}

/* step(stride, table, params, flags, pitch, yaw, fstate, istate, out, los_dt, states, ctrl,
 *      surge_dt): one control period of the N vehicles (N from states' length / 13). */
static PyObject *step(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
  (void)self;
  if (nargs != 13) {
    PyErr_Format(PyExc_TypeError, "step: expected 13 arguments, got %zd", nargs);
    return NULL;
  }
  Py_ssize_t stride = PyLong_AsSsize_t(args[0]);
  double surge_dt = PyFloat_AsDouble(args[12]);
  if (PyErr_Occurred()) return NULL;
  Py_buffer v[11];
  for (int i = 0; i < 11; i++) v[i].obj = NULL;
  PyObject *result = NULL;
  if (PyObject_GetBuffer(args[10], &v[9], PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) return NULL;
  Py_ssize_t n = v[9].len / (13 * 8);
  PyBuffer_Release(&v[9]);
  v[9].obj = NULL;
  if (n < 1 || stride < 1) {
    PyErr_SetString(PyExc_ValueError, "step: states must be (N, 13), N >= 1, stride >= 1");
    return NULL;
  }
  struct {
    int writable, is_int;
    Py_ssize_t count;
    const char *name;
  } spec[11] = {
      {0, 0, N_TABLE * n * stride, "table"}, {0, 0, N_PARAMS * n, "params"},
      {0, 1, N_FLAGS * n, "flags"},          {0, 0, N_ATT * n, "pitch"},
      {0, 0, N_ATT * n, "yaw"},              {1, 0, N_FSTATE * n, "fstate"},
      {1, 1, N_ISTATE * n, "istate"},        {1, 0, N_OUT * n, "out"},
      {0, 0, n, "los_dt"},                   {0, 0, 13 * n, "states"},
      {1, 0, 3 * n, "ctrl"},
  };
  for (int i = 0; i < 11; i++)
    if (take(args[i + 1], &v[i], spec[i].writable, spec[i].is_int, spec[i].count,
             spec[i].name) < 0)
      goto finally;
  Arrays A = {n, stride, v[0].buf, v[1].buf, v[3].buf, v[4].buf, v[8].buf, v[9].buf,
              v[2].buf, v[5].buf, v[7].buf, v[10].buf, v[6].buf};
  for (Py_ssize_t k = 0; k < n; k++) {
    const int64_t idx = AT(A.is, INDEX, k);
    if (idx < 0 || idx > AT(A.flag, LAST, k) || AT(A.flag, LAST, k) >= stride) {
      PyErr_Format(PyExc_ValueError, "step: vehicle %zd's waypoint index out of range", k);
      goto finally;
    }
  }
  for (Py_ssize_t k = 0; k < n; k++) {
    const double *s = A.st + 13 * k;
    guide(&A, k, s[1], s[2], s[3]);
    double *c = A.ctrl + 3 * k;
    c[2] = attitude(A.yaw, n, k, AT(A.out, PSI_D, k) - s[6], -s[12] / cos(s[5]));
    c[1] = attitude(A.pitch, n, k, AT(A.out, THETA_D, k) - s[5], -s[11]);
    c[0] = surge(&A, k, s[7], surge_dt);
  }
  result = Py_None;
  Py_INCREF(result);
finally:
  for (int i = 0; i < 11; i++)
    if (v[i].obj != NULL) PyBuffer_Release(&v[i]);
  return result;
}

/* surge(u_d, kp, ki, tau_min, tau_max, xu, xuu, integral, u, out, dt): N surge loops
 * (SurgeBatch.update); integral (N) advanced and out (N) written in place. */
static PyObject *surge_batch(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
  (void)self;
  static const char *names[10] = {"u_d", "kp", "ki", "tau_min", "tau_max",
                                  "xu",  "xuu", "integral", "u", "out"};
  if (nargs != 11) {
    PyErr_Format(PyExc_TypeError, "surge: expected 11 arguments, got %zd", nargs);
    return NULL;
  }
  double dt = PyFloat_AsDouble(args[10]);
  if (PyErr_Occurred()) return NULL;
  if (!(dt > 0.0)) {
    PyErr_SetString(PyExc_ValueError, "dt must be positive");
    return NULL;
  }
  Py_buffer v[10];
  for (int i = 0; i < 10; i++) v[i].obj = NULL;
  PyObject *result = NULL;
  if (PyObject_GetBuffer(args[0], &v[0], PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) return NULL;
  Py_ssize_t n = v[0].len / 8;
  PyBuffer_Release(&v[0]);
  v[0].obj = NULL;
  for (int i = 0; i < 10; i++)
    if (take(args[i], &v[i], i == 7 || i == 9, 0, n, names[i]) < 0) goto finally;
  const double *p[7];
  for (int i = 0; i < 7; i++) p[i] = v[i].buf;
  double *integral = v[7].buf, *out = v[9].buf;
  const double *u = v[8].buf;
  for (Py_ssize_t k = 0; k < n; k++)
    out[k] = surge_loop(p[0][k], p[1][k], p[2][k], p[3][k], p[4][k], p[5][k], p[6][k],
                        &integral[k], u[k], dt);
  result = Py_None;
  Py_INCREF(result);
finally:
  for (int i = 0; i < 10; i++)
    if (v[i].obj != NULL) PyBuffer_Release(&v[i]);
  return result;
}

static PyMethodDef methods[] = {
    {"surge", (PyCFunction)(void (*)(void))surge_batch, METH_FASTCALL,
     "N surge loops in place (see control.autopilot_compiled.surge_update)."},
    {"step", (PyCFunction)(void (*)(void))step, METH_FASTCALL,
     "One control period of N vehicles' autopilot (see control.autopilot_compiled)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_autopilot", NULL, 0, methods,
                                    NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__autopilot(void) { return PyModule_Create(&module); }
