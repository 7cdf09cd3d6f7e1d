// uuv.fossen: a Fossen-form vehicle's hydrodynamics as a MuJoCo passive-force plugin.
//
// A C port of the force terms of FossenVehicle (uuv_mujoco/vehicle/fossen.py, the oracle):
// buoyancy, the added mass and its Coriolis (C_A, with named terms dropped), linear (fading)
// and quadratic damping, hull lift and drag, strip-theory cross-flow drag, fins and a
// propeller. MuJoCo itself carries the rigid body (mass, inertia about the CG, gravity,
// C_RB). Built with -ffp-contract=off like hydrodynamics.c.
//
// Everything comes from the model: <prefix>* numerics (FRD body axes, about the body origin
// CO), the <plugin> config (fin and propeller actuator names), the actuators' activations
// (fin deflection in rad, shaft speed in rpm), the hull's joint, mass matrix and gravity.
// Plugin state (3 per instance, per MjData): the current NED [m/s], as uuv.hydrodynamics'
// first three; config key current ("0 0 0") sets it at reset. The forces see the velocity
// relative to the water (irrotational: nu_r = nu - [R^T v_c, 0]).
//
// Added mass, exactly: MuJoCo carries what it can represent (isotropic translational
// armature, rotational added inertia lumped into the body's inertia, rotational armature);
// the plugin adds the Coriolis terms of the full M_A and removes those MuJoCo already has,
// and applies the remainder A' = M_A - M_carried as -A' nu_dot with nu_dot from
// (M + A') nu_dot = tau_0 + M c, solved per stage from the state and the forces known there
// (bias, passive, this plugin's; not contacts, other actuators or xfrc_applied).

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

#include "fossen.h"

static const char* const kAttributes[] = {"numeric_prefix", "fins", "propeller", "current"};

enum { NSTATE = 3 };  // the current, NED [m/s] (as uuv.hydrodynamics' first three)

int uuv_fossen_built_version(void) { return mjVERSION_HEADER; }

static const char* config(const mjModel* m, int instance, const char* key, const char* dflt) {
  const char* v = mj_getPluginConfig(m, instance, key);
  return (v && v[0]) ? v : dflt;
}

// Numeric <prefix><name> of the given size (any size if size < 0), or NULL (with a warning
// unless optional).
static const mjtNum* numeric(const mjModel* m, const char* prefix, const char* name, int size,
                             int optional, int* found_size) {
  char full[256];
  snprintf(full, sizeof(full), "%s%s", prefix, name);
  int id = mj_name2id(m, mjOBJ_NUMERIC, full);
  if (id < 0) {
    if (!optional) {
      mju_warning(PLUGIN_NAME ": the model has no numeric '%s'", full);
    }
    return NULL;
  }
  if (size >= 0 && m->numeric_size[id] != size) {
    mju_warning(PLUGIN_NAME ": numeric '%s' has size %d, expected %d", full, m->numeric_size[id],
                size);
    return NULL;
  }
  const mjtNum* data = m->numeric_data + m->numeric_adr[id];
  for (int k = 0; k < m->numeric_size[id]; k++) {
    if (!isfinite(data[k])) {
      mju_warning(PLUGIN_NAME ": numeric '%s'[%d] = %g is not a finite number", full, k, data[k]);
      return NULL;
    }
  }
  if (found_size) {
    *found_size = m->numeric_size[id];
  }
  return data;
}

// Exactly three numbers separated by white space; 1 on success (as in hydrodynamics.c).
static int parse_vec3(const char* text, mjtNum out[3]) {
  char* end = (char*)text;
  for (int k = 0; k < 3; k++) {
    const char* start = end;
    out[k] = strtod(start, &end);
    if (end == start || !isfinite(out[k])) {  // strtod takes "nan" and "inf"
      return 0;
    }
  }
  while (*end == ' ' || *end == '\t' || *end == '\n') {
    end++;
  }
  return *end == 0;
}

static int is_unit(const mjtNum* v) {
  return fabs(sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) - 1.0) < 1e-9;
}

