/* The navigation loop's usual step (the IMU alone) in one compiled call: the IMU's increments
 * and record (uuv_mujoco.sensors._imu), the filter's mechanisation (navigation._ins), the
 * schedule's next time and the log row, the same arithmetic in the same order as the oracle
 * uuv_mujoco.mission.imu_step.imu_step_python (built with -ffp-contract=off: to the bit). The
 * state stays in the Python objects; the caller checks the rare branches first. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

#include "_floats.h"        /* navigation/ */
#include "_imu_increment.h" /* uuv_mujoco/sensors/ */
#include "_ins_predict.h"   /* navigation/ */

#define NARGS 24
#define RECORD_WIDTH 19 /* uuv_mujoco.sensors.imu_increment.RECORD_WIDTH */
#define ROW_WIDTH 26    /* uuv_mujoco.mission.navigation_loop.ROW_WIDTH */

/* A new instance of the tuple subclass cls (a NamedTuple): t, the items of the 3-tuples
 * position, euler and body (shared, as the Python path's), then the 3 doubles rate. t is
 * the caller's object itself, as the Python path keeps it. */
static PyObject *state_of(PyTypeObject *cls, PyObject *t, PyObject *const *vectors,
                          const double *rate) {
  PyObject *out = cls->tp_alloc(cls, 13);
  if (out == NULL) return NULL;
  Py_INCREF(t);
  PyTuple_SET_ITEM(out, 0, t);
  for (int i = 0; i < 9; i++) {
    PyObject *x = PyTuple_GET_ITEM(vectors[i / 3], i % 3);
    Py_INCREF(x);
    PyTuple_SET_ITEM(out, 1 + i, x);
  }
  for (int i = 0; i < 3; i++) {
    PyObject *f = PyFloat_FromDouble(rate[i]);
    if (f == NULL) {
      Py_DECREF(out);
      return NULL;
    }
    PyTuple_SET_ITEM(out, 10 + i, f);
  }
  return out;
}

/* A writable buffer of at least `need` doubles; NULL with an exception set otherwise. */
static double *doubles(PyObject *obj, Py_buffer *view, Py_ssize_t need, const char *name) {
  if (PyObject_GetBuffer(obj, view, PyBUF_WRITABLE | PyBUF_C_CONTIGUOUS) < 0) return NULL;
  if (need < 0 || view->len < need * (Py_ssize_t)sizeof(double)) {
    PyBuffer_Release(view);
    PyErr_Format(PyExc_IndexError, "imu_step: %s too short", name);
    return NULL;
  }
  return (double *)view->buf;
}

/* imu_step(state, prev, lever | None, errors, g_dt, dt, sensordata, acc, gyro, record, row,
 *          p, v, R, bg, ba, gdt, hist, rows | None, log_row, tail, tol, period, cls)
 *   -> (prev', p', v', R', delta_theta corrected, body velocity, euler, rate, at, estimate)
 * See uuv_mujoco.mission.imu_step.imu_step_python. */
