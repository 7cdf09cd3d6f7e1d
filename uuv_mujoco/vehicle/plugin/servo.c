// uuv.servo: the rate limit of a servo, as a MuJoCo actuator plugin.
//
// MuJoCo has the lag (dyntype="filter", dynprm = time constant) and the angle limit
// (actrange); it has no rate limit. An actuator declared as <plugin plugin="uuv.servo"
// dyntype="filter" ...> gets MuJoCo's act_dot first, then this plugin holds it inside
// +-max_rate and stops it at actrange (so RK4's stages agree with fossen.py's servo, which
// clamps the same way). The actuator's force is zero: a vehicle plugin (uuv.fossen) reads the
// activation (the deflection) and applies the fin's lift itself.

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

#define PLUGIN_NAME "uuv.servo"

static const char* const kAttributes[] = {"max_rate"};

int uuv_servo_built_version(void) { return mjVERSION_HEADER; }

// max_rate from the config: a number > 0, or "inf"/missing for none; -1 (warned) if bad.
static mjtNum max_rate(const mjModel* m, int instance) {
  const char* text = mj_getPluginConfig(m, instance, "max_rate");
  if (!text || !text[0] || !strcmp(text, "inf")) {
    return INFINITY;
  }
  char* end;
  mjtNum rate = strtod(text, &end);
  while (*end == ' ' || *end == '\t' || *end == '\n') {
    end++;
  }
  if (end == text || *end || !isfinite(rate) || !(rate > 0)) {
    mju_warning(PLUGIN_NAME ": max_rate='%s', expected a number > 0 (units of act per second) "
                            "or inf",
                text);
    return -1;
  }
  return rate;
}

static int servo_init(const mjModel* m, mjData* d, int instance) {
  mjtNum rate = max_rate(m, instance);
  if (rate < 0) {
    return -1;
  }
  int found = 0;
  for (int i = 0; i < m->nu; i++) {
    if (m->actuator_plugin[i] != instance) {
      continue;
    }
    found++;
    if (m->actuator_actnum[i] != 1 || (m->actuator_dyntype[i] != mjDYN_FILTER &&
                                       m->actuator_dyntype[i] != mjDYN_FILTEREXACT)) {
      mju_warning(PLUGIN_NAME ": actuator '%s' needs dyntype=\"filter\" (one activation)",
                  mj_id2name(m, mjOBJ_ACTUATOR, i));
      return -1;
    }
  }
  if (!found) {
    mju_warning(PLUGIN_NAME ": instance %d drives no actuator", instance);
    return -1;
  }
  mjtNum* data = malloc(sizeof(mjtNum));
  if (!data) {
    mju_warning(PLUGIN_NAME ": out of memory");
    return -1;
  }
  *data = rate;
  d->plugin_data[instance] = (uintptr_t)data;
  return 0;
}

static void servo_destroy(mjData* d, int instance) {
  free((mjtNum*)d->plugin_data[instance]);
  d->plugin_data[instance] = 0;
}

static void servo_copy(mjData* dest, const mjModel* m, const mjData* src, int instance) {
  (void)m;
  mjtNum* to = (mjtNum*)dest->plugin_data[instance];
  if (!to) {
    to = malloc(sizeof(mjtNum));
    if (!to) {
      mju_error(PLUGIN_NAME ": out of memory");
      return;
    }
    dest->plugin_data[instance] = (uintptr_t)to;
  }
  *to = *(const mjtNum*)src->plugin_data[instance];
}

static int servo_nstate(const mjModel* m, int instance) {
  (void)m;
  (void)instance;
  return 0;
}

static void servo_act_dot(const mjModel* m, mjData* d, int instance) {
  const mjtNum rate = *(const mjtNum*)d->plugin_data[instance];
  for (int i = 0; i < m->nu; i++) {
    if (m->actuator_plugin[i] != instance) {
      continue;
    }
    int adr = m->actuator_actadr[i];
    mjtNum dot = d->act_dot[adr], act = d->act[adr];  // the filter's (ctrl - act) / T
    dot = dot < -rate ? -rate : (dot > rate ? rate : dot);
    if (m->actuator_actlimited[i] && ((act >= m->actuator_actrange[2 * i + 1] && dot > 0) ||
                                      (act <= m->actuator_actrange[2 * i] && dot < 0))) {
      dot = 0;
    }
    d->act_dot[adr] = dot;
  }
}

static void servo_compute(const mjModel* m, mjData* d, int instance, int capability) {
  (void)capability;
  for (int i = 0; i < m->nu; i++) {
    if (m->actuator_plugin[i] == instance) {
      d->actuator_force[i] = 0;
    }
  }
}

mjPLUGIN_LIB_INIT(uuv_servo) {
  if (mj_version() != mjVERSION_HEADER) {
    mju_warning(PLUGIN_NAME ": built for MuJoCo %d but loaded into %d; not registered",
                mjVERSION_HEADER, mj_version());
    return;
  }
  mjpPlugin plugin;
  mjp_defaultPlugin(&plugin);
  plugin.name = PLUGIN_NAME;
  plugin.capabilityflags = mjPLUGIN_ACTUATOR;
  plugin.nattribute = sizeof(kAttributes) / sizeof(kAttributes[0]);
  plugin.attributes = kAttributes;
  plugin.nstate = servo_nstate;
  plugin.init = servo_init;
  plugin.destroy = servo_destroy;
  plugin.copy = servo_copy;
  plugin.compute = servo_compute;
  plugin.actuator_act_dot = servo_act_dot;
  mjp_registerPlugin(&plugin);
}
