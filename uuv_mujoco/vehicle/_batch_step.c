// _batch_step: many vehicles' mj_step on a persistent thread pool, without the GIL.
//
// The loop of uuv_mujoco.vehicle.simulator.Simulator.step for each vehicle (write the three
// controls, one mj_step per substep, record the contacts each substep started from), run on
// nthread threads, the caller's included. Every vehicle has its own mjModel and mjData, so a
// vehicle's doubles do not depend on which thread steps it or on the other vehicles.
// After the substeps each vehicle's out row gets: a flag set whenever Simulator.step could
// find its state diverged (the exact checks stay in Python, for the flagged vehicles only), the
// total of its warning counters, and the number of contacts recorded.
//
// No global state: the pool, its threads and every buffer belong to one Batch object.

#include "_batch_step.h"

static int add_contact(Vehicle* v, double time, int geom1, int geom2) {
  if (v->ncontact == v->capacity) {
    Py_ssize_t capacity = v->capacity ? 2 * v->capacity : 64;
    Contact* grown = realloc(v->contact, (size_t)capacity * sizeof(Contact));
    if (grown == NULL) {
      v->out_of_memory = 1;
      return 0;
    }
    v->contact = grown;
    v->capacity = capacity;
  }
  v->contact[v->ncontact++] = (Contact){time, geom1, geom2};
  return 1;
}

// Simulator.step for one vehicle, then the superset of its divergence checks.
static void step_vehicle(Batch* b, int i) {
  Vehicle* v = b->vehicle + i;
  const mjModel* m = v->m;
  mjData* d = v->d;
  const double* ctrl = b->ctrl + 3 * i;
  d->ctrl[v->act[0]] = ctrl[0];
  d->ctrl[v->act[1]] = ctrl[1];
  d->ctrl[v->act[2]] = ctrl[2];
  v->ncontact = 0;
  v->out_of_memory = 0;
  for (int k = 0; k < v->nsub; k++) {
    double t = d->time;
    mj_step(m, d);
    for (int c = 0; c < d->ncon; c++) {  // the contacts of the state this substep started from
      if (!add_contact(v, t, d->contact[c].geom1, d->contact[c].geom2)) {
        break;
      }
    }
  }
  // Simulator.step's sum (left to right, as CPython 3.11 sums floats) and speed bound.
  double sum = 0.0;
  int out_of_bounds = 0;
  for (int j = 0; j < m->nv; j++) {
    sum += d->qvel[j];
    out_of_bounds |= !(d->qvel[j] > -MAX_SPEED && d->qvel[j] < MAX_SPEED);
  }
  double total = d->qpos[0] + d->qpos[1] + d->qpos[2] + sum;
  double warnings = 0.0;
  for (int w = 0; w < mjNWARNING; w++) {
    warnings += d->warning[w].number;
  }
  double* out = b->out + 3 * i;
  out[0] = (!isfinite(total) || out_of_bounds) ? 1.0 : 0.0;
  out[1] = warnings;
  out[2] = (double)v->ncontact;
}

// Take vehicles until none is left; run by the workers and by the caller.
static void drain(Batch* b) {
  for (;;) {
    int i = __atomic_fetch_add(&b->next, 1, __ATOMIC_RELAXED);
    if (i >= b->nvehicle) {
      return;
    }
    step_vehicle(b, i);
  }
}

static void* worker_main(void* arg) {
  Batch* b = arg;
  unsigned long seen = 0;
  pthread_mutex_lock(&b->lock);
  for (;;) {
    while (!b->stop && b->generation == seen) {
      pthread_cond_wait(&b->wake, &b->lock);
    }
    if (b->stop) {
      break;
    }
    seen = b->generation;
    pthread_mutex_unlock(&b->lock);
    drain(b);
    pthread_mutex_lock(&b->lock);
    if (--b->busy == 0) {
      pthread_cond_signal(&b->done);
    }
  }
  pthread_mutex_unlock(&b->lock);
  return NULL;
}