static PyObject *imu_step(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
  (void)self;
  if (nargs != NARGS) {
    PyErr_Format(PyExc_TypeError, "imu_step: expected %d arguments, got %zd", NARGS, nargs);
    return NULL;
  }
  PyObject *hist = args[17], *cls = args[23];
  if (!PyTuple_Check(args[0])) { /* its time is kept as the object */
    PyErr_SetString(PyExc_TypeError, "imu_step: state must be a tuple");
    return NULL;
  }
  if (!PyList_Check(hist)) {
    PyErr_SetString(PyExc_TypeError, "imu_step: hist must be a list");
    return NULL;
  }
  if (!PyType_Check(cls) || !PyType_IsSubtype((PyTypeObject *)cls, &PyTuple_Type)) {
    PyErr_SetString(PyExc_TypeError, "imu_step: cls must be a tuple subclass");
    return NULL;
  }
  double s[13], pr[10], l[3] = {0.0, 0.0, 0.0}, e[6], p[3], v[3], R[9], bg[3], ba[3];
  double tail[ROW_WIDTH - 10];
  int has_lever = args[2] != Py_None, has_rows = args[18] != Py_None;
  if (read_floats(args[0], s, 13, "state") || read_floats(args[1], pr, 10, "prev") ||
      (has_lever && read_floats(args[2], l, 3, "lever")) ||
      read_floats(args[3], e, 6, "errors") || read_floats(args[11], p, 3, "position") ||
      read_floats(args[12], v, 3, "velocity") || read_floats(args[13], R, 9, "rotation") ||
      read_floats(args[14], bg, 3, "gyro_bias") || read_floats(args[15], ba, 3, "accel_bias") ||
      (has_rows && read_floats(args[20], tail, ROW_WIDTH - 10, "tail")))
    return NULL;
  double g_dt = PyFloat_AsDouble(args[4]), dt = PyFloat_AsDouble(args[5]);
  double gdt = PyFloat_AsDouble(args[16]), tol = PyFloat_AsDouble(args[21]);
  double period = PyFloat_AsDouble(args[22]);
  Py_ssize_t acc = PyLong_AsSsize_t(args[7]), gyro = PyLong_AsSsize_t(args[8]);
  Py_ssize_t row = PyLong_AsSsize_t(args[10]), log_row = PyLong_AsSsize_t(args[19]);
  if (PyErr_Occurred()) return NULL;

  /* Every check before any write: an error leaves the buffers and hist as they were. */
  Py_buffer raw, rec, rows;
  if (PyObject_GetBuffer(args[6], &raw, PyBUF_C_CONTIGUOUS) < 0) return NULL;
  PyObject *out = NULL;
  double *w_rec = NULL, *w_row = NULL;
  Py_ssize_t nraw = raw.len / (Py_ssize_t)sizeof(double);
  if (acc + 3 > nraw || gyro + 3 > nraw) {
    PyErr_SetString(PyExc_IndexError, "imu_step: sensordata too short");
    goto release_raw;
  }
  w_rec = doubles(args[9], &rec, row < 0 ? -1 : (row + 1) * RECORD_WIDTH, "record");
  if (w_rec == NULL) goto release_raw;
  if (has_rows) {
    w_row = doubles(args[18], &rows, log_row < 0 ? -1 : (log_row + 1) * ROW_WIDTH, "rows");
    if (w_row == NULL) goto release_rec;
  }

  double now[10], inc[12];
  imu_compute(s, pr, l, e, 1, has_lever, g_dt, dt, now, inc);
  double pn[3], vn[3], Rn[9], dth[3], a[3], body[3], euler[3];
  ins_predict(p, v, R, bg, ba, inc, inc + 3, inc + 6, dt, gdt, pn, vn, Rn, dth, a, body, euler);
  /* _Schedule.advance: the next multiple of the period, less the tolerance. */
  double at = (floor((s[0] + tol) / period) + 1.0) * period - tol;
  /* The estimate: position, Euler angles, body velocity, the rate less the gyro bias. */
  double est[12] = {pn[0],   pn[1],   pn[2],   euler[0],       euler[1],        euler[2],
                    body[0], body[1], body[2], inc[9] - bg[0], inc[10] - bg[1], inc[11] - bg[2]};
  PyObject *parts[10] = {NULL};
  parts[0] = float_tuple(now, 10);
  parts[1] = float_tuple(pn, 3);
  parts[2] = float_tuple(vn, 3);
  parts[3] = float_tuple(Rn, 9);
  parts[4] = float_tuple(dth, 3);
  parts[5] = float_tuple(body, 3);
  parts[6] = float_tuple(euler, 3);
  parts[7] = float_tuple(inc + 9, 3);
  parts[8] = PyFloat_FromDouble(at);
  int ok = 1;
  for (int i = 0; i < 9; i++) ok = ok && parts[i] != NULL;
  PyObject *vectors[3] = {parts[1], parts[6], parts[5]}; /* position, euler, body */
  if (ok) parts[9] = state_of((PyTypeObject *)cls, PyTuple_GET_ITEM(args[0], 0), vectors,
                              est + 9);
  ok = ok && parts[9] != NULL;
  if (ok) ok = append_floats(hist, R, 9) == 0 && append_floats(hist, a, 3) == 0;
  if (ok) out = PyTuple_New(10);
  if (out == NULL) {
    for (int i = 0; i < 10; i++) Py_XDECREF(parts[i]);
    goto release_rows;
  }
  for (int i = 0; i < 10; i++) PyTuple_SET_ITEM(out, i, parts[i]);
  imu_record(s[0], inc, (const double *)raw.buf, acc, gyro, w_rec + RECORD_WIDTH * row);
  if (has_rows) {
    double *w = w_row + ROW_WIDTH * log_row;
    w[0] = s[0];
    for (int i = 0; i < 9; i++) w[1 + i] = est[i];
    for (int i = 0; i < ROW_WIDTH - 10; i++) w[10 + i] = tail[i];
  }
release_rows:
  if (has_rows) PyBuffer_Release(&rows);
release_rec:
  PyBuffer_Release(&rec);
release_raw:
  PyBuffer_Release(&raw);
  return out;
}

/* ---- step: ImuStep.__call__ (uuv_mujoco.mission.imu_step), its attribute traffic in C ---- */

