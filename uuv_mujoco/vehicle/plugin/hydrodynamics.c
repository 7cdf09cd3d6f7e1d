// uuv.hydrodynamics: the UUV's hydrodynamic forces as a MuJoCo passive-force plugin.
//
// A C port of make_kernel_5dof and make_kernel_6dof (uuv_mujoco/vehicle/kernels.py, the
// oracle). Every expression keeps the Python operation order so that, built with
// -ffp-contract=off, the doubles are identical to the Python kernels'.
// Coefficients come from the model only: <prefix>* numerics, the hull's mass and inertia,
// the translational armature, and gravity (buoyancy rho V |g|, so neutral in any scene).
//
// Plugin state (6 per instance): current NED [m/s], external force body FRD [N].

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

#define PLUGIN_NAME "uuv.hydrodynamics"

enum { NSTATE = 6 };

static const char* const kAttributes[] = {"restoring", "numeric_prefix", "surge_actuator",
                                          "current"};

typedef struct {
  int dof;         // 5: slides north/east/down + hinges yaw/pitch; 6: free joint
  int qadr, vadr;  // qpos/qvel address of the body's first joint
  int surge;       // surge actuator id, -1 if unused (gain[0] == 0)
  mjtNum current[3];
  mjtNum aniso[3], gain[3], m_iso;
  mjtNum lin[6], quad[6];
  mjtNum buoyancy, bg, net_down;
} Hydro;

int uuv_hydrodynamics_built_version(void) { return mjVERSION_HEADER; }

static const char* config(const mjModel* m, int instance, const char* key, const char* dflt) {
  const char* v = mj_getPluginConfig(m, instance, key);
  return (v && v[0]) ? v : dflt;
}

// Numeric <prefix><name> of the given size, or NULL (with a warning).
static const mjtNum* numeric(const mjModel* m, const char* prefix, const char* name, int size) {
  char full[256];
  snprintf(full, sizeof(full), "%s%s", prefix, name);
  int id = mj_name2id(m, mjOBJ_NUMERIC, full);
  if (id < 0) {
    mju_warning(PLUGIN_NAME ": the model has no numeric '%s'", full);
    return NULL;
  }
  if (m->numeric_size[id] != size) {
    mju_warning(PLUGIN_NAME ": numeric '%s' has size %d, expected %d", full, m->numeric_size[id],
                size);
    return NULL;
  }
  const mjtNum* data = m->numeric_data + m->numeric_adr[id];
  for (int k = 0; k < size; k++) {
    if (!isfinite(data[k])) {
      mju_warning(PLUGIN_NAME ": numeric '%s'[%d] = %g is not a finite number", full, k, data[k]);
      return NULL;
    }
  }
  return data;
}

static int is_vec(const mjtNum* v, mjtNum x, mjtNum y, mjtNum z) {
  return fabs(v[0] - x) < 1e-12 && fabs(v[1] - y) < 1e-12 && fabs(v[2] - z) < 1e-12;
}

// Exactly three numbers separated by white space; 1 on success.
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

// Joint j is of the given type and axis, anchored at the body origin, at qpos/qvel adr k.
static int joint_is(const mjModel* m, int j, int type, const mjtNum axis[3], int k) {
  int j0 = j - k;
  return m->jnt_type[j] == type && is_vec(m->jnt_axis + 3 * j, axis[0], axis[1], axis[2]) &&
         is_vec(m->jnt_pos + 3 * j, 0, 0, 0) && m->jnt_qposadr[j] == m->jnt_qposadr[j0] + k &&
         m->jnt_dofadr[j] == m->jnt_dofadr[j0] + k;
}

