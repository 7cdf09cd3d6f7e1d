// uuv.fossen, the per-stage forces: a C port of the force terms of FossenVehicle
// (uuv_mujoco/vehicle/fossen.py, the oracle) and the exact added-mass solve (see fossen.c).

#include <math.h>

#include <mujoco/mujoco.h>

#include "fossen.h"

static void cross3(const mjtNum a[3], const mjtNum b[3], mjtNum out[3]) {
  out[0] = a[1] * b[2] - a[2] * b[1];
  out[1] = a[2] * b[0] - a[0] * b[2];
  out[2] = a[0] * b[1] - a[1] * b[0];
}

static mjtNum activation(const mjModel* m, const mjData* d, int id, int limited, mjtNum lo,
                         mjtNum hi) {
  mjtNum a = d->act[m->actuator_actadr[id] + m->actuator_actnum[id] - 1];
  if (limited) {  // RK4's intermediate stages are not clamped; the step's end is
    a = lo > a ? lo : a;
    a = hi < a ? hi : a;
  }
  return a;
}

// fossen.py's force terms (hull, cross-flow, damping, fins, propeller, -C_A nu), FRD.
static void hydro_forces(const Fossen* h, const mjModel* m, const mjData* d, const mjtNum nu[6],
                         mjtNum tau[6]) {
  mjtNum u = nu[0], v = nu[1], w = nu[2];
  mjtNum speed2 = u * u + v * v + w * w, speed = sqrt(speed2);
  // Linear damping, fading with speed, and quadratic.
  for (int k = 0; k < 6; k++) {
    mjtNum lin = h->fade[k] ? h->lin[k] * exp(-h->fade[k] * speed) : h->lin[k];  // exp(-0) = 1
    tau[k] = -lin * nu[k] - h->quad[k] * fabs(nu[k]) * nu[k];
  }
  // Hull lift and drag in the x-z plane (none with a hull area of 0).
  if (h->area > 0) {
    mjtNum alpha = atan2(w, u), q_dyn = 0.5 * h->rho * speed2 * h->area;
    mjtNum cl = h->cl_alpha * alpha;
    mjtNum cd = h->cd0 + cl * cl / (mjPI * h->oswald * h->aspect);
    mjtNum drag = q_dyn * cd, lift = q_dyn * cl, ca = cos(alpha), sa = sin(alpha);
    tau[0] += -ca * drag + sa * lift;
    tau[2] += -sa * drag - ca * lift;
  }
  // Cross-flow drag over strips + 1 nodes, tail to nose.
  mjtNum dx = h->length / h->strips, k_cf = 0.5 * h->rho * h->diameter;
  mjtNum fy = 0, fz = 0, my = 0, mz = 0;
  for (int i = 0; i <= h->strips; i++) {
    mjtNum x = -h->length / 2 + i * h->length / h->strips;
    mjtNum vl = v + x * nu[5], wl = w - x * nu[4];
    mjtNum sy = -k_cf * h->cd_sway * fabs(vl) * vl * dx;
    fy += sy;
    mz += x * sy;
    if (h->cd_heave) {  // (PVS has none: skipping adds nothing but the sign of a zero)
      mjtNum sz = -k_cf * h->cd_heave * fabs(wl) * wl * dx;
      fz += sz;
      my += x * sz;
    }
  }
  tau[1] += fy;
  tau[2] += fz;
  tau[4] += -my;
  tau[5] += mz;
  // Fins: lift across the span, delta^2 drag along -x, the moment about the CO.
  for (int i = 0; i < h->nfin; i++) {
    const FinData* f = h->fin + i;
    mjtNum delta = activation(m, d, f->act, f->limited, f->lo, f->hi);
    mjtNum along = u * f->span[0] + v * f->span[1] + w * f->span[2];
    mjtNum qf = 0.5 * h->rho * (speed2 - along * along) * f->area;
    mjtNum attack = delta;
    if (f->stall > 0) {
      attack = attack < -f->stall ? -f->stall : (attack > f->stall ? f->stall : attack);
    }
    mjtNum c = f->lift_slope * attack, force[3], moment[3];
    for (int k = 0; k < 3; k++) {
      force[k] = qf * c * f->lift[k];
    }
    force[0] -= qf * f->drag * delta * delta;
    cross3(f->pos, force, moment);
    for (int k = 0; k < 3; k++) {
      tau[k] += force[k];
      tau[3 + k] += moment[k];
    }
  }
  // Propeller: K_T, K_Q linear in the advance ratio ahead, bollard values astern.
  if (h->prop_act >= 0) {
    const mjtNum* p = h->prop;
    mjtNum n = activation(m, d, h->prop_act, h->prop_limited, h->prop_lo, h->prop_hi) / 60.0;
    mjtNum D = p[0], D4 = D * D * D * D, D5 = D4 * D;
    mjtNum thrust = h->rho * D4 * p[1] * fabs(n) * n;
    mjtNum torque = h->rho * D5 * p[3] * fabs(n) * n;
    if (n > 0) {
      mjtNum advance = (1.0 - p[6]) * speed;
      thrust += h->rho * D4 * (p[2] - p[1]) / p[5] * advance / D * n;
      torque += h->rho * D5 * (p[4] - p[3]) / p[5] * advance / D * n;
    }
    tau[0] += (1.0 - p[7]) * thrust;
    tau[3] += p[8] * torque;
  }
  // -C_A(nu) nu, the Kirchhoff form with the dropped entries zeroed.
  // C = [0, -S(h1); -S(h1), -S(h2)], h = M_A nu: its zero block skipped, the sums in j order.
  mjtNum hm[6];
  mju_mulMatVec(hm, h->added, nu, 6, 6);
  const mjtNum S1[9] = {0, -hm[2], hm[1], hm[2], 0, -hm[0], -hm[1], hm[0], 0};
  const mjtNum S2[9] = {0, -hm[5], hm[4], hm[5], 0, -hm[3], -hm[4], hm[3], 0};
  const mjtNum* keep = h->keep;
  for (int i = 0; i < 3; i++) {
    mjtNum s = 0, r = 0;
    for (int j = 0; j < 3; j++) {
      s += -S1[3 * i + j] * keep[6 * i + 3 + j] * nu[3 + j];
      r += -S1[3 * i + j] * keep[6 * (3 + i) + j] * nu[j];
    }
    for (int j = 0; j < 3; j++) {
      r += -S2[3 * i + j] * keep[6 * (3 + i) + 3 + j] * nu[3 + j];
    }
    tau[i] -= s;
    tau[3 + i] -= r;
  }
}

