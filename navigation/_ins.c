/* The ESKF's per-sample arithmetic, compiled. predict: the strapdown mechanisation, the same
 * arithmetic in the same order as navigation.ins_mechanisation.predict_python, so that the two
 * agree to the bit (built with -ffp-contract=off). update_scalar, update_vector3: the
 * measurement updates of navigation.eskf_gain on P in place, equal to their numpy references
 * to round-off; assemble_transition: the covariance propagation's F, likewise. No state of
 * its own. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

#include "_floats.h"
#include "_ins_predict.h" /* exp9, mul9, ins_predict */

/* predict(p, v, R, bg, ba, delta_theta, delta_v, delta_r or None, dt, gdt, hist)
 *   -> (p', v', R', delta_theta corrected, R'^T v', Euler of R'); appends R (9) and a = R dv
 *   (3) to the list hist. */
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
  double pn[3], w[3], Rn[9], dth[3], a[3], body[3], euler[3];
  ins_predict(p, v, R, bg, ba, th, dv, has_dr ? dr : NULL, dt, gdt, pn, w, Rn, dth, a, body, euler);
  if (append_floats(hist, R, 9) || append_floats(hist, a, 3)) return NULL;
  PyObject *out = PyTuple_New(6);
  if (out == NULL) return NULL;
  const double *parts[6] = {pn, w, Rn, dth, body, euler};
  const Py_ssize_t sizes[6] = {3, 3, 9, 3, 3, 3};
  for (int i = 0; i < 6; i++) {
    PyObject *t = float_tuple(parts[i], sizes[i]);
    if (t == NULL) {
      Py_DECREF(out);
      return NULL;
    }
    PyTuple_SET_ITEM(out, i, t);
  }
  return out;
}


/* The filter's P: a writable, C-contiguous, square float64 array, at most MAX_STATES wide. */
#define MAX_STATES 32

static double *square_matrix(PyObject *obj, Py_buffer *view, Py_ssize_t *n) {
  if (PyObject_GetBuffer(obj, view, PyBUF_WRITABLE | PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0)
    return NULL;
  if (view->ndim != 2 || view->shape[0] != view->shape[1] || view->shape[0] > MAX_STATES ||
      view->format == NULL || view->format[0] != 'd' || view->format[1] != '\0') {
    PyBuffer_Release(view);
    PyErr_SetString(PyExc_ValueError, "P: expected a square C-contiguous float64 array");
    return NULL;
  }
  *n = view->shape[0];
  return (double *)view->buf;
}

static PyObject *result(double nis, const double *dx, Py_ssize_t n) {
  if (dx == NULL) return Py_BuildValue("(dO)", nis, Py_None);
  PyObject *list = PyList_New(n);
  if (list == NULL) return NULL;
  for (Py_ssize_t i = 0; i < n; i++) {
    PyObject *f = PyFloat_FromDouble(dx[i]);
    if (f == NULL) {
      Py_DECREF(list);
      return NULL;
    }
    PyList_SET_ITEM(list, i, f);
  }
  return Py_BuildValue("(dN)", nis, list);
}

/* update_scalar(P, j0, h, r, y, gate) -> (nis, dx | None); see navigation.eskf_gain. */
static PyObject *update_scalar(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
  (void)self;
  if (nargs != 6) {
    PyErr_Format(PyExc_TypeError, "update_scalar: expected 6 arguments, got %zd", nargs);
    return NULL;
  }
  Py_ssize_t nh = PyObject_Length(args[2]);
  if (nh != 1 && nh != 3) {
    if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "h: expected 1 or 3 values");
    return NULL;
  }
  double h[3];
  if (read_floats(args[2], h, nh, "h")) return NULL;
  Py_ssize_t j0 = PyLong_AsSsize_t(args[1]);
  double r = PyFloat_AsDouble(args[3]), y = PyFloat_AsDouble(args[4]);
  double gate = PyFloat_AsDouble(args[5]);
  if (PyErr_Occurred()) return NULL;
  Py_buffer view;
  Py_ssize_t n;
  double *P = square_matrix(args[0], &view, &n);
  if (P == NULL) return NULL;
  if (j0 < 0 || j0 + nh > n) {
    PyBuffer_Release(&view);
    PyErr_SetString(PyExc_ValueError, "j0: the columns are outside P");
    return NULL;
  }
  double col[MAX_STATES], S;
  if (nh == 1) {
    for (Py_ssize_t i = 0; i < n; i++) col[i] = h[0] != 1.0 ? P[i * n + j0] * h[0] : P[i * n + j0];
    S = col[j0] * h[0] + r;
  } else {
    for (Py_ssize_t i = 0; i < n; i++) {
      const double *row = P + i * n + j0;
      col[i] = row[0] * h[0] + row[1] * h[1] + row[2] * h[2];
    }
    S = h[0] * col[j0] + h[1] * col[j0 + 1] + h[2] * col[j0 + 2] + r;
  }
  double nis = S > 0.0 ? y * y / S : NAN;
  if (!(nis <= gate)) {
    PyBuffer_Release(&view);
    return result(nis, NULL, 0);
  }
  double k = 1.0 / sqrt(S), yk = y * k, U[MAX_STATES], dx[MAX_STATES];
  for (Py_ssize_t i = 0; i < n; i++) {
    U[i] = col[i] * k;
    dx[i] = U[i] * yk;
  }
  for (Py_ssize_t i = 0; i < n; i++)
    for (Py_ssize_t j = 0; j < n; j++) P[i * n + j] -= U[i] * U[j];
  PyBuffer_Release(&view);
  return result(nis, dx, n);
}