// 5 or 6 from the hull's joints, or 0 (with a warning).
static int detect_dof(const mjModel* m, int body) {
  static const int types[5] = {mjJNT_SLIDE, mjJNT_SLIDE, mjJNT_SLIDE, mjJNT_HINGE, mjJNT_HINGE};
  static const mjtNum axes[5][3] = {{1, 0, 0}, {0, -1, 0}, {0, 0, -1}, {0, 0, -1}, {0, -1, 0}};
  static const char* const names[4] = {"free", "ball", "slide", "hinge"};
  int n = m->body_jntnum[body], j0 = m->body_jntadr[body];
  if (n == 1 && m->jnt_type[j0] == mjJNT_FREE) {
    return 6;
  }
  int ok = (n == 5);
  for (int k = 0; ok && k < 5; k++) {
    ok = joint_is(m, j0 + k, types[k], axes[k], k);
  }
  if (!ok) {
    char found[128] = "";
    for (int k = 0; k < n && k < 8; k++) {
      int t = m->jnt_type[j0 + k];
      strncat(found, k ? ", " : "", sizeof(found) - strlen(found) - 1);
      strncat(found, (t >= 0 && t < 4) ? names[t] : "?", sizeof(found) - strlen(found) - 1);
    }
    mju_warning(PLUGIN_NAME ": the hull needs one free joint, or slides north/east/down then "
                            "hinges yaw/pitch (NED axes, anchored at the origin); found %d "
                            "joint(s): %s",
                n, found);
    return 0;
  }
  if (m->body_parentid[body] != 0 || !is_vec(m->body_quat + 4 * body + 1, 0, 0, 0)) {
    mju_warning(PLUGIN_NAME ": the 5-DOF hull must be a child of the world with identity quat");
    return 0;
  }
  return 5;
}

