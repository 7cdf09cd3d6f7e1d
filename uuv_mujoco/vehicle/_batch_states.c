// _batch_states.c: the batch's state readers (raw rows, and Simulator.state of 5-DOF
// vehicles), beside the stepping in _batch_step.c.

#include "_batch_step.h"

// raw_states(out (n, 14)): time, qpos[0:7], qvel[0:6] of every vehicle, zero padded.
PyObject* Batch_raw_states(Batch* b, PyObject* arg) {
  Py_buffer out;
  if (b->vehicle == NULL) {
    PyErr_SetString(PyExc_RuntimeError, "Batch is not initialised");
    return NULL;
  }
  if (batch_doubles(arg, &out, NRAW * (Py_ssize_t)b->nvehicle, PyBUF_WRITABLE, "out")) {
    return NULL;
  }
  double* row = out.buf;
  for (int i = 0; i < b->nvehicle; i++, row += NRAW) {
    const mjModel* m = b->vehicle[i].m;
    const mjData* d = b->vehicle[i].d;
    int nq = m->nq < 7 ? m->nq : 7, nv = m->nv < 6 ? m->nv : 6;
    memset(row, 0, NRAW * sizeof(double));
    row[0] = d->time;
    memcpy(row + 1, d->qpos, (size_t)nq * sizeof(double));
    memcpy(row + 8, d->qvel, (size_t)nv * sizeof(double));
  }
  PyBuffer_Release(&out);
  Py_RETURN_NONE;
}

// states5(out (n, 13)): Simulator.state of 5-DOF vehicles (qpos x, y, z, psi, theta), the
// arithmetic of batch._states_5dof in its order (-ffp-contract=off, libm's sin and cos).
PyObject* Batch_states5(Batch* b, PyObject* arg) {
  Py_buffer out;
  if (b->vehicle == NULL) {
    PyErr_SetString(PyExc_RuntimeError, "Batch is not initialised");
    return NULL;
  }
  for (int i = 0; i < b->nvehicle; i++) {
    if (b->vehicle[i].m->nq != 5 || b->vehicle[i].m->nv != 5) {
      PyErr_Format(PyExc_ValueError, "states5: vehicle %d is not 5-DOF", i);
      return NULL;
    }
  }
  if (batch_doubles(arg, &out, 13 * (Py_ssize_t)b->nvehicle, PyBUF_WRITABLE, "out")) {
    return NULL;
  }
  double* row = out.buf;
  for (int i = 0; i < b->nvehicle; i++, row += 13) {
    const mjData* d = b->vehicle[i].d;
    const double *q = d->qpos, *qd = d->qvel;
    double ct = cos(q[4]), st = sin(q[4]), cp = cos(q[3]), sp = sin(q[3]);
    double xd = qd[0], yd = qd[1], zd = qd[2], psid = qd[3];
    row[0] = d->time;
    row[1] = q[0];
    row[2] = q[1];
    row[3] = q[2];
    row[4] = 0.0;
    row[5] = q[4];
    row[6] = q[3];
    row[7] = cp * ct * xd + sp * ct * yd - st * zd;
    row[8] = -sp * xd + cp * yd;
    row[9] = cp * st * xd + sp * st * yd + ct * zd;
    row[10] = -st * psid;
    row[11] = qd[4];
    row[12] = ct * psid;
  }
  PyBuffer_Release(&out);
  Py_RETURN_NONE;
}
