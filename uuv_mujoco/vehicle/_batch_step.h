// _batch_step.h: the batch's types, shared by _batch_step.c (the pool, stepping, contacts)
// and _batch_states.c (the state readers).
#ifndef UUV_BATCH_STEP_H
#define UUV_BATCH_STEP_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

#define MAX_SPEED 1e4  // as simulator.MAX_SPEED
enum { NRAW = 14 };    // raw state row: time, qpos[0:7], qvel[0:6] (zero padded)

typedef struct {
  double time;
  int geom1, geom2;
} Contact;

typedef struct {
  mjModel* m;
  mjData* d;
  int nsub;
  int act[3];        // ctrl indices of tau1, tau5, tau6
  Contact* contact;  // contacts of the last step, in Simulator.substep_contacts order
  Py_ssize_t ncontact, capacity;
  int out_of_memory;
} Vehicle;

typedef struct {
  PyObject_HEAD
  int nvehicle, nthread, nworker;
  Vehicle* vehicle;
  PyObject* keep;  // the Python owners of the models and datas, kept alive
  pthread_t* worker;
  pthread_mutex_t lock;
  pthread_cond_t wake, done;
  unsigned long generation;  // bumped once per step; workers wait for a new one
  int busy;                  // workers still on the current step
  int next;                  // next vehicle to take (atomic)
  int stop, threads_ok, closed;
  const double* ctrl;  // (nvehicle, 3) of the current step
  double* out;         // (nvehicle, 3): may have diverged (0/1), warning total, contacts
} Batch;

// A C-contiguous float64 buffer of n values; 0 on success (else a ValueError naming it).
int batch_doubles(PyObject* obj, Py_buffer* view, Py_ssize_t n, int flags, const char* name);

PyObject* Batch_raw_states(Batch* b, PyObject* arg);
PyObject* Batch_states5(Batch* b, PyObject* arg);

#endif