// The actuator named <attach><name> with one activation; its id, or -1 (with a warning).
static int find_actuator(const mjModel* m, const char* attach, const char* name, int* limited,
                         mjtNum* lo, mjtNum* hi) {
  char full[256];
  snprintf(full, sizeof(full), "%s%s", attach, name);
  int id = mj_name2id(m, mjOBJ_ACTUATOR, full);
  if (id < 0 || m->actuator_actnum[id] < 1) {
    mju_warning(PLUGIN_NAME ": needs an actuator '%s' with an activation (dyntype filter)", full);
    return -1;
  }
  *limited = m->actuator_actlimited[id];
  *lo = m->actuator_actrange[2 * id];
  *hi = m->actuator_actrange[2 * id + 1];
  return id;
}

static int setup_fin(const mjModel* m, const char* prefix, const char* attach, const char* name,
                     FinData* f) {
  char key[160];
  snprintf(key, sizeof(key), "fin_%s", name);
  const mjtNum* v = numeric(m, prefix, key, FIN_SIZE, 0, NULL);
  if (!v) {
    return -1;
  }
  f->area = v[0];
  f->lift_slope = v[1];
  f->drag = v[2];
  for (int k = 0; k < 3; k++) {
    f->pos[k] = v[3 + k];
    f->lift[k] = v[6 + k];
    f->span[k] = v[9 + k];
  }
  f->stall = v[12];
  if (!(f->area > 0) || f->lift_slope < 0 || f->drag < 0 || f->stall < 0) {
    mju_warning(PLUGIN_NAME ": fin '%s': area must be > 0 (got %g), lift slope, drag and stall "
                            "angle >= 0 (got %g, %g, %g)",
                name, f->area, f->lift_slope, f->drag, f->stall);
    return -1;
  }
  if (!is_unit(f->lift) || !is_unit(f->span)) {
    mju_warning(PLUGIN_NAME ": fin '%s': the lift and span axes must be unit vectors", name);
    return -1;
  }
  f->act = find_actuator(m, attach, name, &f->limited, &f->lo, &f->hi);
  return f->act < 0 ? -1 : 0;
}

// The body this instance is attached to, with one free joint; -1 (with a warning) if not.
static int find_body(const mjModel* m, int instance) {
  int body = -1;
  for (int b = 0; b < m->nbody; b++) {
    if (m->body_plugin[b] == instance) {
      if (body >= 0) {
        mju_warning(PLUGIN_NAME ": instance %d is attached to more than one body", instance);
        return -1;
      }
      body = b;
    }
  }
  if (body < 0) {
    mju_warning(PLUGIN_NAME ": instance %d is not attached to a body", instance);
    return -1;
  }
  int j0 = m->body_jntadr[body];
  if (m->body_jntnum[body] != 1 || m->jnt_type[j0] != mjJNT_FREE) {
    mju_warning(PLUGIN_NAME ": the hull needs exactly one free joint");
    return -1;
  }
  const mjtNum* iq = m->body_iquat + 4 * body;
  if (fabs(iq[1]) > 1e-12 || fabs(iq[2]) > 1e-12 || fabs(iq[3]) > 1e-12) {
    mju_warning(PLUGIN_NAME ": the hull's inertia must be diagonal in the body axes");
    return -1;
  }
  return body;
}

