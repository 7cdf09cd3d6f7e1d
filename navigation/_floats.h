/* Plain floats across the Python boundary, for the small compiled kernels (navigation._ins,
 * uuv_mujoco.sensors._imu): a sequence read into doubles, doubles made a tuple. */
#ifndef UUV_FLOATS_H
#define UUV_FLOATS_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>

/* Reads n floats of a tuple or list (or any sequence) into out; -1 with an exception set. */
static inline int read_floats(PyObject *seq, double *out, Py_ssize_t n, const char *name) {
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

/* A new tuple of n floats; NULL with an exception set. */
static inline PyObject *float_tuple(const double *x, Py_ssize_t n) {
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

/* Appends n floats to a list; -1 with an exception set. */
static inline int append_floats(PyObject *list, const double *x, Py_ssize_t n) {
  for (Py_ssize_t i = 0; i < n; i++) {
    PyObject *f = PyFloat_FromDouble(x[i]);
    if (f == NULL || PyList_Append(list, f) < 0) {
      Py_XDECREF(f);
      return -1;
    }
    Py_DECREF(f);
  }
  return 0;
}

#endif