static void stop_workers(Batch* b) {
  if (!b->threads_ok) {
    return;
  }
  pthread_mutex_lock(&b->lock);
  b->stop = 1;
  pthread_cond_broadcast(&b->wake);
  pthread_mutex_unlock(&b->lock);
  for (int k = 0; k < b->nworker; k++) {
    pthread_join(b->worker[k], NULL);
  }
  b->nworker = 0;
}

static void Batch_dealloc(Batch* b) {
  Py_BEGIN_ALLOW_THREADS;
  stop_workers(b);
  Py_END_ALLOW_THREADS;
  if (b->threads_ok) {
    pthread_mutex_destroy(&b->lock);
    pthread_cond_destroy(&b->wake);
    pthread_cond_destroy(&b->done);
  }
  if (b->vehicle) {
    for (int i = 0; i < b->nvehicle; i++) {
      free(b->vehicle[i].contact);
    }
  }
  free(b->vehicle);
  free(b->worker);
  Py_XDECREF(b->keep);
  Py_TYPE(b)->tp_free((PyObject*)b);
}

static void* address(PyObject* item, const char* name) {
  void* p = PyLong_AsVoidPtr(item);
  if (p == NULL && !PyErr_Occurred()) {
    PyErr_Format(PyExc_ValueError, "%s: a null address", name);
  }
  return p;
}

// Batch(models, datas, nsubsteps, actuators, nthread, keep): models and datas are the
// _address ints of MjModel/MjData, actuators (tau1, tau5, tau6) ctrl indices per vehicle.
static int Batch_init(Batch* b, PyObject* args, PyObject* kwds) {
  (void)kwds;
  PyObject *models, *datas, *nsubsteps, *actuators, *keep;
  int nthread;
  if (!PyArg_ParseTuple(args, "OOOOiO", &models, &datas, &nsubsteps, &actuators, &nthread,
                        &keep)) {
    return -1;
  }
  if (b->vehicle != NULL) {
    PyErr_SetString(PyExc_RuntimeError, "Batch is already initialised");
    return -1;
  }
  Py_ssize_t n = PySequence_Size(models);
  if (n < 1 || n > 1 << 30 || PySequence_Size(datas) != n || PySequence_Size(nsubsteps) != n ||
      PySequence_Size(actuators) != n) {
    if (!PyErr_Occurred()) {
      PyErr_SetString(PyExc_ValueError, "models, datas, nsubsteps, actuators: equal lengths >= 1");
    }
    return -1;
  }
  if (nthread < 1) {
    PyErr_SetString(PyExc_ValueError, "nthread must be >= 1");
    return -1;
  }
  b->vehicle = calloc((size_t)n, sizeof(Vehicle));
  if (b->vehicle == NULL) {
    PyErr_NoMemory();
    return -1;
  }
  b->nvehicle = (int)n;
  for (Py_ssize_t i = 0; i < n; i++) {
    Vehicle* v = b->vehicle + i;
    PyObject* item = PySequence_GetItem(models, i);
    v->m = item ? address(item, "models") : NULL;
    Py_XDECREF(item);
    item = PySequence_GetItem(datas, i);
    v->d = item ? address(item, "datas") : NULL;
    Py_XDECREF(item);
    item = PySequence_GetItem(nsubsteps, i);
    v->nsub = item ? (int)PyLong_AsLong(item) : -1;
    Py_XDECREF(item);
    item = PySequence_GetItem(actuators, i);
    int ok = item && PyArg_ParseTuple(item, "iii", v->act, v->act + 1, v->act + 2);
    Py_XDECREF(item);
    if (PyErr_Occurred() || !ok) {
      return -1;
    }
    if (v->nsub < 1 || v->m->nq < 3 || v->m->nv < 1) {
      PyErr_Format(PyExc_ValueError, "vehicle %zd: nsubsteps >= 1, nq >= 3, nv >= 1 expected", i);
      return -1;
    }
    for (int k = 0; k < 3; k++) {
      if (v->act[k] < 0 || v->act[k] >= v->m->nu) {
        PyErr_Format(PyExc_ValueError, "vehicle %zd: actuator %d out of range", i, v->act[k]);
        return -1;
      }
    }
  }
  Py_INCREF(keep);
  b->keep = keep;
  b->nthread = nthread < b->nvehicle ? nthread : b->nvehicle;
  b->worker = calloc((size_t)b->nthread, sizeof(pthread_t));
  if (b->worker == NULL) {
    PyErr_NoMemory();
    return -1;
  }
  if (pthread_mutex_init(&b->lock, NULL) || pthread_cond_init(&b->wake, NULL) ||
      pthread_cond_init(&b->done, NULL)) {
    PyErr_SetString(PyExc_OSError, "cannot initialise the pool's mutex");
    return -1;
  }
  b->threads_ok = 1;
  for (int k = 0; k < b->nthread - 1; k++) {
    if (pthread_create(b->worker + k, NULL, worker_main, b)) {
      PyErr_SetString(PyExc_OSError, "cannot start a pool thread");
      return -1;
    }
    b->nworker++;
  }
  return 0;
}