// Added mass: M_A, the dropped C_A pairs, and A' = M_A - what MuJoCo carries.
static int setup_added_mass(const mjModel* m, const char* prefix, int body, Fossen* h) {
  const mjtNum* added = numeric(m, prefix, "added_mass", 36, 0, NULL);
  const mjtNum* lumped = numeric(m, prefix, "lumped_inertia", 3, 0, NULL);
  if (!added || !lumped) {
    return -1;
  }
  for (int i = 0; i < 6; i++) {
    for (int j = 0; j < 6; j++) {
      if (fabs(added[6 * i + j] - added[6 * j + i]) > 1e-9 * (1 + fabs(added[6 * i + j]))) {
        mju_warning(PLUGIN_NAME ": %sadded_mass must be symmetric", prefix);
        return -1;
      }
      h->added[6 * i + j] = added[6 * i + j];
      h->keep[6 * i + j] = 1;
    }
  }
  int ndrop = 0;
  const mjtNum* drop = numeric(m, prefix, "added_coriolis_dropped", -1, 1, &ndrop);
  if (drop && ndrop % 2) {
    mju_warning(PLUGIN_NAME ": %sadded_coriolis_dropped must be pairs of indices 0..5", prefix);
    return -1;
  }
  for (int k = 0; drop && k < ndrop; k += 2) {
    int i = (int)drop[k], j = (int)drop[k + 1];
    if (i != drop[k] || j != drop[k + 1] || i < 0 || i > 5 || j < 0 || j > 5) {
      mju_warning(PLUGIN_NAME ": %sadded_coriolis_dropped must be pairs of indices 0..5", prefix);
      return -1;
    }
    h->keep[6 * i + j] = h->keep[6 * j + i] = 0;
  }
  const mjtNum* arm = m->dof_armature + h->vadr;
  h->iso = arm[0];
  if (arm[1] != arm[0] || arm[2] != arm[0]) {
    mju_warning(PLUGIN_NAME ": the translational armature must be one value (isotropic); found "
                            "%g %g %g",
                arm[0], arm[1], arm[2]);
    return -1;
  }
  mjtNum carried[6] = {h->iso, h->iso, h->iso, 0, 0, 0};
  for (int k = 0; k < 3; k++) {
    h->lumped[k] = lumped[k];
    carried[3 + k] = lumped[k] + arm[3 + k];
    if (!(m->body_inertia[3 * body + k] - lumped[k] > 0)) {
      mju_warning(PLUGIN_NAME ": the hull's inertia[%d] = %g must hold the rigid inertia plus "
                              "%slumped_inertia[%d] = %g",
                  k, m->body_inertia[3 * body + k], prefix, k, lumped[k]);
      return -1;
    }
  }
  // FRD -> FLU: T = diag(1, -1, -1, 1, -1, -1), so A'_flu[i][j] = t_i t_j A'_frd[i][j].
  static const mjtNum t[6] = {1, -1, -1, 1, -1, -1};
  for (int i = 0; i < 6; i++) {
    for (int j = 0; j < 6; j++) {
      mjtNum rest = h->added[6 * i + j] - (i == j ? carried[i] : 0);
      h->rest_flu[6 * i + j] = t[i] * t[j] * rest;
    }
  }
  return 0;
}