/* The attributes step reads and writes, interned at import. */
enum {
  A_OTHERS_AT, A_AT, A_PREV, A_NEXT_ERR, A_ERR, A_STEPS, A_DT, A_N, A_IMU_N, A_IMU_BUF, A_P,
  A_V, A_R, A_BG, A_BA, A_GDT, A_HIST, A_TAIL, A_DTH, A_NAV, A_RATE, A_PROPAGATE, A_LOG_EKF,
  N_NAMES
};
static const char *const NAMES[N_NAMES] = {
    "_others_at", "at", "_prev", "_next_err", "_err", "_steps", "_dt", "n", "_imu_n",
    "_imu_buf", "_p", "_v", "_R", "_bg", "_ba", "_gdt", "_hist", "_tail", "_dth", "_nav",
    "_rate", "_propagate", "_log_ekf"};
static PyObject *names[N_NAMES];

/* The constants of one ImuStep (ImuStep.context): the objects, then what stays fixed. */
enum {
  C_SUITE, C_IMU, C_F, C_LOOP, C_DUE, C_LEVER, C_G_DT, C_DT, C_SENSORDATA, C_ACC, C_GYRO,
  C_ROWS, C_CAPACITY, C_TOL, C_PERIOD, C_CLS, C_EVERY, C_EVERY12, C_ORTHO, C_RECORD_SIZE,
  N_CONTEXT
};

static int get_double(PyObject *obj, int name, double *out) {
  PyObject *x = PyObject_GetAttr(obj, names[name]);
  if (x == NULL) return -1;
  *out = PyFloat_AsDouble(x);
  Py_DECREF(x);
  return *out == -1.0 && PyErr_Occurred() ? -1 : 0;
}

static int get_ssize(PyObject *obj, int name, Py_ssize_t *out) {
  PyObject *x = PyObject_GetAttr(obj, names[name]);
  if (x == NULL) return -1;
  *out = PyLong_AsSsize_t(x);
  Py_DECREF(x);
  return *out == -1 && PyErr_Occurred() ? -1 : 0;
}

static int set_ssize(PyObject *obj, int name, Py_ssize_t value) {
  PyObject *x = PyLong_FromSsize_t(value);
  if (x == NULL) return -1;
  int rc = PyObject_SetAttr(obj, names[name], x);
  Py_DECREF(x);
  return rc;
}

/* step(context, state[, aiding]) -> the estimate, or None (nothing changed: take the usual
 * path); with aiding, the IMU and the mechanisation only (ImuStep.__call__). */
