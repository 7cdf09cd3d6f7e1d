// uuv.fossen's shared parts: the coefficients the plugin reads from the model (fossen.c)
// and the per-stage forces (fossen_forces.c). All values FRD, about the body origin CO.

#ifndef UUV_FOSSEN_H_
#define UUV_FOSSEN_H_

#include <mujoco/mujoco.h>

#define PLUGIN_NAME "uuv.fossen"

enum { MAXFIN = 8, FIN_SIZE = 13, PROP_SIZE = 9 };

typedef struct {
  int act;  // actuator id; the deflection is its last activation
  mjtNum area, lift_slope, drag, pos[3], lift[3], span[3], stall;  // FRD; stall 0: none
  int limited;
  mjtNum lo, hi;  // actrange, when limited
} FinData;

typedef struct {
  int qadr, vadr;
  mjtNum current[3];  // the config's current (NED, m/s), written into the state at reset
  mjtNum rho, volume, r_cb[3];
  mjtNum added[36], keep[36];  // M_A (FRD, about the CO); 1 where C_A is kept
  mjtNum rest_flu[36];         // A' = M_A - M_carried, in FLU axes
  mjtNum iso, lumped[3];       // what MuJoCo's own terms carry (translational, rotational)
  mjtNum lin[6], fade[6], quad[6];
  mjtNum length, diameter, area, cd0, oswald, cd_sway, cd_heave, cl_alpha, aspect;
  int strips;
  int nfin;
  FinData fin[MAXFIN];
  int prop_act;  // -1: no propeller
  mjtNum prop[PROP_SIZE];
  int prop_limited;
  mjtNum prop_lo, prop_hi;
  // The hull's body-axes mass matrix M_b, and the Cholesky factor and inverse of M_b + A'. On
  // a rigid hull (no joints below it) they are constant: computed at the first stage after
  // init or reset (cached = 1), else at every stage.
  int rigid, cached, chol_ok;
  mjtNum Mb[36], chol[36], inv[36];
  int body, leaf;  // the hull's body id; 1 if it has no child bodies (closed-form bias)
} Fossen;

// Add the hydrodynamic generalized forces of instance h to d->qfrc_passive, in the water
// moving at current (NED, m/s).
void uuv_fossen_compute(Fossen* h, const mjModel* m, mjData* d, const mjtNum current[3]);

#endif  // UUV_FOSSEN_H_