// Fill h from the model; 0 on success, -1 (with a warning) on failure.
static int setup(const mjModel* m, int instance, Hydro* h) {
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
    mju_warning(PLUGIN_NAME ": instance %d is not attached to a body (<body><plugin .../>)",
                instance);
    return -1;
  }
  if (!(h->dof = detect_dof(m, body))) {
    return -1;
  }
  if (!is_vec(m->body_ipos + 3 * body, 0, 0, 0) ||
      !is_vec(m->body_iquat + 4 * body + 1, 0, 0, 0)) {
    mju_warning(PLUGIN_NAME ": the hull's centre of mass must be at the body origin with "
                            "identity inertia frame");
    return -1;
  }
  int j0 = m->body_jntadr[body];
  h->qadr = m->jnt_qposadr[j0];
  h->vadr = m->jnt_dofadr[j0];

  const char* restoring = config(m, instance, "restoring", "auto");
  int stable;
  if (!strcmp(restoring, "auto")) {
    stable = (h->dof == 6);
  } else if (!strcmp(restoring, "literal") || !strcmp(restoring, "stable")) {
    stable = !strcmp(restoring, "stable");
  } else {
    mju_warning(PLUGIN_NAME ": restoring='%s', expected auto, literal or stable", restoring);
    return -1;
  }

  const char* cur = config(m, instance, "current", "0 0 0");
  if (!parse_vec3(cur, h->current)) {
    mju_warning(PLUGIN_NAME ": current='%s', expected three finite numbers (NED, m/s)", cur);
    return -1;
  }

  // A hull attached with an MjSpec prefix (instance "<p>hydrodynamics") finds its own
  // numerics and actuator by default: "<p>hydro_*" and "<p>surge_force".
  char attach[128] = "", dflt_prefix[160], dflt_surge[160];
  const char* iname = mj_id2name(m, mjOBJ_PLUGIN, instance);
  size_t n = iname ? strlen(iname) : 0, k = strlen("hydrodynamics");
  if (n >= k && n - k < sizeof(attach) && !strcmp(iname + n - k, "hydrodynamics")) {
    memcpy(attach, iname, n - k);
    attach[n - k] = 0;
  }
  snprintf(dflt_prefix, sizeof(dflt_prefix), "%shydro_", attach);
  snprintf(dflt_surge, sizeof(dflt_surge), "%ssurge_force", attach);
  const char* prefix = config(m, instance, "numeric_prefix", dflt_prefix);
  const mjtNum* total = numeric(m, prefix, "mass_total", 6);
  const mjtNum* lin = numeric(m, prefix, "damping_linear", 6);
  const mjtNum* quad = numeric(m, prefix, "damping_quadratic", 6);
  const mjtNum* rho = numeric(m, prefix, "density", 1);
  const mjtNum* volume = numeric(m, prefix, "volume", 1);
  const mjtNum* zg = numeric(m, prefix, "z_gravity", 1);
  const mjtNum* zb = numeric(m, prefix, "z_buoyancy", 1);
  const mjtNum* stable_bg = stable ? numeric(m, prefix, "stable_bg", 1) : zb;
  if (!total || !lin || !quad || !rho || !volume || !zg || !zb || !stable_bg) {
    return -1;
  }
  if (rho[0] < 0) {
    mju_warning(PLUGIN_NAME ": %sdensity = %g must be >= 0 (water density, kg/m^3)", prefix,
                rho[0]);
    return -1;
  }
  if (volume[0] < 0) {
    mju_warning(PLUGIN_NAME ": %svolume = %g must be >= 0 (displaced volume, m^3)", prefix,
                volume[0]);
    return -1;
  }

  mjtNum mass = m->body_mass[body];
  const mjtNum* arm = m->dof_armature + h->vadr;
  mjtNum iso = arm[0];
  if (arm[1] != iso || arm[2] != iso || iso < 0) {
    mju_warning(PLUGIN_NAME ": the translational armature must be one value >= 0 (isotropic "
                            "added mass); found %g %g %g",
                arm[0], arm[1], arm[2]);
    return -1;
  }
  for (int k = 0; k < 3; k++) {
    // Same order as kernels._Coefficients: added = total - rigid; aniso = added - iso.
    h->aniso[k] = (total[k] - mass) - iso;
    if (h->aniso[k] < 0) {
      mju_warning(PLUGIN_NAME ": %smass_total[%d] = %g is below mass %g + armature %g", prefix,
                  k, total[k], mass, iso);
      return -1;
    }
    mjtNum inertia = m->body_inertia[3 * body + k];
    if (fabs(total[3 + k] - inertia) > 1e-9 * fmax(1.0, fabs(total[3 + k]))) {
      mju_warning(PLUGIN_NAME ": the hull's inertia[%d] = %g must already include the "
                              "rotational added inertia, %smass_total[%d] = %g",
                  k, inertia, prefix, 3 + k, total[3 + k]);
      return -1;
    }
  }
  h->m_iso = mass + iso;
  for (int k = 0; k < 3; k++) {
    h->gain[k] = h->aniso[k] / (h->m_iso + h->aniso[k]);
  }
  for (int k = 0; k < 6; k++) {
    if (lin[k] < 0 || quad[k] < 0) {
      mju_warning(PLUGIN_NAME ": damping coefficients must be >= 0");
      return -1;
    }
    h->lin[k] = lin[k];
    h->quad[k] = quad[k];
  }
  const mjtNum* g = m->opt.gravity;
  mjtNum gravity = sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
  mjtNum z_gravity = stable ? zb[0] + stable_bg[0] : zg[0];
  // hydrodynamics.HydroParams: B = rho |g| V with the model's own gravity, W = m |g| written
  // B m / (rho V), so that a neutral hull (m = rho V) has W == B to the last bit.
  mjtNum B = rho[0] * gravity * volume[0], displaced = rho[0] * volume[0];
  mjtNum W = displaced > 0 ? B * (mass / displaced) : mass * gravity;
  h->buoyancy = B;
  h->bg = z_gravity * W - zb[0] * B;
  h->net_down = mass * gravity - B;

  const char* surge = config(m, instance, "surge_actuator", dflt_surge);
  h->surge = mj_name2id(m, mjOBJ_ACTUATOR, surge);
  if (h->gain[0] == 0) {
    h->surge = -1;
  } else if (h->surge < 0 || m->actuator_ctrlnum[h->surge] != 1) {
    mju_warning(PLUGIN_NAME ": surge added mass needs the one-control actuator '%s'", surge);
    return -1;
  }
  return 0;
}

// Surge force tau_1: the actuator's control, clamped as MuJoCo does, times its gear.
static mjtNum surge_force(const mjModel* m, const mjData* d, int id) {
  int c = m->actuator_ctrladr[id];
  mjtNum u = d->ctrl[c];
  if (m->actuator_ctrllimited[c]) {
    mjtNum lo = m->actuator_ctrlrange[2 * c], hi = m->actuator_ctrlrange[2 * c + 1];
    u = lo > u ? lo : u;  // Python's min(max(u, lo), hi)
    u = hi < u ? hi : u;
  }
  return u * m->actuator_gear[6 * m->actuator_outadr[id]];
}

