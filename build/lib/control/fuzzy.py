"""Zero-order Takagi-Sugeno fuzzy controller (paper Table 1, Eq. 15-16).

Two inputs, the error ``e`` and its rate ``de/dt``, each with five sets NB NS Z PS PB; seven
crisp output singletons NVB..PVB; weighted-average defuzzification
``tau = sum_i k_i mu_i / sum_i mu_i`` saturated to ``+-output_limit`` (200 N m).

What the paper does not give, and what is chosen here (all are constructor parameters):

* **Membership shape** ``shape="triangle"`` (default): each set is a triangle whose feet are the
  neighbouring set centres (a Ruspini partition: memberships sum to 1), and the two outer sets
  are *saturating shoulders* (membership 1 beyond the outer centre). ``shape="gaussian"`` is
  offered as an alternative (Gaussians crossing at 0.5 midway between centres, outer sets
  shouldered); it fires all 25 rules and is about 5x slower.
* **Spacing** ``e_centers`` / ``de_centers``: the five centres of each input. Default uniform
  over the paper's universes: e = 0, +-pi/2, +-pi and de/dt = 0, +-1.5, +-3.
* **t-norm** ``tnorm="product"`` (default) or ``"min"`` for the AND of the two antecedents.
  Product is the usual AND for Sugeno systems (it is MATLAB's ``sugfis`` default) and with
  triangles it makes the controller a bilinear interpolation of the rule table.
* **Input scaling** ``gain_e``, ``gain_de``: the standard fuzzy-PD scaling factors; the FLC sees
  ``(gain_e * e, gain_de * de)``, clipped to the universes by the shoulders.
  ``paper_*()`` is the literal reading (unit gains); ``calibrated_*()`` uses the named constants
  ``CALIBRATED_PITCH_SCALING`` / ``CALIBRATED_YAW_SCALING`` (see there for their provenance).

Performance: with triangles only two adjacent sets fire per input, so at most four rules fire.
The hot path uses plain float math and a nested-tuple singleton table, no numpy; see
:func:`benchmark_eval_us`.
"""

from __future__ import annotations

import itertools
import json
import math
import timeit
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

from control.angles import wrap_angle

__all__ = [
    "CALIBRATED_PITCH_SCALING",
    "CALIBRATED_YAW_SCALING",
    "DE_CENTERS",
    "E_CENTERS",
    "INPUT_LABELS",
    "OUTPUT_LABELS",
    "PITCH_SINGLETONS",
    "RULE_TABLE",
    "YAW_SINGLETONS",
    "FuzzyController",
    "benchmark_eval_us",
]

INPUT_LABELS: tuple[str, ...] = ("NB", "NS", "Z", "PS", "PB")
OUTPUT_LABELS: tuple[str, ...] = ("NVB", "NB", "NS", "Z", "PS", "PB", "PVB")

# Table 1 of the paper: row = error e, column = error rate de/dt.
# fmt: off
RULE_TABLE: tuple[tuple[str, ...], ...] = (
    #  de/dt:  NB     NS     Z      PS     PB          e
    (        "NVB", "NVB", "NB",  "NS",  "PS"),   #  NB
    (        "NVB", "NB",  "NS",  "PS",  "PS"),   #  NS
    (        "NB",  "NS",  "Z",   "PS",  "PB"),   #  Z
    (        "NS",  "NS",  "PS",  "PB",  "PVB"),  #  PS
    (        "NS",  "PS",  "PB",  "PVB", "PVB"),  #  PB
)
# fmt: on

# Output singletons (N m), signs restored symmetric (paper-notes.md), order NVB..PVB.
PITCH_SINGLETONS: tuple[float, ...] = (-200.0, -175.0, -100.0, 0.0, 100.0, 175.0, 200.0)
YAW_SINGLETONS: tuple[float, ...] = (-200.0, -100.0, -50.0, 0.0, 50.0, 100.0, 200.0)