static int setup_hull(const mjModel* m, const char* prefix, Fossen* h) {
  const mjtNum* rho = numeric(m, prefix, "rho", 1, 0, NULL);
  const mjtNum* volume = numeric(m, prefix, "volume", 1, 0, NULL);
  const mjtNum* r_cb = numeric(m, prefix, "r_cb", 3, 0, NULL);
  const mjtNum* lin = numeric(m, prefix, "damping_linear", 6, 0, NULL);
  const mjtNum* fade = numeric(m, prefix, "damping_linear_fade", 6, 0, NULL);
  const mjtNum* quad = numeric(m, prefix, "damping_quadratic", 6, 0, NULL);
  const mjtNum* hull = numeric(m, prefix, "hull", 5, 0, NULL);
  const mjtNum* cross = numeric(m, prefix, "crossflow", 3, 0, NULL);
  if (!rho || !volume || !r_cb || !lin || !fade || !quad || !hull || !cross) {
    return -1;
  }
  h->rho = rho[0];
  h->volume = volume[0];
  if (!(h->rho > 0)) {
    mju_warning(PLUGIN_NAME ": %srho = %g must be > 0 (water density, kg/m^3)", prefix, h->rho);
    return -1;
  }
  if (h->volume < 0) {
    mju_warning(PLUGIN_NAME ": %svolume = %g must be >= 0 (displaced volume, m^3)", prefix,
                h->volume);
    return -1;
  }
  for (int k = 0; k < 3; k++) {
    h->r_cb[k] = r_cb[k];
  }
  for (int k = 0; k < 6; k++) {
    if (lin[k] < 0 || fade[k] < 0 || quad[k] < 0) {
      mju_warning(PLUGIN_NAME ": damping coefficients must be >= 0");
      return -1;
    }
    h->lin[k] = lin[k];
    h->fade[k] = fade[k];
    h->quad[k] = quad[k];
  }
  h->length = hull[0];
  h->diameter = hull[1];
  h->area = hull[2];
  h->cd0 = hull[3];
  h->oswald = hull[4];
  h->cd_sway = cross[0];
  h->cd_heave = cross[1];
  h->strips = (int)cross[2];
  if (!(h->length > 0) || !(h->diameter > 0) || !(h->area >= 0) || h->cd0 < 0 ||
      !(h->oswald > 0) || h->cd_sway < 0 || h->cd_heave < 0 || h->strips < 1 ||
      h->strips != cross[2]) {
    mju_warning(PLUGIN_NAME ": %shull (length, diameter > 0, area >= 0, cd0 >= 0, oswald > 0) or "
                            "%scrossflow (cd sway, cd heave >= 0, strips >= 1) out of range",
                prefix, prefix);
    return -1;
  }
  h->aspect = h->area > 0 ? h->diameter * h->diameter / h->area : 0;  // area 0: no hull lift
  h->cl_alpha = mjPI * h->aspect / (1 + sqrt(1 + (h->aspect / 2) * (h->aspect / 2)));
  return 0;
}

static int setup(const mjModel* m, int instance, Fossen* h) {
  int body = find_body(m, instance);
  if (body < 0) {
    return -1;
  }
  int j0 = m->body_jntadr[body];
  h->qadr = m->jnt_qposadr[j0];
  h->vadr = m->jnt_dofadr[j0];
  // Rigid: no body below the hull has a joint, so its block of M is constant in body axes.
  h->rigid = 1;
  h->leaf = 1;
  h->body = body;
  for (int b = body + 1; b < m->nbody; b++) {
    int a = m->body_parentid[b];
    while (a > body) {
      a = m->body_parentid[a];
    }
    if (a == body) {
      h->leaf = 0;
      h->rigid = h->rigid && m->body_jntnum[b] == 0;
    }
  }
  h->cached = 0;

  const char* cur = config(m, instance, "current", "0 0 0");
  if (!parse_vec3(cur, h->current)) {
    mju_warning(PLUGIN_NAME ": current='%s', expected three finite numbers (NED, m/s)", cur);
    return -1;
  }

  // A vehicle attached with an MjSpec prefix (instance "<p>fossen") finds its own numerics
  // and actuators by default: "<p>fossen_*", "<p>rudder".
  char attach[128] = "", dflt_prefix[160];
  const char* iname = mj_id2name(m, mjOBJ_PLUGIN, instance);
  size_t n = iname ? strlen(iname) : 0, k = strlen("fossen");
  if (n >= k && n - k < sizeof(attach) && !strcmp(iname + n - k, "fossen")) {
    memcpy(attach, iname, n - k);
    attach[n - k] = 0;
  }
  snprintf(dflt_prefix, sizeof(dflt_prefix), "%sfossen_", attach);
  const char* prefix = config(m, instance, "numeric_prefix", dflt_prefix);
  if (setup_hull(m, prefix, h) < 0 || setup_added_mass(m, prefix, body, h) < 0) {
    return -1;
  }

  // The fin names, split on white space (not strtok: it keeps global state).
  const char* fins = config(m, instance, "fins", "");
  h->nfin = 0;
  for (fins += strspn(fins, " \t\n"); *fins; fins += strspn(fins, " \t\n")) {
    char name[128];
    size_t len = strcspn(fins, " \t\n");
    snprintf(name, sizeof(name), "%.*s", (int)len, fins);
    fins += len;
    if (h->nfin == MAXFIN) {
      mju_warning(PLUGIN_NAME ": at most %d fins", MAXFIN);
      return -1;
    }
    if (setup_fin(m, prefix, attach, name, h->fin + h->nfin) < 0) {
      return -1;
    }
    h->nfin++;
  }

  const char* prop = config(m, instance, "propeller", "propeller");
  h->prop_act = -1;
  if (strcmp(prop, "none")) {
    const mjtNum* p = numeric(m, prefix, "propeller", PROP_SIZE, 0, NULL);
    if (!p) {
      return -1;
    }
    for (int k = 0; k < PROP_SIZE; k++) {
      h->prop[k] = p[k];
    }
    if (!(p[0] > 0) || !(p[5] > 0) || p[6] < 0 || p[7] < 0) {
      mju_warning(PLUGIN_NAME ": %spropeller: diameter and j_max must be > 0, wake fraction "
                              "and thrust deduction >= 0",
                  prefix);
      return -1;
    }
    h->prop_act = find_actuator(m, attach, prop, &h->prop_limited, &h->prop_lo, &h->prop_hi);
    if (h->prop_act < 0) {
      return -1;
    }
  }
  return 0;
}