// The body-frame terms both set-ups share: -C_A(nu_r) nu_r with A' = diag(a1, a2, a3, 0, 0, 0),
// then linear and quadratic damping. nu = (u v w p q r), tau = (X Y Z K M N).
static void coriolis_damping(const Hydro* h, const mjtNum nu[6], mjtNum tau[6]) {
  const mjtNum *L = h->lin, *Q = h->quad;
  mjtNum u = nu[0], v = nu[1], w = nu[2], p = nu[3], q = nu[4], r = nu[5];
  mjtNum au = h->aniso[0] * u, av = h->aniso[1] * v, aw = h->aniso[2] * w;
  tau[0] = av * r - aw * q - (L[0] + Q[0] * fabs(u)) * u;
  tau[1] = aw * p - au * r - (L[1] + Q[1] * fabs(v)) * v;
  tau[2] = au * q - av * p - (L[2] + Q[2] * fabs(w)) * w;
  tau[3] = av * w - aw * v - (L[3] + Q[3] * fabs(p)) * p;
  tau[4] = aw * u - au * w - (L[4] + Q[4] * fabs(q)) * q;
  tau[5] = au * v - av * u - (L[5] + Q[5] * fabs(r)) * r;
}

// make_kernel_5dof: qpos = [x, y, z, psi, theta] NED, qvel their rates.
static void compute5(const Hydro* h, const mjModel* m, mjData* d, const mjtNum* s) {
  const mjtNum* qpos = d->qpos + h->qadr;
  const mjtNum* qvel = d->qvel + h->vadr;
  mjtNum* qfrc = d->qfrc_passive + h->vadr;
  const mjtNum g1 = h->gain[0], g2 = h->gain[1], g3 = h->gain[2], mi = h->m_iso;
  const mjtNum B = h->buoyancy, bg = h->bg, net_down = h->net_down;

  mjtNum psi = qpos[3], th = qpos[4], psid = qvel[3], thd = qvel[4];
  mjtNum ct = cos(th), st = sin(th), cp = cos(psi), sp = sin(psi);
  mjtNum xr = qvel[0] - s[0], yr = qvel[1] - s[1], zr = qvel[2] - s[2];
  mjtNum u = cp * ct * xr + sp * ct * yr - st * zr;
  mjtNum v = cp * yr - sp * xr;
  mjtNum w = cp * st * xr + sp * st * yr + ct * zr;
  mjtNum p = -st * psid, q = thd, r = ct * psid;
  const mjtNum nu[6] = {u, v, w, p, q, r};
  mjtNum t[6];
  coriolis_damping(h, nu, t);
  mjtNum fx = t[0] + s[3], fy = t[1] + s[4], fz = t[2] + s[5];
  mjtNum mx = t[3], my = t[4] - bg * st, mz = t[5];
  fy -= g2 * (fy - mi * (r * u - p * w));
  fz -= g3 * (fz + net_down * ct - mi * (p * v - q * u));
  if (h->surge >= 0) {
    fx -= g1 * (fx + surge_force(m, d, h->surge) - net_down * st - mi * (q * w - r * v));
  }
  qfrc[0] += cp * ct * fx - sp * fy + cp * st * fz;
  qfrc[1] += sp * ct * fx + cp * fy + sp * st * fz;
  qfrc[2] += ct * fz - st * fx - B;
  qfrc[3] += ct * mz - st * mx;
  qfrc[4] += my;
}