# Literal universes: e on [-pi, pi] (rad), de/dt on [-3, 3] (rad/s), uniform centres.
E_CENTERS: tuple[float, ...] = (-math.pi, -math.pi / 2, 0.0, math.pi / 2, math.pi)
DE_CENTERS: tuple[float, ...] = (-3.0, -1.5, 0.0, 1.5, 3.0)

# Calibrated input scaling factors (gain_e, gain_de), one pair per axis.
# Provenance: ``python -m control.calibrate_1dof`` (seeded scipy differential evolution, seed 0)
# on the paper's decoupled 1-DOF models at zero surge speed (m55 = m66 = 80, Mq = Nr = 50,
# Mqq = Nrr = 100, restoring 0), control period 0.01 s, 10 s steps theta_d = 0.52 rad and
# psi_d = 0.57 rad from 0, objective :func:`control.step_metrics.itae_objective`, default
# shape/t-norm (triangle, product). Preliminary: the lead re-tunes them on the MuJoCo vehicle
# with ``uuv-sim tune-flc``, which writes a parameter file read by ``FuzzyController.from_params``.
# Found (gain_e, gain_de): pitch (14.9446, 4.84281), yaw (13.4679, 5.52578); kept to 3 digits.
CALIBRATED_PITCH_SCALING: tuple[float, float] = (14.9, 4.84)
CALIBRATED_YAW_SCALING: tuple[float, float] = (13.5, 5.53)

_SHAPES = ("triangle", "gaussian")
_TNORMS = ("product", "min")


@dataclass(frozen=True)
class FlcParams:
    """Every parameter of a :class:`FuzzyController`, as plain JSON/TOML-friendly values."""

    singletons: tuple[float, ...]
    gain_e: float = 1.0
    gain_de: float = 1.0
    e_centers: tuple[float, ...] = E_CENTERS
    de_centers: tuple[float, ...] = DE_CENTERS
    shape: str = "triangle"
    tnorm: str = "product"
    output_limit: float = 200.0
    wrap_error: bool = False
    rules: tuple[tuple[str, ...], ...] = field(default=RULE_TABLE)
    name: str = ""