// M_b = diag(R^T, I) M diag(R, I), the hull's block of MuJoCo's mass matrix in body axes,
// into h->Mb, and the Cholesky factor of M_b + A' into h->chol. -1 (warned) if that is not
// positive definite.
static int body_mass_matrix(Fossen* h, const mjModel* m, mjData* d, const mjtNum R[9]) {
  mj_markStack(d);
  mjtNum* full = mj_stackAllocNum(d, m->nv * m->nv);
  mj_fullM(m, d, full);
  mjtNum Mq[36], P[36] = {0}, tmp[36];
  for (int i = 0; i < 6; i++) {
    for (int j = 0; j < 6; j++) {
      Mq[6 * i + j] = full[m->nv * (h->vadr + i) + h->vadr + j];
    }
  }
  mj_freeStack(d);
  for (int i = 0; i < 3; i++) {
    for (int j = 0; j < 3; j++) {
      P[6 * i + j] = R[3 * i + j];
    }
    P[6 * (3 + i) + 3 + i] = 1;
  }
  mju_mulMatMat(tmp, Mq, P, 6, 6, 6);
  mju_mulMatTMat(h->Mb, P, tmp, 6, 6, 6);
  for (int k = 0; k < 36; k++) {
    h->chol[k] = h->Mb[k] + h->rest_flu[k];
  }
  h->chol_ok = mju_cholFactor(h->chol, 6, 0) == 6;
  if (!h->chol_ok) {
    mju_warning(PLUGIN_NAME ": M + M_A is not positive definite; added mass skipped");
    return -1;
  }
  for (int j = 0; j < 6; j++) {  // (M_b + A')^-1, column by column (it is symmetric)
    mjtNum e[6] = {0}, col[6];
    e[j] = 1;
    mju_cholSolve(col, h->chol, e, 6);
    for (int i = 0; i < 6; i++) {
      h->inv[6 * i + j] = col[i];
    }
  }
  return 0;
}