static void fossen_compute(const mjModel* m, mjData* d, int instance, int capability) {
  (void)capability;
  const mjtNum* current = d->plugin_state + m->plugin_stateadr[instance];
  uuv_fossen_compute((Fossen*)d->plugin_data[instance], m, d, current);
}

static int fossen_nstate(const mjModel* m, int instance) {
  (void)m;
  (void)instance;
  return NSTATE;
}

static int fossen_init(const mjModel* m, mjData* d, int instance) {
  Fossen* h = calloc(1, sizeof(Fossen));
  if (!h) {
    mju_warning(PLUGIN_NAME ": out of memory");
    return -1;
  }
  if (setup(m, instance, h) < 0) {
    free(h);
    return -1;
  }
  d->plugin_data[instance] = (uintptr_t)h;
  return 0;
}

static void fossen_destroy(mjData* d, int instance) {
  free((Fossen*)d->plugin_data[instance]);
  d->plugin_data[instance] = 0;
}

static void fossen_copy(mjData* dest, const mjModel* m, const mjData* src, int instance) {
  (void)m;
  const Fossen* from = (const Fossen*)src->plugin_data[instance];
  Fossen* to = (Fossen*)dest->plugin_data[instance];
  if (!to) {
    to = malloc(sizeof(Fossen));
    if (!to) {
      mju_error(PLUGIN_NAME ": out of memory");
      return;
    }
    dest->plugin_data[instance] = (uintptr_t)to;
  }
  memcpy(to, from, sizeof(Fossen));
}

static void fossen_reset(const mjModel* m, mjtNum* state, void* data, int instance) {
  (void)m;
  (void)instance;
  Fossen* h = (Fossen*)data;
  for (int k = 0; k < NSTATE; k++) {
    state[k] = h ? h->current[k] : 0;
  }
  if (h) {
    h->cached = 0;  // the model may have changed since: M_b again at the next stage
  }
}

mjPLUGIN_LIB_INIT(uuv_fossen) {
  if (mj_version() != mjVERSION_HEADER) {
    mju_warning(PLUGIN_NAME ": built for MuJoCo %d but loaded into %d; not registered",
                mjVERSION_HEADER, mj_version());
    return;
  }
  mjpPlugin plugin;
  mjp_defaultPlugin(&plugin);
  plugin.name = PLUGIN_NAME;
  plugin.capabilityflags = mjPLUGIN_PASSIVE;
  plugin.nattribute = sizeof(kAttributes) / sizeof(kAttributes[0]);
  plugin.attributes = kAttributes;
  plugin.nstate = fossen_nstate;
  plugin.init = fossen_init;
  plugin.destroy = fossen_destroy;
  plugin.copy = fossen_copy;
  plugin.reset = fossen_reset;
  plugin.compute = fossen_compute;
  mjp_registerPlugin(&plugin);
}
