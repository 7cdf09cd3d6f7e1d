"""The paper's UUV (``models/uuv/uuv.xml``, ``uuv.hydrodynamics``) as a uuv.fossen parameter set.

``fossen_numerics`` derives the ``fossen_*`` numerics of ``models/uuv/uuv_fossen.xml`` from the
paper's coefficients (``HydroParams``, read from uuv.xml); the MJCF is checked against it
(tests/test_paper_uuv_fossen.py). The mapping, term by term (Fossen order, FRD, about the CO):

- added mass M_A = diag(m11 - m, m22 - m, m33 - m, I - I_rigid): the translational part
  from ``mass_total``; the rotational part is the model card's split of the body inertia
  (rigid 3.2, 40, 40; added 0, 40, 40), all of it lumped into the body inertia as in uuv.xml.
  No C_A entry is dropped.
- damping: the same linear and quadratic diagonals, no fade.
- restoring: uuv.hydrodynamics keeps the centre of mass at the body origin and applies only
  the restoring moment (z_G W - z_B B) e_z x down. uuv.fossen puts the weight at MuJoCo's CG:
  moving the CG to z_G would add the rigid-body couplings m S(r_G) the paper's model does not
  have. So the CG stays at the origin and the CB sits at z = -(z_G W - z_B B) / B, which gives
  the same moment at any attitude and any |g| (B = rho V |g|, both sides).
- hull lift and drag, cross-flow, fins, propeller: none. A hull area of 0 turns off the hull's
  lift and drag; the cross-flow C_d are 0.
"""

from __future__ import annotations

from .fossen_params import FossenParams, Propeller
from .hydrodynamics import HydroParams

PREFIX = "fossen_"
RIGID_INERTIA = (3.2, 40.0, 40.0)  # the model card's split of the body's 3.2, 80, 80
HULL_LENGTH = 1.6101  # uuv.xml's collision capsule, tip to tip; unused without cross-flow
HULL_DIAMETER = 0.39  # uuv.xml's collision capsule; unused without cross-flow


def added_mass_diagonal(params: HydroParams) -> list[float]:
    """M_A's diagonal: translational from mass_total, rotational from the model card's split."""
    trans = [t - params.mass for t in params.mass_total[:3]]
    rot = [i - r for i, r in zip(params.inertia, RIGID_INERTIA, strict=True)]
    return trans + rot


def centre_of_buoyancy_z(params: HydroParams) -> float:
    """The CB's z (FRD) that gives uuv.hydrodynamics' restoring moment with the CG at the CO."""
    return -params.restoring_moment_arm / params.buoyancy


def fossen_numerics(params: HydroParams) -> dict[str, list[float]]:
    """The ``fossen_*`` numerics of the paper's UUV under uuv.fossen (name without prefix)."""
    diag = added_mass_diagonal(params)
    added = [diag[i] if i == j else 0.0 for i in range(6) for j in range(6)]
    return {
        "rho": [params.density],
        "volume": [params.volume],
        "r_cb": [0.0, 0.0, centre_of_buoyancy_z(params)],
        "added_mass": added,
        "lumped_inertia": diag[3:],
        "damping_linear": list(params.damping_linear),
        "damping_linear_fade": [0.0] * 6,
        "damping_quadratic": list(params.damping_quadratic),
        # length, diameter, area, cd0, oswald: no drag, lift ~1e-297 N.
        "hull": [HULL_LENGTH, HULL_DIAMETER, 0.0, 0.0, 1.0],  # area 0: no hull lift
        "crossflow": [0.0, 0.0, 1.0],
    }


def surge_gear(params: HydroParams, armature: float) -> float:
    """The surge actuator's gear under uuv.fossen that matches uuv.hydrodynamics' surge.

    uuv.fossen's added-mass solve sees no actuator force, so a force actuator is accelerated
    by the rigid mass plus armature only; uuv.hydrodynamics feeds the surge actuator into its
    solve. With the surge added mass all in the armature (build_vehicle's 6-DOF set-up,
    armature 30 = X_udot) the gear is 1; on plain MJCF (no armature) it is m / m11.
    """
    mi = params.mass + armature
    return mi / params.mass_total[0]


def fossen_params(params: HydroParams, gravity: float) -> FossenParams:
    """The same parameter set for fossen.py (the numpy oracle of uuv.fossen), at ``gravity``.

    M_RB is the rigid 185 kg with the model card's rigid inertia, CG at the CO; the propeller
    is a null one (K_T = K_Q = 0; fossen.py needs one), fins none.
    """
    diag = added_mass_diagonal(params)
    null_propeller = Propeller(
        diameter=1.0, kt_0=0.0, kt_at_j_max=0.0, kq_0=0.0, kq_at_j_max=0.0, j_max=1.0,
        wake_fraction=0.0, thrust_deduction=0.0, roll_torque_factor=0.0, max_rpm=1.0,
        time_constant=1.0,
    )  # fmt: skip
    n = fossen_numerics(params)
    length, diameter, area, cd0, oswald = n["hull"]
    return FossenParams(
        rho=params.density,
        gravity=gravity,
        mass=params.mass,
        volume=params.volume,
        inertia_cg=RIGID_INERTIA,
        r_cg=(0.0, 0.0, 0.0),
        r_cb=(0.0, 0.0, centre_of_buoyancy_z(params)),
        added_mass=tuple(tuple(diag[i] if i == j else 0.0 for j in range(6)) for i in range(6)),
        dropped_added_coriolis=(),
        linear_damping=tuple(params.damping_linear),
        linear_damping_fade=(0.0,) * 6,
        quadratic_damping=tuple(params.damping_quadratic),
        hull_length=length,
        hull_diameter=diameter,
        hull_area=area,
        hull_cd0=cd0,
        hull_oswald=oswald,
        crossflow_cd_sway=0.0,
        crossflow_cd_heave=0.0,
        crossflow_strips=1,
        fins=(),
        propeller=null_propeller,
    )
