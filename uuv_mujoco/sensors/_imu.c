/* The IMU's increments from two true states, compiled: the same arithmetic, in the same
 * order, as uuv_mujoco.sensors.imu_increment.increment_python (its oracle), so that the two
 * agree to the bit (built with -ffp-contract=off). No state of its own. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

#include "_floats.h" /* navigation/_floats.h */
#include "_imu_increment.h" /* imu_compute, imu_record */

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
  imu_compute(s, pr, l, e, has_prev, has_lever, g_dt, dt, now, out);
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
  imu_compute(s, pr, l, e, 1, has_lever, g_dt, dt, now, out);
  imu_record(s[0], out, (const double *)raw.buf, acc, gyro, (double *)rec.buf + 19 * row);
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