// make_kernel_6dof: free joint, MuJoCo frames (world z up, body FLU).
static void compute6(const Hydro* h, const mjModel* m, mjData* d, const mjtNum* s) {
  const mjtNum* qpos = d->qpos + h->qadr;
  const mjtNum* qvel = d->qvel + h->vadr;
  mjtNum* qfrc = d->qfrc_passive + h->vadr;
  const mjtNum g1 = h->gain[0], g2 = h->gain[1], g3 = h->gain[2], mi = h->m_iso;
  const mjtNum B = h->buoyancy, bg = h->bg, net_up = -h->net_down;

  mjtNum qw = qpos[3], qx = qpos[4], qy = qpos[5], qz = qpos[6];
  mjtNum p = qvel[3], q = qvel[4], r = qvel[5];
  mjtNum r00 = 1.0 - 2.0 * (qy * qy + qz * qz);
  mjtNum r01 = 2.0 * (qx * qy - qw * qz);
  mjtNum r02 = 2.0 * (qx * qz + qw * qy);
  mjtNum r10 = 2.0 * (qx * qy + qw * qz);
  mjtNum r11 = 1.0 - 2.0 * (qx * qx + qz * qz);
  mjtNum r12 = 2.0 * (qy * qz - qw * qx);
  mjtNum r20 = 2.0 * (qx * qz - qw * qy);
  mjtNum r21 = 2.0 * (qy * qz + qw * qx);
  mjtNum r22 = 1.0 - 2.0 * (qx * qx + qy * qy);
  mjtNum vx = qvel[0] - s[0], vy = qvel[1] - -s[1], vz = qvel[2] - -s[2];  // NED -> world
  mjtNum u = r00 * vx + r10 * vy + r20 * vz;
  mjtNum v = r01 * vx + r11 * vy + r21 * vz;
  mjtNum w = r02 * vx + r12 * vy + r22 * vz;
  const mjtNum nu[6] = {u, v, w, p, q, r};
  mjtNum t[6];
  coriolis_damping(h, nu, t);
  // Body FLU: the FRD external force flips in y and z; the restoring moment from R's last row.
  mjtNum fx = t[0] + s[3], fy = t[1] - s[4], fz = t[2] - s[5];
  mjtNum mx = t[3] - bg * r21, my = t[4] + bg * r20, mz = t[5];
  fy -= g2 * (fy + net_up * r21 - mi * (r * u - p * w));
  fz -= g3 * (fz + net_up * r22 - mi * (p * v - q * u));
  if (h->surge >= 0) {
    fx -= g1 * (fx + surge_force(m, d, h->surge) + net_up * r20 - mi * (q * w - r * v));
  }
  qfrc[0] += r00 * fx + r01 * fy + r02 * fz;
  qfrc[1] += r10 * fx + r11 * fy + r12 * fz;
  qfrc[2] += r20 * fx + r21 * fy + r22 * fz + B;
  qfrc[3] += mx;
  qfrc[4] += my;
  qfrc[5] += mz;
}

static int hydro_nstate(const mjModel* m, int instance) {
  (void)m;
  (void)instance;
  return NSTATE;
}

static int hydro_init(const mjModel* m, mjData* d, int instance) {
  Hydro* h = calloc(1, sizeof(Hydro));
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

static void hydro_destroy(mjData* d, int instance) {
  free((Hydro*)d->plugin_data[instance]);
  d->plugin_data[instance] = 0;
}

static void hydro_copy(mjData* dest, const mjModel* m, const mjData* src, int instance) {
  (void)m;
  const Hydro* from = (const Hydro*)src->plugin_data[instance];
  Hydro* to = (Hydro*)dest->plugin_data[instance];
  if (!to) {
    to = malloc(sizeof(Hydro));
    if (!to) {
      mju_error(PLUGIN_NAME ": out of memory");
      return;
    }
    dest->plugin_data[instance] = (uintptr_t)to;
  }
  memcpy(to, from, sizeof(Hydro));
}

static void hydro_reset(const mjModel* m, mjtNum* state, void* data, int instance) {
  (void)m;
  (void)instance;
  const Hydro* h = (const Hydro*)data;
  for (int k = 0; k < 3; k++) {
    state[k] = h ? h->current[k] : 0;
    state[3 + k] = 0;
  }
}

static void hydro_compute(const mjModel* m, mjData* d, int instance, int capability) {
  (void)capability;
  const Hydro* h = (const Hydro*)d->plugin_data[instance];
  const mjtNum* s = d->plugin_state + m->plugin_stateadr[instance];
  if (h->dof == 5) {
    compute5(h, m, d, s);
  } else {
    compute6(h, m, d, s);
  }
}

mjPLUGIN_LIB_INIT(uuv_hydrodynamics) {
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
  plugin.nstate = hydro_nstate;
  plugin.init = hydro_init;
  plugin.destroy = hydro_destroy;
  plugin.copy = hydro_copy;
  plugin.reset = hydro_reset;
  plugin.compute = hydro_compute;
  mjp_registerPlugin(&plugin);
}