/* update_vector3(P, j0, H | None, Rm, y, gate) -> (nis, dx | None); see navigation.eskf_gain. */
static PyObject *update_vector3(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
  (void)self;
  if (nargs != 6) {
    PyErr_Format(PyExc_TypeError, "update_vector3: expected 6 arguments, got %zd", nargs);
    return NULL;
  }
  double Rm[9], y[3], H[3 * MAX_STATES];
  Py_ssize_t m = 3;
  PyObject *rows = PySequence_Fast(args[3], "Rm");
  if (rows == NULL) return NULL;
  int bad = PySequence_Fast_GET_SIZE(rows) != 3;
  for (Py_ssize_t i = 0; i < 3 && !bad; i++)
    bad = read_floats(PySequence_Fast_GET_ITEM(rows, i), Rm + 3 * i, 3, "Rm") != 0;
  Py_DECREF(rows);
  if (bad) {
    if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "Rm: expected 3 x 3");
    return NULL;
  }
  if (read_floats(args[4], y, 3, "y")) return NULL;
  Py_ssize_t j0 = PyLong_AsSsize_t(args[1]);
  double gate = PyFloat_AsDouble(args[5]);
  if (PyErr_Occurred()) return NULL;
  if (args[2] != Py_None) {
    Py_buffer hv;
    if (PyObject_GetBuffer(args[2], &hv, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) return NULL;
    int ok = hv.ndim == 2 && hv.shape[0] == 3 && hv.shape[1] <= MAX_STATES && hv.format &&
             hv.format[0] == 'd' && hv.format[1] == '\0';
    if (ok) {
      m = hv.shape[1];
      memcpy(H, hv.buf, sizeof(double) * 3 * m);
    }
    PyBuffer_Release(&hv);
    if (!ok) {
      PyErr_SetString(PyExc_ValueError, "H: expected a 3 x m C-contiguous float64 array");
      return NULL;
    }
  }
  Py_buffer view;
  Py_ssize_t n;
  double *P = square_matrix(args[0], &view, &n);
  if (P == NULL) return NULL;
  if (j0 < 0 || j0 + m > n) {
    PyBuffer_Release(&view);
    PyErr_SetString(PyExc_ValueError, "j0: the columns are outside P");
    return NULL;
  }
  double PHt[3 * MAX_STATES], S[9]; /* PHt row-major n x 3 */
  for (Py_ssize_t i = 0; i < n; i++)
    for (int c = 0; c < 3; c++) {
      const double *row = P + i * n + j0;
      double acc;
      if (args[2] == Py_None) {
        acc = row[c];
      } else {
        acc = 0.0;
        for (Py_ssize_t k = 0; k < m; k++) acc += row[k] * H[c * m + k];
      }
      PHt[3 * i + c] = acc;
    }
  for (int a = 0; a < 3; a++)
    for (int c = 0; c < 3; c++) {
      double acc;
      if (args[2] == Py_None) {
        acc = PHt[3 * (j0 + a) + c];
      } else {
        acc = 0.0;
        for (Py_ssize_t k = 0; k < m; k++) acc += H[a * m + k] * PHt[3 * (j0 + k) + c];
      }
      S[3 * a + c] = acc + Rm[3 * a + c];
    }
  double s00 = S[0], s10 = S[3], s11 = S[4], s20 = S[6], s21 = S[7], s22 = S[8];
  if (!(s00 > 0.0)) goto reject;
  double l00 = sqrt(s00), l10 = s10 / l00, l20 = s20 / l00, d = s11 - l10 * l10;
  if (!(d > 0.0)) goto reject;
  double l11 = sqrt(d), l21 = (s21 - l20 * l10) / l11;
  d = s22 - l20 * l20 - l21 * l21;
  if (!(d > 0.0)) goto reject;
  double l22 = sqrt(d);
  double i00 = 1.0 / l00, i11 = 1.0 / l11, i22 = 1.0 / l22;
  double i10 = -l10 * i00 * i11, i21 = -l21 * i11 * i22, i20 = -(l20 * i00 + l21 * i10) * i22;
  double e0 = i00 * y[0], e1 = i10 * y[0] + i11 * y[1], e2 = i20 * y[0] + i21 * y[1] + i22 * y[2];
  double nis = e0 * e0 + e1 * e1 + e2 * e2;
  if (!(nis <= gate)) {
    PyBuffer_Release(&view);
    return result(nis, NULL, 0);
  }
  double U[3 * MAX_STATES], dx[MAX_STATES];
  for (Py_ssize_t i = 0; i < n; i++) {
    const double *p = PHt + 3 * i;
    double u0 = p[0] * i00, u1 = p[0] * i10 + p[1] * i11, u2 = p[0] * i20 + p[1] * i21 + p[2] * i22;
    U[3 * i] = u0, U[3 * i + 1] = u1, U[3 * i + 2] = u2;
    dx[i] = u0 * e0 + u1 * e1 + u2 * e2;
  }
  for (Py_ssize_t i = 0; i < n; i++)
    for (Py_ssize_t j = 0; j < n; j++)
      P[i * n + j] -= U[3 * i] * U[3 * j] + U[3 * i + 1] * U[3 * j + 1] + U[3 * i + 2] * U[3 * j + 2];
  PyBuffer_Release(&view);
  return result(nis, dx, n);
reject:
  PyBuffer_Release(&view);
  return result(NAN, NULL, 0);
}