static PyObject *step(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
  (void)self;
  if (nargs < 2 || nargs > 3 || !PyTuple_Check(args[0]) || PyTuple_GET_SIZE(args[0]) != N_CONTEXT ||
      !PyTuple_Check(args[1]) || PyTuple_GET_SIZE(args[1]) != 13) {
    PyErr_SetString(PyExc_TypeError, "step: expected (context, state[, aiding])");
    return NULL;
  }
  int aiding = nargs == 3 ? PyObject_IsTrue(args[2]) : 0;
  if (aiding < 0) return NULL;
  PyObject *const *c = &PyTuple_GET_ITEM(args[0], 0), *s = args[1];
  PyObject *suite = c[C_SUITE], *imu = c[C_IMU], *f = c[C_F], *loop = c[C_LOOP];
  PyObject *due = c[C_DUE];
  double t = PyFloat_AsDouble(PyTuple_GET_ITEM(s, 0)), others_at, at, fdt;
  double dt = PyFloat_AsDouble(c[C_DT]);
  Py_ssize_t capacity = PyLong_AsSsize_t(c[C_CAPACITY]), every = PyLong_AsSsize_t(c[C_EVERY]);
  Py_ssize_t every12 = PyLong_AsSsize_t(c[C_EVERY12]), ortho = PyLong_AsSsize_t(c[C_ORTHO]);
  Py_ssize_t record_size = PyLong_AsSsize_t(c[C_RECORD_SIZE]), i, steps, n, k;
  if (PyErr_Occurred()) return NULL;
  /* The checks of ImuStep.__call__, in its order. */
  if (get_double(suite, A_OTHERS_AT, &others_at)) return NULL;
  if (!aiding && t >= others_at) Py_RETURN_NONE;
  if (get_double(due, A_AT, &at)) return NULL;
  if (t < at) Py_RETURN_NONE;
  PyObject *prev = NULL, *errors = NULL, *buf = NULL, *in[NARGS] = {NULL}, *out = NULL;
  PyObject *result = NULL;
  prev = PyObject_GetAttr(imu, names[A_PREV]);
  if (prev == NULL) return NULL;
  if (prev == Py_None || get_ssize(imu, A_NEXT_ERR, &i)) goto done;
  errors = PyObject_GetAttr(imu, names[A_ERR]);
  if (errors == NULL) goto done;
  Py_ssize_t n_err = PyObject_Length(errors);
  if (n_err < 0 || i == n_err || get_ssize(f, A_STEPS, &steps)) goto done;
  steps += 1;
  if (steps % ortho == 0 || get_double(f, A_DT, &fdt) || fdt != dt || get_ssize(loop, A_N, &n) ||
      n >= capacity || get_ssize(suite, A_IMU_N, &k))
    goto done;
  buf = PyObject_GetAttr(suite, names[A_IMU_BUF]);
  if (buf == NULL) goto done;
  Py_ssize_t n_buf = PyObject_Length(buf);
  if (n_buf < 0 || (k + 1) * record_size > n_buf) goto done;
  int cov = !aiding && n % every == 0; /* the log reads P: _log_ekf writes the row */

  /* imu_step's arguments (the borrowed ones are increfed too, for one release below). */
  static const int filter_names[7] = {A_P, A_V, A_R, A_BG, A_BA, A_GDT, A_HIST};
  in[3] = PySequence_GetItem(errors, i);
  if (in[3] == NULL) goto done;
  for (int j = 0; j < 7; j++)
    if ((in[11 + j] = PyObject_GetAttr(f, names[filter_names[j]])) == NULL) goto done;
  if ((in[20] = PyObject_GetAttr(loop, names[A_TAIL])) == NULL) goto done;
  if ((in[10] = PyLong_FromSsize_t(k)) == NULL || (in[19] = PyLong_FromSsize_t(n)) == NULL)
    goto done;
  PyObject *fixed[NARGS] = {
      [0] = s, [1] = prev, [2] = c[C_LEVER], [4] = c[C_G_DT], [5] = c[C_DT],
      [6] = c[C_SENSORDATA], [7] = c[C_ACC], [8] = c[C_GYRO], [9] = buf,
      [18] = cov || aiding ? Py_None : c[C_ROWS], [21] = c[C_TOL], [22] = c[C_PERIOD],
      [23] = c[C_CLS]};
  for (int j = 0; j < NARGS; j++)
    if (fixed[j] != NULL) {
      Py_INCREF(fixed[j]);
      in[j] = fixed[j];
    }
  out = imu_step(NULL, in, NARGS);
  if (out == NULL) goto done;
  /* imu._prev, f._p, f._v, f._R, f._dth, body, euler, loop._rate, due.at, est = out */
  PyObject **o = &PyTuple_GET_ITEM(out, 0);
  PyObject *nav = PyTuple_Pack(2, o[5], o[6]);
  if (nav == NULL) goto done;
  int bad = PyObject_SetAttr(imu, names[A_PREV], o[0]) || PyObject_SetAttr(f, names[A_P], o[1]) ||
            PyObject_SetAttr(f, names[A_V], o[2]) || PyObject_SetAttr(f, names[A_R], o[3]) ||
            PyObject_SetAttr(f, names[A_DTH], o[4]) ||
            PyObject_SetAttr(loop, names[A_RATE], o[7]) ||
            PyObject_SetAttr(due, names[A_AT], o[8]) || set_ssize(imu, A_NEXT_ERR, i + 1) ||
            set_ssize(suite, A_IMU_N, k + 1) || set_ssize(f, A_STEPS, steps) ||
            PyObject_SetAttr(f, names[A_NAV], nav);
  Py_DECREF(nav);
  if (bad) goto done;
  if (PyList_Check(in[17]) && PyList_GET_SIZE(in[17]) >= every12) {
    PyObject *r = PyObject_CallMethodNoArgs(f, names[A_PROPAGATE]);
    if (r == NULL) goto done;
    Py_DECREF(r);
  }
  if (aiding) {
    result = o[9];
    Py_INCREF(result);
    goto done;
  }
  if (cov) {
    PyObject *call[4] = {loop, s, f, Py_False};
    result = PyObject_VectorcallMethod(names[A_LOG_EKF], call,
                                       4, NULL);
    goto done;
  }
  if (set_ssize(loop, A_N, n + 1)) goto done;
  result = o[9];
  Py_INCREF(result);
done:
  for (int j = 0; j < NARGS; j++) Py_XDECREF(in[j]);
  Py_XDECREF(out);
  Py_XDECREF(buf);
  Py_XDECREF(errors);
  Py_XDECREF(prev);
  if (result == NULL && !PyErr_Occurred()) Py_RETURN_NONE;
  return result;
}

static PyMethodDef methods[] = {
    {"imu_step", (PyCFunction)(void (*)(void))imu_step, METH_FASTCALL,
     "The navigation loop's IMU-only step (see uuv_mujoco.mission.imu_step)."},
    {"step", (PyCFunction)(void (*)(void))step, METH_FASTCALL,
     "ImuStep.__call__ with its context (see uuv_mujoco.mission.imu_step)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_imu_step", NULL, 0, methods,
                                    NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__imu_step(void) {
  for (int i = 0; i < N_NAMES; i++)
    if (names[i] == NULL && (names[i] = PyUnicode_InternFromString(NAMES[i])) == NULL) return NULL;
  return PyModule_Create(&module);
}