// MuJoCo's bias (gravity, Coriolis and centripetal) on the hull's dofs as a body wrench,
// diag(R^T, I) qfrc_bias: in closed form for a lone rigid body (no children, no gravcomp),
// else from mj_rne (which runs after the passive forces, so it is not in d->qfrc_bias yet).
// With the CG at c, the inertia I_O about the origin and g_b = R^T g (body FLU):
// [m w x (w x c) - m g_b, w x (I_O w) - m c x g_b].
static void body_bias(const Fossen* h, const mjModel* m, mjData* d, const mjtNum R[9],
                      const mjtNum om[3], mjtNum out[6]) {
  int b = h->body;
  if (h->leaf && m->body_gravcomp[b] == 0) {
    mjtNum mass = m->body_mass[b], g_b[3] = {0, 0, 0}, io[9], wc[3], wwc[3], iw[3], wiw[3],
           cg[3];
    const mjtNum *c = m->body_ipos + 3 * b, *in = m->body_inertia + 3 * b;
    if (!(m->opt.disableflags & mjDSBL_GRAVITY)) {
      mju_mulMatTVec3(g_b, R, m->opt.gravity);
    }
    mjtNum cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
    for (int i = 0; i < 3; i++) {
      for (int j = 0; j < 3; j++) {
        io[3 * i + j] = mass * ((i == j ? cc : 0) - c[i] * c[j]) + (i == j ? in[i] : 0);
      }
    }
    cross3(om, c, wc);
    cross3(om, wc, wwc);
    mju_mulMatVec3(iw, io, om);
    cross3(om, iw, wiw);
    cross3(c, g_b, cg);
    for (int k = 0; k < 3; k++) {
      out[k] = mass * wwc[k] - mass * g_b[k];
      out[3 + k] = wiw[k] - mass * cg[k];
    }
    return;
  }
  mj_markStack(d);
  mjtNum* bias = mj_stackAllocNum(d, m->nv);
  mj_rne(m, d, 0, bias);
  mju_mulMatTVec3(out, R, bias + h->vadr);
  mju_copy3(out + 3, bias + h->vadr + 3);
  mj_freeStack(d);
}