/* [s]x M for a row-major 3x3 M (navigation.mat9._skew_mul). */
static void skew_mul(double sx, double sy, double sz, const double *r, double *out) {
  for (int j = 0; j < 3; j++) {
    out[j] = sy * r[6 + j] - sz * r[3 + j];
    out[3 + j] = sz * r[j] - sx * r[6 + j];
    out[6 + j] = sx * r[3 + j] - sy * r[j];
  }
}

/* A^T B + d I (navigation.mat9._tmul). */
static void tmul(const double *a, const double *b, double d, double *out) {
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++)
      out[3 * i + j] = a[i] * b[j] + a[3 + i] * b[3 + j] + a[6 + i] * b[6 + j] + (i == j ? d : 0.0);
}

/* assemble_transition(F, index, W, hist, G | None, RN, gn): the aggregated transition's blocks
 * written into F at index (navigation.eskf_transition.assemble_transition_python). */
static PyObject *assemble_transition(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
  (void)self;
  if (nargs != 7) {
    PyErr_Format(PyExc_TypeError, "assemble_transition: expected 7 arguments, got %zd", nargs);
    return NULL;
  }
  double G[9], RN[9], gn = PyFloat_AsDouble(args[6]);
  if (PyErr_Occurred()) return NULL;
  int has_g = args[4] != Py_None;
  if ((has_g && read_floats(args[4], G, 9, "G")) || read_floats(args[5], RN, 9, "RN")) return NULL;
  PyObject *hist = args[3];
  if (!PyList_Check(hist) || PyList_GET_SIZE(hist) % 12 != 0 || PyList_GET_SIZE(hist) == 0) {
    PyErr_SetString(PyExc_ValueError, "hist: expected a non-empty list of 12 floats per sample");
    return NULL;
  }
  Py_ssize_t n = PyList_GET_SIZE(hist) / 12;
  Py_buffer fv, iv, wv;
  if (PyObject_GetBuffer(args[0], &fv, PyBUF_WRITABLE | PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0)
    return NULL;
  if (PyObject_GetBuffer(args[1], &iv, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) {
    PyBuffer_Release(&fv);
    return NULL;
  }
  if (PyObject_GetBuffer(args[2], &wv, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) {
    PyBuffer_Release(&fv);
    PyBuffer_Release(&iv);
    return NULL;
  }
  PyObject *out = NULL;
  Py_ssize_t nf = fv.len / (Py_ssize_t)sizeof(double);
  if (strcmp(fv.format, "d") != 0 || strcmp(wv.format, "d") != 0 || wv.ndim != 2 ||
      wv.shape[0] != 7 || wv.shape[1] != n || iv.itemsize != 8 ||
      (strcmp(iv.format, "l") != 0 && strcmp(iv.format, "q") != 0) || iv.len != 72 * 8) {
    PyErr_SetString(PyExc_ValueError,
                    "assemble_transition: F float64, index 72 int64, W 7 x n float64");
    goto done;
  }
  const double *W = (const double *)wv.buf;
  const long long *index = (const long long *)iv.buf;
  double z[3][9] = {{0}}, sv[4][3] = {{0}}, R0[9];
  for (Py_ssize_t i = 0; i < n; i++) {
    double h[12];
    for (int k = 0; k < 12; k++) {
      h[k] = PyFloat_AsDouble(PyList_GET_ITEM(hist, 12 * i + k));
      if (h[k] == -1.0 && PyErr_Occurred()) goto done;
    }
    if (i == 0) memcpy(R0, h, sizeof R0);
    for (int r = 0; r < 3; r++)
      for (int k = 0; k < 9; k++) z[r][k] += W[r * n + i] * h[k];
    for (int r = 0; r < 4; r++)
      for (int k = 0; k < 3; k++) sv[r][k] += W[(3 + r) * n + i] * h[9 + k];
  }
  double R0G[9], v[72];
  if (has_g)
    mul9(R0, G, R0G);
  else
    memcpy(R0G, R0, sizeof R0G);
  /* sv rows: S2 (W row 3), S1, S4, S3, as _propagate's s2, s1, s4, s3. */
  skew_mul(sv[0][0], sv[0][1], sv[0][2], R0G, v);
  skew_mul(sv[1][0], sv[1][1], sv[1][2], R0G, v + 9);
  skew_mul(sv[2][0], sv[2][1], sv[2][2], R0, v + 18);
  skew_mul(sv[3][0], sv[3][1], sv[3][2], R0, v + 27);
  memcpy(v + 36, z[0], sizeof z[0]);
  memcpy(v + 45, z[1], sizeof z[1]);
  tmul(RN, R0G, 0.0, v + 54);
  tmul(RN, z[2], gn, v + 63);
  double *F = (double *)fv.buf;
  for (int k = 0; k < 72; k++) {
    if (index[k] < 0 || index[k] >= nf) {
      PyErr_SetString(PyExc_ValueError, "index: outside F");
      goto done;
    }
    F[index[k]] = v[k];
  }
  out = Py_None;
  Py_INCREF(out);
done:
  PyBuffer_Release(&fv);
  PyBuffer_Release(&iv);
  PyBuffer_Release(&wv);
  return out;
}

static PyMethodDef methods[] = {
    {"predict", (PyCFunction)(void (*)(void))predict, METH_FASTCALL,
     "One IMU sample of the nominal mechanisation (see navigation.ins_mechanisation)."},
    {"assemble_transition", (PyCFunction)(void (*)(void))assemble_transition, METH_FASTCALL,
     "The aggregated transition's blocks into F (see navigation.eskf_transition)."},
    {"update_scalar", (PyCFunction)(void (*)(void))update_scalar, METH_FASTCALL,
     "A scalar measurement update of P in place (see navigation.eskf_gain)."},
    {"update_vector3", (PyCFunction)(void (*)(void))update_vector3, METH_FASTCALL,
     "A 3-D measurement update of P in place (see navigation.eskf_gain)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_ins", NULL, 0, methods,
                                    NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__ins(void) { return PyModule_Create(&module); }