class FuzzyController:
    """Zero-order Takagi-Sugeno FLC; ``ctrl(error, error_rate) -> torque`` (N m).

    Args:
        singletons: the seven output values NVB, NB, NS, Z, PS, PB, PVB.
        gain_e, gain_de: input scaling; the rule base sees ``gain_e * e`` and ``gain_de * de``.
        e_centers, de_centers: five increasing set centres per input (the spacing).
        shape: ``"triangle"`` (shouldered uniform-partition triangles) or ``"gaussian"``.
        tnorm: ``"product"`` or ``"min"`` for the rule AND.
        output_limit: saturation of the output (N m).
        wrap_error: wrap ``e`` to [-pi, pi) before scaling (yaw).
        rules: 5x5 table of output labels, rows = e set, columns = de set (default Table 1).
        name: free text kept in the parameter file.
    """

    def __init__(
        self,
        singletons: tuple[float, ...] | list[float],
        gain_e: float = 1.0,
        gain_de: float = 1.0,
        e_centers: tuple[float, ...] | list[float] = E_CENTERS,
        de_centers: tuple[float, ...] | list[float] = DE_CENTERS,
        shape: str = "triangle",
        tnorm: str = "product",
        output_limit: float = 200.0,
        wrap_error: bool = False,
        rules: tuple[tuple[str, ...], ...] | list[list[str]] = RULE_TABLE,
        name: str = "",
    ) -> None:
        singletons = tuple(float(v) for v in singletons)
        e_centers = tuple(float(v) for v in e_centers)
        de_centers = tuple(float(v) for v in de_centers)
        rules = tuple(tuple(str(c) for c in row) for row in rules)
        if len(singletons) != len(OUTPUT_LABELS):
            raise ValueError(f"need {len(OUTPUT_LABELS)} singletons, got {len(singletons)}")
        for label, c in (("e_centers", e_centers), ("de_centers", de_centers)):
            if len(c) != 5 or any(b <= a for a, b in itertools.pairwise(c)):
                raise ValueError(f"{label} must be 5 strictly increasing values, got {c}")
        if len(rules) != 5 or any(len(r) != 5 for r in rules):
            raise ValueError("rules must be a 5x5 table")
        for row in rules:
            for lab in row:
                if lab not in OUTPUT_LABELS:
                    raise ValueError(f"unknown output label {lab!r} in rules")
        if shape not in _SHAPES:
            raise ValueError(f"shape must be one of {_SHAPES}, got {shape!r}")
        if tnorm not in _TNORMS:
            raise ValueError(f"tnorm must be one of {_TNORMS}, got {tnorm!r}")
        if not (gain_e > 0 and gain_de > 0 and output_limit > 0):
            raise ValueError("gain_e, gain_de and output_limit must be positive")
        self.params = FlcParams(
            singletons=singletons,
            gain_e=float(gain_e),
            gain_de=float(gain_de),
            e_centers=e_centers,
            de_centers=de_centers,
            shape=shape,
            tnorm=tnorm,
            output_limit=float(output_limit),
            wrap_error=bool(wrap_error),
            rules=rules,
            name=name,
        )
        # Hot-path constants.
        index = {lab: i for i, lab in enumerate(OUTPUT_LABELS)}
        self._k: tuple[tuple[float, ...], ...] = tuple(
            tuple(singletons[index[lab]] for lab in row) for row in rules
        )
        self._ge = float(gain_e)
        self._gde = float(gain_de)
        self._ec = e_centers
        self._dc = de_centers
        self._einv = tuple(1.0 / (b - a) for a, b in itertools.pairwise(e_centers))
        self._dinv = tuple(1.0 / (b - a) for a, b in itertools.pairwise(de_centers))
        self._min = tnorm == "min"
        self._gauss = shape == "gaussian"
        self._lim = float(output_limit)
        self._wrap = bool(wrap_error)
        # Gaussian widths: neighbours cross at 0.5 midway for uniform spacing.
        fwhm = 2.0 * math.sqrt(2.0 * math.log(2.0))
        self._esig = (e_centers[-1] - e_centers[0]) / 4.0 / fwhm
        self._dsig = (de_centers[-1] - de_centers[0]) / 4.0 / fwhm

    # ------------------------------------------------------------------ set-ups
    @classmethod
    def paper_pitch(cls, **overrides: Any) -> FuzzyController:
        """Literal reading, pitch: unit scaling, uniform centres, pitch singletons."""
        kw: dict[str, Any] = {"singletons": PITCH_SINGLETONS, "name": "paper_pitch"}
        kw.update(overrides)
        return cls(**kw)

    @classmethod
    def paper_yaw(cls, **overrides: Any) -> FuzzyController:
        """Literal reading, yaw: unit scaling, uniform centres, yaw singletons, wrapped error."""
        kw: dict[str, Any] = {"singletons": YAW_SINGLETONS, "wrap_error": True, "name": "paper_yaw"}
        kw.update(overrides)
        return cls(**kw)

    @classmethod
    def calibrated_pitch(cls, **overrides: Any) -> FuzzyController:
        """Pitch FLC with ``CALIBRATED_PITCH_SCALING`` (the missions' default)."""
        ge, gde = CALIBRATED_PITCH_SCALING
        kw: dict[str, Any] = {"gain_e": ge, "gain_de": gde, "name": "calibrated_pitch"}
        kw.update(overrides)
        return cls.paper_pitch(**kw)

    @classmethod
    def calibrated_yaw(cls, **overrides: Any) -> FuzzyController:
        """Yaw FLC with ``CALIBRATED_YAW_SCALING`` (the missions' default)."""
        ge, gde = CALIBRATED_YAW_SCALING
        kw: dict[str, Any] = {"gain_e": ge, "gain_de": gde, "name": "calibrated_yaw"}
        kw.update(overrides)
        return cls.paper_yaw(**kw)

    # --------------------------------------------------------------- parameters
    def to_params(self) -> dict[str, Any]:
        """All parameters as a JSON/TOML-friendly dict (lists, floats, strings)."""
        d = asdict(self.params)
        d["singletons"] = dict(zip(OUTPUT_LABELS, self.params.singletons, strict=True))
        d["e_centers"] = list(self.params.e_centers)
        d["de_centers"] = list(self.params.de_centers)
        d["rules"] = [list(r) for r in self.params.rules]
        return d

    @classmethod
    def from_params(cls, params: dict[str, Any]) -> FuzzyController:
        """Rebuild from :meth:`to_params` output (or a parameter file's table).

        ``singletons`` may be a list NVB..PVB or a dict label -> value. Missing keys take the
        defaults, except ``singletons`` which may instead be given as ``axis = "pitch"|"yaw"``
        (``axis`` also sets ``wrap_error`` for yaw unless given). Unknown keys are an error.
        """
        p = dict(params)
        allowed = {f.name for f in fields(FlcParams)} | {"axis"}
        unknown = set(p) - allowed
        if unknown:
            raise ValueError(f"unknown FLC parameter(s): {sorted(unknown)}")
        axis = p.pop("axis", None)
        if axis is not None:
            if axis not in ("pitch", "yaw"):
                raise ValueError(f"axis must be 'pitch' or 'yaw', got {axis!r}")
            p.setdefault("singletons", PITCH_SINGLETONS if axis == "pitch" else YAW_SINGLETONS)
            p.setdefault("wrap_error", axis == "yaw")
        if "singletons" not in p:
            raise ValueError("FLC parameters need 'singletons' or 'axis'")
        s = p["singletons"]
        if isinstance(s, dict):
            missing = [lab for lab in OUTPUT_LABELS if lab not in s]
            if missing:
                raise ValueError(f"singletons missing labels {missing}")
            p["singletons"] = [s[lab] for lab in OUTPUT_LABELS]
        return cls(**p)

    @classmethod
    def from_file(cls, path: str | Path) -> FuzzyController:
        """Load a ``.json`` or ``.toml`` parameter file (the table itself, or under ``[flc]``)."""
        path = Path(path)
        text = path.read_text()
        if path.suffix.lower() == ".toml":
            import tomllib

            data = tomllib.loads(text)
        else:
            data = json.loads(text)
        if "flc" in data and isinstance(data["flc"], dict):
            data = data["flc"]
        return cls.from_params(data)

    def __repr__(self) -> str:
        p = self.params
        return (
            f"FuzzyController(name={p.name!r}, gain_e={p.gain_e:.6g}, gain_de={p.gain_de:.6g}, "
            f"shape={p.shape!r}, tnorm={p.tnorm!r})"
        )

    # --------------------------------------------------------------- evaluation
    def __call__(self, error: float, error_rate: float) -> float:
        """Torque for ``error`` (rad) and ``error_rate`` (rad/s), saturated to the limit."""
        if self._wrap and not (-math.pi <= error < math.pi):
            error = wrap_angle(error)
        if self._gauss:
            return self._eval_gaussian(self._ge * error, self._gde * error_rate)
        x = self._ge * error
        y = self._gde * error_rate
        # Locate the two firing sets of each input: set i with 1 - a, set i + 1 with a.
        c0, c1, c2, c3, c4 = self._ec
        if x < c2:
            if x < c1:
                i = 0
                a = 0.0 if x <= c0 else (x - c0) * self._einv[0]
            else:
                i = 1
                a = (x - c1) * self._einv[1]
        elif x < c3:
            i = 2
            a = (x - c2) * self._einv[2]
        else:
            i = 3
            a = 1.0 if x >= c4 else (x - c3) * self._einv[3]
        c0, c1, c2, c3, c4 = self._dc
        if y < c2:
            if y < c1:
                j = 0
                b = 0.0 if y <= c0 else (y - c0) * self._dinv[0]
            else:
                j = 1
                b = (y - c1) * self._dinv[1]
        elif y < c3:
            j = 2
            b = (y - c2) * self._dinv[2]
        else:
            j = 3
            b = 1.0 if y >= c4 else (y - c3) * self._dinv[3]
        a0 = 1.0 - a
        b0 = 1.0 - b
        if self._min:
            w00 = a0 if a0 < b0 else b0
            w01 = a0 if a0 < b else b
            w10 = a if a < b0 else b0
            w11 = a if a < b else b
        else:
            w00 = a0 * b0
            w01 = a0 * b
            w10 = a * b0
            w11 = a * b
        r0 = self._k[i]
        r1 = self._k[i + 1]
        out = (w00 * r0[j] + w01 * r0[j + 1] + w10 * r1[j] + w11 * r1[j + 1]) / (
            w00 + w01 + w10 + w11
        )
        lim = self._lim
        if out > lim:
            return lim
        if out < -lim:
            return -lim
        return out

    def memberships(self, value: float, which: str = "e") -> tuple[float, ...]:
        """Membership degrees of a *scaled* input in NB..PB (``which`` = "e" or "de")."""
        centers = self._ec if which == "e" else self._dc
        if self._gauss:
            sig = self._esig if which == "e" else self._dsig
            return _gauss_memberships(value, centers, sig)
        return _triangle_memberships(value, centers)

    def _eval_gaussian(self, x: float, y: float) -> float:
        mu_e = _gauss_memberships(x, self._ec, self._esig)
        mu_d = _gauss_memberships(y, self._dc, self._dsig)
        num = 0.0
        den = 0.0
        for i in range(5):
            me = mu_e[i]
            row = self._k[i]
            for j in range(5):
                md = mu_d[j]
                w = (me if me < md else md) if self._min else me * md
                num += w * row[j]
                den += w
        out = num / den
        return max(-self._lim, min(self._lim, out))