int batch_doubles(PyObject* obj, Py_buffer* view, Py_ssize_t n, int flags, const char* name) {
  if (PyObject_GetBuffer(obj, view, flags | PyBUF_C_CONTIGUOUS | PyBUF_FORMAT)) {
    return -1;
  }
  if (strcmp(view->format, "d") != 0 || view->len != n * (Py_ssize_t)sizeof(double)) {
    PyErr_Format(PyExc_ValueError, "%s: a C-contiguous float64 buffer of %zd values", name, n);
    PyBuffer_Release(view);
    return -1;
  }
  return 0;
}

// step(ctrl (n, 3), out (n, 3)[, totals (n,)]): one control period of every vehicle.
// Returns how many vehicles the caller must look at: flagged, with contacts, or (totals
// given) with a warning total other than totals[i].
static PyObject* Batch_step(Batch* b, PyObject* const* args, Py_ssize_t nargs) {
  if (nargs != 2 && nargs != 3) {
    PyErr_SetString(PyExc_TypeError, "step(ctrl, out[, totals])");
    return NULL;
  }
  if (b->vehicle == NULL || b->closed) {
    PyErr_SetString(PyExc_RuntimeError, "the batch is closed");
    return NULL;
  }
  Py_buffer ctrl, out;
  if (batch_doubles(args[0], &ctrl, 3 * (Py_ssize_t)b->nvehicle, 0, "ctrl")) {
    return NULL;
  }
  if (batch_doubles(args[1], &out, 3 * (Py_ssize_t)b->nvehicle, PyBUF_WRITABLE, "out")) {
    PyBuffer_Release(&ctrl);
    return NULL;
  }
  b->ctrl = (const double*)ctrl.buf;
  b->out = out.buf;
  Py_buffer totals = {0};
  if (nargs == 3 && batch_doubles(args[2], &totals, (Py_ssize_t)b->nvehicle, 0, "totals")) {
    PyBuffer_Release(&ctrl);
    PyBuffer_Release(&out);
    return NULL;
  }
  Py_BEGIN_ALLOW_THREADS;
  pthread_mutex_lock(&b->lock);
  b->next = 0;
  b->busy = b->nworker;
  b->generation++;
  pthread_cond_broadcast(&b->wake);
  pthread_mutex_unlock(&b->lock);
  drain(b);
  pthread_mutex_lock(&b->lock);
  while (b->busy > 0) {
    pthread_cond_wait(&b->done, &b->lock);
  }
  pthread_mutex_unlock(&b->lock);
  Py_END_ALLOW_THREADS;
  long look = 0;
  const double* row = b->out;
  const double* total = totals.obj != NULL ? totals.buf : NULL;
  for (int i = 0; i < b->nvehicle; i++, row += 3) {
    look += row[0] != 0.0 || row[2] != 0.0 || (total != NULL && row[1] != total[i]);
  }
  PyBuffer_Release(&ctrl);
  PyBuffer_Release(&out);
  if (totals.obj != NULL) {
    PyBuffer_Release(&totals);
  }
  for (int i = 0; i < b->nvehicle; i++) {
    if (b->vehicle[i].out_of_memory) {
      return PyErr_NoMemory();
    }
  }
  return PyLong_FromLong(look);
}

