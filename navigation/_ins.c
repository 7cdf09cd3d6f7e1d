/* The ESKF's per-sample strapdown mechanisation, compiled: the same arithmetic, in the same
 * order, as navigation.ins_mechanisation.predict_python (its oracle), so that the two agree to
 * the bit (built with -ffp-contract=off). No state of its own: the filter passes its nominal
 * state in as tuples and gets the new one back. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

/* Below this angle^2 the Rodrigues coefficients use their series (as navigation.mat9). */
#define SMALL_ANGLE2 1e-4

/* Reads n floats of a tuple or list (or any sequence) into out; -1 with an exception set. */
static int read_floats(PyObject *seq, double *out, Py_ssize_t n, const char *name) {
  PyObject *fast = PySequence_Fast(seq, name);
  if (fast == NULL) return -1;
  if (PySequence_Fast_GET_SIZE(fast) != n) {
    PyErr_Format(PyExc_ValueError, "%s: expected %zd values, got %zd", name, n,
                 PySequence_Fast_GET_SIZE(fast));
    Py_DECREF(fast);
    return -1;
  }
  PyObject **items = PySequence_Fast_ITEMS(fast);
  for (Py_ssize_t i = 0; i < n; i++) {
    out[i] = PyFloat_AsDouble(items[i]);
    if (out[i] == -1.0 && PyErr_Occurred()) {
      Py_DECREF(fast);
      return -1;
    }
  }
  Py_DECREF(fast);
  return 0;
}

static PyObject *float_tuple(const double *x, Py_ssize_t n) {
  PyObject *t = PyTuple_New(n);
  if (t == NULL) return NULL;
  for (Py_ssize_t i = 0; i < n; i++) {
    PyObject *f = PyFloat_FromDouble(x[i]);
    if (f == NULL) {
      Py_DECREF(t);
      return NULL;
    }
    PyTuple_SET_ITEM(t, i, f);
  }
  return t;
}

static void exp9(double x, double y, double z, double *e) {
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

static void mul9(const double *r, const double *e, double *out) {
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      out[3 * i + j] = r[3 * i] * e[j] + r[3 * i + 1] * e[3 + j] + r[3 * i + 2] * e[6 + j];
}

/* predict(p, v, R, bg, ba, delta_theta, delta_v, delta_r or None, dt, gdt, hist)
 *   -> (p', v', R', delta_theta corrected); appends R (9) and a = R dv (3) to the list hist. */
static PyObject *predict(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
  (void)self;
  if (nargs != 11) {
    PyErr_Format(PyExc_TypeError, "predict: expected 11 arguments, got %zd", nargs);
    return NULL;
  }
  double p[3], v[3], R[9], bg[3], ba[3], th[3], dv[3], dr[3];
  int has_dr = args[7] != Py_None;
  if (read_floats(args[0], p, 3, "position") || read_floats(args[1], v, 3, "velocity") ||
      read_floats(args[2], R, 9, "rotation") || read_floats(args[3], bg, 3, "gyro_bias") ||
      read_floats(args[4], ba, 3, "accel_bias") || read_floats(args[5], th, 3, "delta_theta") ||
      read_floats(args[6], dv, 3, "delta_v") ||
      (has_dr && read_floats(args[7], dr, 3, "delta_r")))
    return NULL;
  double dt = PyFloat_AsDouble(args[8]), gdt = PyFloat_AsDouble(args[9]);
  if (PyErr_Occurred()) return NULL;
  PyObject *hist = args[10];
  if (!PyList_Check(hist)) {
    PyErr_SetString(PyExc_TypeError, "predict: hist must be a list");
    return NULL;
  }
  double x = th[0] - bg[0] * dt, y = th[1] - bg[1] * dt, z = th[2] - bg[2] * dt;
  double ux = dv[0] - ba[0] * dt, uy = dv[1] - ba[1] * dt, uz = dv[2] - ba[2] * dt;
  double a[3] = {R[0] * ux + R[1] * uy + R[2] * uz, R[3] * ux + R[4] * uy + R[5] * uz,
                 R[6] * ux + R[7] * uy + R[8] * uz};
  double w[3] = {v[0] + a[0], v[1] + a[1], v[2] + a[2] + gdt};
  double h = 0.5 * dt, pn[3];
  if (!has_dr) {
    for (int i = 0; i < 3; i++) pn[i] = p[i] + h * (v[i] + w[i]);
  } else {
    double hh = h * dt;
    double qx = dr[0] - ba[0] * hh, qy = dr[1] - ba[1] * hh, qz = dr[2] - ba[2] * hh;
    pn[0] = p[0] + v[0] * dt + R[0] * qx + R[1] * qy + R[2] * qz;
    pn[1] = p[1] + v[1] * dt + R[3] * qx + R[4] * qy + R[5] * qz;
    pn[2] = p[2] + v[2] * dt + R[6] * qx + R[7] * qy + R[8] * qz + h * gdt;
  }
  double e[9], Rn[9], dth[3] = {x, y, z};
  exp9(x, y, z, e);
  mul9(R, e, Rn);
  for (int i = 0; i < 12; i++) {
    PyObject *f = PyFloat_FromDouble(i < 9 ? R[i] : a[i - 9]);
    if (f == NULL || PyList_Append(hist, f) < 0) {
      Py_XDECREF(f);
      return NULL;
    }
    Py_DECREF(f);
  }
  PyObject *out = PyTuple_New(4);
  if (out == NULL) return NULL;
  const double *parts[4] = {pn, w, Rn, dth};
  const Py_ssize_t sizes[4] = {3, 3, 9, 3};
  for (int i = 0; i < 4; i++) {
    PyObject *t = float_tuple(parts[i], sizes[i]);
    if (t == NULL) {
      Py_DECREF(out);
      return NULL;
    }
    PyTuple_SET_ITEM(out, i, t);
  }
  return out;
}

static PyMethodDef methods[] = {
    {"predict", (PyCFunction)(void (*)(void))predict, METH_FASTCALL,
     "One IMU sample of the nominal mechanisation (see navigation.ins_mechanisation)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_ins", NULL, 0, methods,
                                    NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__ins(void) { return PyModule_Create(&module); }
