"""Parameters of a Fossen-form vehicle (``fossen.py``), checked, and the REMUS 100's.

``remus100()`` gives the REMUS 100 of PythonVehicleSimulator (T. I. Fossen, MIT licence,
``vehicles/remus100.py``), itself from Prestero (2001), Allen et al. (2000) and Fossen (2021,
sec. 8.4.2); ``tests/fixtures/remus100_pvs`` holds that model's own trajectories.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

Vec3 = tuple[float, float, float]


def replaced(obj: Any, **changes: Any) -> Any:
    """A copy of a parameter dataclass with ``changes``; an unknown name is a ValueError."""
    names = {f.name for f in dataclasses.fields(obj)}
    for key in changes:
        if key not in names:
            raise ValueError(f"{type(obj).__name__}: unknown parameter {key!r}")
    return dataclasses.replace(obj, **changes)


def _check_positive(owner: str, **values: float) -> None:
    for name, value in values.items():
        if not (value > 0.0):  # also catches NaN
            raise ValueError(f"{owner}: {name} must be > 0, got {value!r}")


def _check_nonnegative(owner: str, **values: float) -> None:
    for name, value in values.items():
        if not (value >= 0.0):
            raise ValueError(f"{owner}: {name} must be >= 0, got {value!r}")


def _unit(owner: str, name: str, vec: Vec3) -> np.ndarray:
    v = np.asarray(vec, dtype=float)
    if v.shape != (3,) or not math.isclose(float(np.linalg.norm(v)), 1.0, abs_tol=1e-9):
        raise ValueError(f"{owner}: {name} must be a unit 3-vector, got {vec!r}")
    return v


@dataclass(frozen=True)
class Fin:
    """A control surface: lift 0.5 rho U^2 A C_L(delta) along ``lift_axis`` at ``position``.

    U is the flow speed across the span (the component along ``span_axis`` is left out).
    The drag 0.5 rho U^2 A C_D delta^2 acts along -x. Only the deflection sets the fin's
    angle of attack: the hull's own flow angle at the tail is in the hull terms.
    """

    name: str
    area: float  # planform area, m^2
    lift_slope: float  # C_L per radian of deflection
    drag_per_rad2: float  # C_D per radian^2 of deflection
    position: Vec3  # CO -> centre of pressure, body FRD, m
    lift_axis: Vec3  # body direction of the lift for a positive deflection
    span_axis: Vec3
    max_angle: float  # rad
    time_constant: float  # s, command -> deflection lag
    max_rate: float = math.inf  # rad/s
    stall_angle: float = math.inf  # rad; past it C_L stays at its stall value

    def __post_init__(self) -> None:
        owner = f"fin {self.name!r}"
        _check_positive(
            owner,
            area=self.area,
            max_angle=self.max_angle,
            time_constant=self.time_constant,
            max_rate=self.max_rate,
            stall_angle=self.stall_angle,
        )
        _check_nonnegative(owner, lift_slope=self.lift_slope, drag_per_rad2=self.drag_per_rad2)
        _unit(owner, "lift_axis", self.lift_axis)
        _unit(owner, "span_axis", self.span_axis)


@dataclass(frozen=True)
class Propeller:
    """Thrust rho D^4 n^2 K_T(J), torque rho D^5 n^2 K_Q(J), K linear in J = V_a / (n D).

    Reversed (n < 0), K_T and K_Q keep their bollard values. The thrust acts along +x on the
    axis; the shaft torque's reaction is a roll moment, scaled by ``roll_torque_factor``.
    """

    diameter: float  # m
    kt_0: float  # K_T at J = 0
    kt_at_j_max: float
    kq_0: float
    kq_at_j_max: float
    j_max: float  # the advance ratio at which the *_at_j_max values hold
    wake_fraction: float  # V_a = (1 - w) U
    thrust_deduction: float  # the hull sees (1 - t) T
    roll_torque_factor: float
    max_rpm: float
    time_constant: float  # s
    max_rate: float = math.inf  # rpm/s

    def __post_init__(self) -> None:
        _check_positive(
            "propeller",
            diameter=self.diameter,
            j_max=self.j_max,
            max_rpm=self.max_rpm,
            time_constant=self.time_constant,
            max_rate=self.max_rate,
        )
        _check_nonnegative(
            "propeller", wake_fraction=self.wake_fraction, thrust_deduction=self.thrust_deduction
        )


@dataclass(frozen=True)
class FossenParams:
    """All a Fossen-form vehicle needs. Tuples, so that a parameter set is hashable."""

    rho: float  # water density, kg/m^3
    gravity: float  # |g|, m/s^2
    mass: float  # kg
    volume: float  # displaced volume, m^3 (buoyancy B = rho V |g|)
    inertia_cg: Vec3  # principal moments (Ixx, Iyy, Izz) about the CG, kg m^2
    r_cg: Vec3  # CO -> CG, body FRD, m
    r_cb: Vec3  # CO -> CB
    added_mass: tuple[tuple[float, ...], ...]  # 6x6 M_A about the CO
    # (i, j) pairs whose C_A entries (both [i, j] and [j, i], so C_A stays skew) are dropped.
    dropped_added_coriolis: tuple[tuple[int, int], ...]
    linear_damping: tuple[float, ...]  # 6 diagonal entries of D_lin
    linear_damping_fade: tuple[float, ...]  # D_lin,i * exp(-fade_i * U), fade in s/m
    quadratic_damping: tuple[float, ...]  # 6 entries: -d_i |nu_i| nu_i
    hull_length: float  # m
    hull_diameter: float  # m; the hull's lift span and its cross-flow width
    hull_area: float  # reference area of hull lift and drag, m^2
    hull_cd0: float  # drag coefficient at zero lift, on hull_area
    hull_oswald: float  # Oswald efficiency of the hull's induced drag
    crossflow_cd_sway: float  # 2-D cross-flow drag coefficient, horizontal plane
    crossflow_cd_heave: float  # the same in the vertical plane
    crossflow_strips: int
    fins: tuple[Fin, ...]
    propeller: Propeller

    def __post_init__(self) -> None:
        _check_positive(
            "vehicle",
            rho=self.rho,
            gravity=self.gravity,
            mass=self.mass,
            volume=self.volume,
            hull_length=self.hull_length,
            hull_diameter=self.hull_diameter,
            hull_oswald=self.hull_oswald,
            crossflow_strips=self.crossflow_strips,
        )
        _check_nonnegative(
            "vehicle",
            hull_area=self.hull_area,  # 0: no hull lift or drag
            hull_cd0=self.hull_cd0,
            crossflow_cd_sway=self.crossflow_cd_sway,
            crossflow_cd_heave=self.crossflow_cd_heave,
        )
        for name in ("inertia_cg", "r_cg", "r_cb"):
            if len(getattr(self, name)) != 3:
                raise ValueError(f"vehicle: {name} must have 3 entries")
        if min(self.inertia_cg) <= 0.0:
            raise ValueError(f"vehicle: inertia_cg must be > 0, got {self.inertia_cg!r}")
        for name in ("linear_damping", "linear_damping_fade", "quadratic_damping"):
            values = getattr(self, name)
            if len(values) != 6 or min(values) < 0.0:
                raise ValueError(f"vehicle: {name} must be 6 values >= 0, got {values!r}")
        ma = np.asarray(self.added_mass, dtype=float)
        if ma.shape != (6, 6) or not np.allclose(ma, ma.T):
            raise ValueError("vehicle: added_mass must be a symmetric 6x6 matrix")
        for pair in self.dropped_added_coriolis:
            if len(pair) != 2 or not all(0 <= k < 6 for k in pair):
                raise ValueError(f"vehicle: dropped_added_coriolis pair {pair!r} is not in 0..5")
        names = [f.name for f in self.fins]
        if len(set(names)) != len(names):
            raise ValueError(f"vehicle: fin names must be unique, got {names}")

    @property
    def buoyancy(self) -> float:
        return self.rho * self.volume * self.gravity

    @property
    def weight(self) -> float:
        return self.mass * self.gravity


def remus100(**overrides: Any) -> FossenParams:
    """The REMUS 100 of PythonVehicleSimulator, ``vehicles/remus100.py`` (PVS commit c717e07).

    "PVS L<n>" is the line of that file a value comes from; the derived values follow its
    formulas (Fossen 2021, sec. 8.4.2). ``overrides`` replace top-level fields by name.
    """
    rho, g = 1026.0, 9.81  # PVS L83-84
    length, diameter = 1.6, 0.19  # PVS L110-111
    a, b = length / 2, diameter / 2  # the hull as a prolate spheroid, semi-axes a, b
    mass = 4 / 3 * math.pi * rho * a * b**2  # PVS L151: the spheroid's displaced water
    ixx, iyy = 2 / 5 * mass * b**2, 1 / 5 * mass * (a**2 + b**2)  # PVS L152-154, about the CG
    r_cg = (0.0, 0.0, 0.02)  # PVS L141
    # Lamb's k-factors of a prolate spheroid (Fossen 2021, eqs. 8.167-8.170; PVS L168-176).
    e = math.sqrt(1 - (b / a) ** 2)
    log_term = math.log((1 + e) / (1 - e))
    alpha_0 = 2 * (1 - e**2) / e**3 * (0.5 * log_term - e)
    beta_0 = 1 / e**2 - (1 - e**2) / (2 * e**3) * log_term
    k1, k2 = alpha_0 / (2 - alpha_0), beta_0 / (2 - beta_0)
    k_rot = e**4 * (beta_0 - alpha_0) / ((2 - e**2) * (2 * e**2 - (2 - e**2) * (beta_0 - alpha_0)))
    a_diag = [mass * k1, mass * k2, mass * k2, 0.3 * ixx, k_rot * iyy, k_rot * iyy]  # L164, L178
    added = tuple(tuple(a_diag[i] if i == j else 0.0 for j in range(6)) for i in range(6))
    # Linear damping from time constants and damping ratios on the total inertia (PVS
    # L203-208, L338-350): surge and sway T = 20 s, fading as exp(-3 U); heave T = 20 s;
    # roll and pitch zeta = 0.3, 0.8 of their restoring frequency; yaw T = 1 s.
    # Diagonal of M_RB about the CO (the CG sits z_g below it: + m z_g^2 in roll and pitch).
    rb_diag = [mass, mass, mass, ixx + mass * r_cg[2] ** 2, iyy + mass * r_cg[2] ** 2, iyy]
    m_diag = np.array(rb_diag) + np.array(a_diag)
    bg_weight = mass * g * r_cg[2]  # (z_g - z_b) W, the roll and pitch restoring stiffness
    w_roll, w_pitch = math.sqrt(bg_weight / m_diag[3]), math.sqrt(bg_weight / m_diag[4])
    damping = (
        m_diag[0] / 20,
        m_diag[1] / 20,
        m_diag[2] / 20,
        m_diag[3] * 2 * 0.3 * w_roll,
        m_diag[4] * 2 * 0.8 * w_pitch,
        m_diag[5] / 1.0,
    )
    hull_area = 0.7 * length * diameter  # PVS L138: 70 % of the L x D rectangle
    # Hoerner's 2-D cross-flow curve at B / 2T = 0.5 (a round section), interpolated
    # between its digitized points (0.4933, 1.2108) and (0.5585, 1.0836) (PVS gnc.Hoerner).
    cd_cross = 1.2108 + (0.5 - 0.4933) / (0.5585 - 0.4933) * (1.0836 - 1.2108)
    fin_area = 2 * 0.00665  # PVS L190, L194, L199: two fins of 0.00665 m^2 per surface
    max_fin = math.radians(15.0)  # PVS L125-126
    # Fin lift: rudder +delta pushes the tail to port (-y), stern +delta pushes it up (-z)
    # (PVS L367, L370); the moment is position x force (PVS L378-379).
    rudder = Fin(
        name="rudder",
        area=fin_area,
        lift_slope=0.5,  # PVS L193, also its delta^2 drag coefficient (L363)
        drag_per_rad2=0.5,
        position=(-a, 0.0, 0.0),  # PVS L195: at the tail, on the axis
        lift_axis=(0.0, -1.0, 0.0),
        span_axis=(0.0, 0.0, 1.0),
        max_angle=max_fin,
        time_constant=0.1,  # PVS L128
    )
    stern = Fin(
        name="stern",
        area=fin_area,
        lift_slope=0.7,  # PVS L198, also its delta^2 drag coefficient (L364)
        drag_per_rad2=0.7,
        position=(-a, 0.0, 0.0),  # PVS L200
        lift_axis=(0.0, 0.0, -1.0),
        span_axis=(0.0, 1.0, 0.0),
        max_angle=max_fin,
        time_constant=0.1,
    )
    # Wageningen B3-71.8 fit of a 5.5 in propeller (Allen et al. 2000; PVS L285-300, L377).
    propeller = Propeller(
        diameter=0.14,
        kt_0=0.4566,
        kt_at_j_max=0.1798,
        kq_0=0.0700,
        kq_at_j_max=0.0312,
        j_max=0.6632,
        wake_fraction=1 - 0.944,
        thrust_deduction=0.1,
        roll_torque_factor=0.1,  # PVS L377: "scaled down by a factor of 10 to match exp. results"
        max_rpm=1525.0,  # PVS L127
        time_constant=1.0,  # PVS L129
    )
    base = FossenParams(
        rho=rho,
        gravity=g,
        mass=mass,
        volume=mass / rho,  # neutrally buoyant: B = W (PVS L161)
        inertia_cg=(ixx, iyy, iyy),
        r_cg=r_cg,
        r_cb=(0.0, 0.0, 0.0),  # PVS L142
        added_mass=added,
        # PVS L327-334 zero these C_A terms (the Munk moments and the surge-coupled ones).
        dropped_added_coriolis=((0, 4), (2, 4), (0, 5), (1, 5)),
        linear_damping=damping,
        linear_damping_fade=(3.0, 3.0, 0.0, 0.0, 0.0, 0.0),
        quadratic_damping=(0.0,) * 6,  # PVS has none: hull drag and cross-flow stand in
        hull_length=length,
        hull_diameter=diameter,
        hull_area=hull_area,
        hull_cd0=0.42 * math.pi * b**2 / hull_area,  # PVS L147-148: C_d 0.42 on the frontal area
        hull_oswald=0.7,  # PVS gnc.forceLiftDrag
        crossflow_cd_sway=cd_cross,
        crossflow_cd_heave=0.0,  # PVS gnc.crossFlowDrag acts in sway and yaw only
        crossflow_strips=20,  # PVS gnc.crossFlowDrag
        fins=(rudder, stern),
        propeller=propeller,
    )
    return replaced(base, **overrides)