static int vehicle_index(Batch* b, PyObject* arg, int* i) {
  long k = PyLong_AsLong(arg);
  if (k == -1 && PyErr_Occurred()) {
    return -1;
  }
  if (b->vehicle == NULL || k < 0 || k >= b->nvehicle) {
    PyErr_Format(PyExc_IndexError, "vehicle %ld out of range", k);
    return -1;
  }
  *i = (int)k;
  return 0;
}

// contacts(i): [(time, geom1, geom2), ...] of vehicle i's last step.
static PyObject* Batch_contacts(Batch* b, PyObject* arg) {
  int i;
  if (vehicle_index(b, arg, &i)) {
    return NULL;
  }
  const Vehicle* v = b->vehicle + i;
  PyObject* list = PyList_New(v->ncontact);
  if (list == NULL) {
    return NULL;
  }
  for (Py_ssize_t c = 0; c < v->ncontact; c++) {
    const Contact* k = v->contact + c;
    PyObject* item = Py_BuildValue("(dii)", k->time, k->geom1, k->geom2);
    if (item == NULL) {
      Py_DECREF(list);
      return NULL;
    }
    PyList_SET_ITEM(list, c, item);
  }
  return list;
}

// close(): join the pool's threads; step() refuses afterwards.
static PyObject* Batch_close(Batch* b, PyObject* unused) {
  (void)unused;
  Py_BEGIN_ALLOW_THREADS;
  stop_workers(b);
  Py_END_ALLOW_THREADS;
  b->closed = 1;
  Py_RETURN_NONE;
}

static PyObject* Batch_nthread(Batch* b, void* closure) {
  (void)closure;
  return PyLong_FromLong(b->nthread);
}

static PyMethodDef Batch_methods[] = {
    {"step", (PyCFunction)(void (*)(void))Batch_step, METH_FASTCALL,
     "step(ctrl, out[, totals]): one control period of every vehicle, GIL released; "
     "the count of vehicles to look at."},
    {"contacts", (PyCFunction)Batch_contacts, METH_O, "Vehicle i's (time, geom1, geom2) list."},
    {"raw_states", (PyCFunction)Batch_raw_states, METH_O, "Fill (n, 14) time, qpos, qvel."},
    {"states5", (PyCFunction)Batch_states5, METH_O, "Fill (n, 13) 5-DOF Simulator.state rows."},
    {"close", (PyCFunction)Batch_close, METH_NOARGS, "Join the pool's threads."},
    {NULL, NULL, 0, NULL},
};

static PyGetSetDef Batch_getset[] = {
    {"nthread", (getter)Batch_nthread, NULL, "threads stepping, the caller's included", NULL},
    {NULL, NULL, NULL, NULL, NULL},
};

static PyTypeObject BatchType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "uuv_mujoco.vehicle._batch_step.Batch",
    .tp_basicsize = sizeof(Batch),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Vehicles stepped together on a persistent thread pool.",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Batch_init,
    .tp_dealloc = (destructor)Batch_dealloc,
    .tp_methods = Batch_methods,
    .tp_getset = Batch_getset,
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_batch_step", NULL, 0, NULL,
                                    NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__batch_step(void) {
  if (PyType_Ready(&BatchType) < 0) {
    return NULL;
  }
  PyObject* mod = PyModule_Create(&module);
  if (mod == NULL) {
    return NULL;
  }
  Py_INCREF(&BatchType);
  if (PyModule_AddObject(mod, "Batch", (PyObject*)&BatchType) < 0) {
    Py_DECREF(&BatchType);
    Py_DECREF(mod);
    return NULL;
  }
  return mod;
}
