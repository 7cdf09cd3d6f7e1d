/* The IMU's increments from two true states, compiled: the same arithmetic, in the same
 * order, as uuv_mujoco.sensors.imu_increment.increment_python (its oracle), so that the two
 * agree to the bit (built with -ffp-contract=off). No state of its own. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

#include "_floats.h" /* navigation/_floats.h */

/* The increments of one interval: now[10] always, out[12] (delta_theta, delta_v, delta_r,
 * rate) when has_prev. */
static void compute(const double *s, const double *pr, const double *l, const double *e,
                    int has_prev, int has_lever, double g_dt, double dt, double *now,
                    double *out) {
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

/* (prev', out | None) as Python objects. */
static PyObject *result(const double *now, const double *out, int has_out) {
  PyObject *now_t = float_tuple(now, 10);
  if (now_t == NULL) return NULL;
  if (!has_out) return Py_BuildValue("(NO)", now_t, Py_None);
  PyObject *parts = PyTuple_New(4);
  if (parts == NULL) {
    Py_DECREF(now_t);
    return NULL;
  }
  for (int i = 0; i < 4; i++) {
    PyObject *t = float_tuple(out + 3 * i, 3);
    if (t == NULL) {
      Py_DECREF(parts);
      Py_DECREF(now_t);
      return NULL;
    }
    PyTuple_SET_ITEM(parts, i, t);
  }
  return Py_BuildValue("(NN)", now_t, parts);
}

/* The first six arguments of increment and increment_record. */
static int read_inputs(PyObject *const *args, double *s, double *pr, double *l, double *e,
                       int *has_prev, int *has_lever, double *g_dt, double *dt) {
  *has_prev = args[1] != Py_None, *has_lever = args[2] != Py_None;
  if (read_floats(args[0], s, 13, "state") ||
      (*has_prev && read_floats(args[1], pr, 10, "prev")) ||
      (*has_lever && read_floats(args[2], l, 3, "lever")) ||
      (*has_prev && read_floats(args[3], e, 6, "errors")))
    return -1;
  *g_dt = PyFloat_AsDouble(args[4]), *dt = PyFloat_AsDouble(args[5]);
  return PyErr_Occurred() ? -1 : 0;
}

/* increment(state, prev | None, lever | None, errors | None, g_dt, dt) -> (prev', out | None) */
static PyObject *increment(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
  (void)self;
  if (nargs != 6) {
    PyErr_Format(PyExc_TypeError, "increment: expected 6 arguments, got %zd", nargs);
    return NULL;
  }
  double s[13], pr[10], l[3] = {0.0, 0.0, 0.0}, e[6], g_dt, dt, now[10], out[12];
  int has_prev, has_lever;
  if (read_inputs(args, s, pr, l, e, &has_prev, &has_lever, &g_dt, &dt)) return NULL;
  compute(s, pr, l, e, has_prev, has_lever, g_dt, dt, now, out);
  return result(now, out, has_prev);
}

/* increment_record(state, prev, lever | None, errors, g_dt, dt, sensordata, acc, gyro, record,
 * row) -> (prev', out): increment, and the sample's record written as 19 doubles at
 * record[19 row:] (t, delta_theta, delta_v, accelerometer and gyro from sensordata[acc:acc + 3]
 * and [gyro:gyro + 3] in FRD (NaN at an index < 0), delta_r, rate). */
static PyObject *increment_record(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
  (void)self;
  if (nargs != 11) {
    PyErr_Format(PyExc_TypeError, "increment_record: expected 11 arguments, got %zd", nargs);
    return NULL;
  }
  if (args[1] == Py_None) {
    PyErr_SetString(PyExc_ValueError, "increment_record: prev must be given");
    return NULL;
  }
  double s[13], pr[10], l[3] = {0.0, 0.0, 0.0}, e[6], g_dt, dt, now[10], out[12];
  int has_prev, has_lever;
  if (read_inputs(args, s, pr, l, e, &has_prev, &has_lever, &g_dt, &dt)) return NULL;
  Py_ssize_t acc = PyLong_AsSsize_t(args[7]), gyro = PyLong_AsSsize_t(args[8]);
  Py_ssize_t row = PyLong_AsSsize_t(args[10]);
  if (PyErr_Occurred()) return NULL;
  Py_buffer raw, rec;
  if (PyObject_GetBuffer(args[6], &raw, PyBUF_C_CONTIGUOUS) < 0) return NULL;
  if (PyObject_GetBuffer(args[9], &rec, PyBUF_WRITABLE | PyBUF_C_CONTIGUOUS) < 0) {
    PyBuffer_Release(&raw);
    return NULL;
  }
  Py_ssize_t nraw = raw.len / (Py_ssize_t)sizeof(double);
  if (acc + 3 > nraw || gyro + 3 > nraw || row < 0 ||
      (row + 1) * 19 * (Py_ssize_t)sizeof(double) > rec.len) {
    PyBuffer_Release(&raw);
    PyBuffer_Release(&rec);
    PyErr_SetString(PyExc_IndexError, "increment_record: sensordata or record too short");
    return NULL;
  }
  compute(s, pr, l, e, 1, has_lever, g_dt, dt, now, out);
  const double *sd = (const double *)raw.buf;
  double *w = (double *)rec.buf + 19 * row;
  w[0] = s[0];
  for (int i = 0; i < 6; i++) w[1 + i] = out[i];
  for (int i = 0; i < 3; i++) { /* FLU -> FRD: y and z change sign */
    w[7 + i] = acc < 0 ? NAN : i == 0 ? sd[acc] : -sd[acc + i];
    w[10 + i] = gyro < 0 ? NAN : i == 0 ? sd[gyro] : -sd[gyro + i];
  }
  for (int i = 0; i < 6; i++) w[13 + i] = out[6 + i];
  PyBuffer_Release(&raw);
  PyBuffer_Release(&rec);
  return result(now, out, 1);
}

static PyMethodDef methods[] = {
    {"increment", (PyCFunction)(void (*)(void))increment, METH_FASTCALL,
     "The IMU's increments over one interval (see uuv_mujoco.sensors.imu_increment)."},
    {"increment_record", (PyCFunction)(void (*)(void))increment_record, METH_FASTCALL,
     "increment, and the sample's record written (see uuv_mujoco.sensors.imu_increment)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_imu", NULL, 0, methods,
                                    NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__imu(void) { return PyModule_Create(&module); }