def _triangle_memberships(x: float, c: tuple[float, ...]) -> tuple[float, ...]:
    mu = [0.0] * 5
    if x <= c[0]:
        mu[0] = 1.0
    elif x >= c[4]:
        mu[4] = 1.0
    else:
        for i in range(4):
            if c[i] <= x <= c[i + 1]:
                a = (x - c[i]) / (c[i + 1] - c[i])
                mu[i] = 1.0 - a
                mu[i + 1] = a
                break
    return tuple(mu)


def _gauss_memberships(x: float, c: tuple[float, ...], sig: float) -> tuple[float, ...]:
    k = -0.5 / (sig * sig)
    mu = [math.exp(k * (x - ck) ** 2) for ck in c]
    if x <= c[0]:
        mu[0] = 1.0
    if x >= c[4]:
        mu[4] = 1.0
    return tuple(mu)


def benchmark_eval_us(n: int = 100_000, controller: FuzzyController | None = None) -> float:
    """Mean cost of one FLC evaluation in microseconds (best of 5 runs of ``n`` calls).

    Uses the calibrated yaw FLC by default on a fixed cycle of 100 inputs spread over the
    universes (so every branch of the set lookup is exercised). Loop overhead is included.
    """
    ctrl = controller if controller is not None else FuzzyController.calibrated_yaw()
    m = 100
    pairs = [(3.5 * math.sin(1.7 * k), 3.2 * math.cos(0.9 * k)) for k in range(m)]
    reps = max(1, n // m)

    def run() -> None:
        f = ctrl
        for _ in range(reps):
            for e, de in pairs:
                f(e, de)

    best = min(timeit.repeat(run, number=1, repeat=5))
    return best / (reps * m) * 1e6