void uuv_fossen_compute(Fossen* h, const mjModel* m, mjData* d, const mjtNum current[3]) {
  const mjtNum* quat = d->qpos + h->qadr + 3;
  const mjtNum* qvel = d->qvel + h->vadr;
  mjtNum* qfrc = d->qfrc_passive + h->vadr;
  mjtNum R[9];  // world <- body (FLU)
  mju_quat2Mat(R, quat);
  mjtNum v[3], om[3];  // body FLU
  mju_mulMatTVec3(v, R, qvel);
  mju_copy3(om, qvel + 3);
  // The water's velocity (NED -> MuJoCo world (n, -e, -d) -> body FLU): an irrotational current,
  // so the relative velocity nu_r = nu - [R^T v_c, 0] (fossen.py, Fossen 2021 sec. 10.3).
  const mjtNum c_w[3] = {current[0], -current[1], -current[2]};
  mjtNum vc[3];
  mju_mulMatTVec3(vc, R, c_w);
  const mjtNum nu[6] = {v[0] - vc[0], -(v[1] - vc[1]), -(v[2] - vc[2]),
                        om[0],        -om[1],          -om[2]};  // nu_r, FRD
  mjtNum tau[6];
  hydro_forces(h, m, d, nu, tau);
  // Buoyancy -rho V g at the CB, with the model's own gravity.
  mjtNum fb_w[3], fb_flu[3], fb[3], mb[3];
  mju_scl3(fb_w, m->opt.gravity, -h->rho * h->volume);
  mju_mulMatTVec3(fb_flu, R, fb_w);
  fb[0] = fb_flu[0];
  fb[1] = -fb_flu[1];
  fb[2] = -fb_flu[2];
  cross3(h->r_cb, fb, mb);
  // MuJoCo's bias already holds the Coriolis terms of what it carries of M_A: give them back
  // (its armature's -iso (dv/dt + w x v) becomes Fossen's -iso dv_r/dt: w x (iso v_r)).
  const mjtNum* w = nu + 3;
  mjtNum iv[3] = {h->iso * nu[0], h->iso * nu[1], h->iso * nu[2]};
  mjtNum lw[3] = {h->lumped[0] * w[0], h->lumped[1] * w[1], h->lumped[2] * w[2]};
  mjtNum c1[3], c2[3];
  cross3(w, iv, c1);
  cross3(w, lw, c2);
  mjtNum t_flu[6];
  static const mjtNum t[6] = {1, -1, -1, 1, -1, -1};
  for (int k = 0; k < 3; k++) {
    t_flu[k] = t[k] * (tau[k] + fb[k] + c1[k]);
    t_flu[3 + k] = t[3 + k] * (tau[3 + k] + mb[k] + c2[k]);
  }

  // The added-mass remainder: (M_b + A') a = tau_0 + M_b c + A' c_r, tau_am = -A' (a - c_r)
  // (body FLU), with c_r = d/dt [R^T v_c, 0] = [-w x v_c, 0] so that a - c_r = d nu_r / dt.
  if (!h->cached && body_mass_matrix(h, m, d, R) == 0 && h->rigid) {
    h->cached = 1;  // rigid hull: M_b is constant, and so is the inverse of M_b + A'
  }
  mjtNum rhs[6], Mc[6], acc[6], bias_b[6];
  const mjtNum* Mb = h->Mb;
  body_bias(h, m, d, R, om, bias_b);
  mjtNum q0[6];
  for (int k = 0; k < 6; k++) {
    q0[k] = qfrc[k];
  }
  mju_mulMatTVec3(rhs, R, q0);  // the force Q -> body wrench (R^T Q_lin, Q_rot)
  mju_copy3(rhs + 3, q0 + 3);
  for (int k = 0; k < 6; k++) {
    rhs[k] -= bias_b[k];
  }
  const mjtNum c[6] = {-(om[1] * v[2] - om[2] * v[1]), -(om[2] * v[0] - om[0] * v[2]),
                       -(om[0] * v[1] - om[1] * v[0]), 0, 0, 0};
  mjtNum wv[3], cr[6] = {0}, Acr[6];
  cross3(om, vc, wv);
  cr[0] = -wv[0];
  cr[1] = -wv[1];
  cr[2] = -wv[2];
  for (int i = 0; i < 6; i++) {  // c and c_r are linear only: M_b c, A' c_r on 3 columns
    const mjtNum *mb = Mb + 6 * i, *rf = h->rest_flu + 6 * i;
    Mc[i] = mb[0] * c[0] + mb[1] * c[1] + mb[2] * c[2];
    Acr[i] = rf[0] * cr[0] + rf[1] * cr[1] + rf[2] * cr[2];
  }
  for (int k = 0; k < 6; k++) {
    rhs[k] += t_flu[k] + Mc[k] + Acr[k];
  }
  if (!h->chol_ok) {
    mju_zero(acc, 6);
  } else {
    mju_mulMatVec(acc, h->inv, rhs, 6, 6);
  }
  mjtNum am[6];
  for (int k = 0; k < 6; k++) {
    acc[k] -= cr[k];
  }
  mju_mulMatVec(am, h->rest_flu, acc, 6, 6);
  for (int k = 0; k < 6; k++) {
    t_flu[k] -= am[k];
  }
  mjtNum f_w[3];
  mju_mulMatVec3(f_w, R, t_flu);
  for (int k = 0; k < 3; k++) {
    qfrc[k] += f_w[k];
    qfrc[3 + k] += t_flu[3 + k];
  }
}
