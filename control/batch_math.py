"""Array helpers for the batched controllers: bit-identical twins of the scalar ``math`` path.

The batched modules (:mod:`control.fuzzy_batch`, :mod:`control.pd_batch`,
:mod:`control.surge_batch`, :mod:`control.los_batch`) must return, for each vehicle, exactly
the float the scalar object returns. Plain IEEE arithmetic (+ - * /, sqrt, fmod) is the same
in numpy and in Python, elementwise and unfused, so the scalar expressions are copied term by
term in the same order. Three scalar functions have no numpy equivalent with the same bits:

* :func:`control.angles.wrap_angle` (scalar) uses ``math.fmod`` twice; its array branch uses
  ``np.mod``, which rounds differently. :func:`wrap_angle_like_math` is the fmod form.
* ``math.hypot`` is CPython's own compensated algorithm (``vector_norm`` in
  Modules/mathmodule.c), not libm's ``hypot``; ``np.hypot`` (libm) differs from it by 1 ulp in
  about 0.2 % of random inputs. :func:`hypot_like_math` is a numpy port of CPython's algorithm.
* Python's ``x ** 2`` calls libm ``pow``, which is not always ``x * x`` (about 0.09 % of random
  inputs differ by 1 ulp); ``np.power`` with a *scalar* exponent 2 takes numpy's ``x * x`` fast
  path, with an *array* exponent it calls libm ``pow``. :func:`square_like_pow` does the latter.

``np.arctan``, ``np.arctan2`` and ``np.exp`` call libm on a CPU without AVX-512 (checked:
numpy 2.4, x86-64-v3, 10^6 random inputs each, no difference from ``math``). On an AVX-512
(x86-64-v4) CPU numpy dispatches some of them to its own SIMD kernels, accurate to a few ulp
but not bit-equal to libm. Those functions feed only outputs (psi_d, theta_d, the
beta/alpha diagnostics, the gaussian FLC's torque), never a state, so such a difference would
stay at the ulp level and never accumulate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "PI",
    "TWO_PI",
    "as_vector",
    "check_count",
    "clamp_symmetric",
    "hypot_like_math",
    "square_like_pow",
    "wrap_angle_like_math",
]

PI: float = math.pi
TWO_PI: float = 2.0 * math.pi
_VELTKAMP = 134217729.0  # 2**27 + 1: splits a double into two 26-bit halves
_SMALLEST_NORMAL = 2.2250738585072014e-308  # DBL_MIN


def check_count(items: Sequence[Any], name: str, kind: type | tuple[type, ...]) -> int:
    """``len(items)`` after checking it is >= 1 and every item is a ``kind``."""
    n = len(items)
    if n == 0:
        raise ValueError(f"{name} must hold at least one object, got an empty sequence (N = 0)")
    for k, item in enumerate(items):
        if not isinstance(item, kind):
            names = " or ".join(t.__name__ for t in (kind if isinstance(kind, tuple) else (kind,)))
            raise ValueError(f"{name}[{k}] must be a {names}, got {type(item).__name__}")
    return n


def as_vector(value: Any, n: int, name: str, *, scalar_ok: bool = False) -> np.ndarray:
    """``value`` as a float64 array of shape (n,); with ``scalar_ok`` a scalar is broadcast."""
    a = np.asarray(value, dtype=np.float64)
    if a.ndim == 0 and scalar_ok:
        return np.full(n, float(a))
    if a.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},) (one value per vehicle), got {a.shape}")
    return a


def clamp_symmetric(x: np.ndarray, lim: np.ndarray | float) -> np.ndarray:
    """``lim if x > lim else (-lim if x < -lim else x)`` elementwise, for ``lim > 0``.

    ``minimum(maximum(x, -lim), lim)`` gives the same bits: a NaN propagates (the scalar
    returns it too) and a tie returns the equal bound.
    """
    return np.minimum(np.maximum(x, -lim), lim)


def wrap_angle_like_math(a: np.ndarray) -> np.ndarray:
    """The scalar :func:`control.angles.wrap_angle` elementwise, bit for bit.

    In range [-pi, pi) the value is returned as is; else the two-fmod form of the scalar path.
    Where the scalar ``math.fmod`` raises (an infinite angle) this returns NaN.
    """
    inside = (a >= -PI) & (a < PI)
    if np.count_nonzero(inside) == inside.size:  # the common case; cheaper than .all()
        return a
    with np.errstate(invalid="ignore"):
        wrapped = np.fmod(np.fmod(a + PI, TWO_PI) + TWO_PI, TWO_PI) - PI
    return np.where(inside, a, wrapped)


def square_like_pow(d: np.ndarray) -> np.ndarray:
    """Python's ``d ** 2`` elementwise: libm ``pow`` through an array exponent (module doc)."""
    return np.power(d, np.full(d.shape, 2.0))


def _two_product(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(a*b rounded, its exact rounding error): Dekker's product, as CPython's ``dl_mul``.

    CPython uses ``fma(a, b, -a*b)``; the error of a product is one exact number, so both give
    the same double (no overflow here: the arguments are below 2 in magnitude).
    """
    p = a * b
    t = _VELTKAMP * a
    a_hi = t - (t - a)
    a_lo = a - a_hi
    t = _VELTKAMP * b
    b_hi = t - (t - b)
    b_lo = b - b_hi
    err = a_lo * b_lo - (((p - a_hi * b_hi) - a_lo * b_hi) - a_hi * b_lo)
    return p, err


def hypot_like_math(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``math.hypot(x, y)`` elementwise, bit for bit: CPython's ``vector_norm`` for n = 2.

    Lossless power-of-two scaling, exact squares, compensated sum, one differential correction
    of the square root (CPython 3.11 to 3.14 share this code). Inputs whose larger magnitude is
    below 2**-1023 take CPython's rescaling branch, done here by ``math.hypot`` itself (rare).
    """
    ax = np.abs(x)
    ay = np.abs(y)
    big = np.fmax(ax, ay)  # CPython's running max skips NaN; a NaN is handled below
    _, exp2 = np.frexp(big)
    csum = np.ones_like(big)
    frac1 = np.zeros_like(big)
    frac2 = np.zeros_like(big)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        scale = np.ldexp(1.0, -exp2)  # overflows only in the tiny branch, redone below
        for v in (ax, ay):  # the order of the coordinates matters to the lossy sums
            hi, lo = _two_product(v * scale, v * scale)
            s = csum + hi
            frac2 = frac2 + ((csum - s) + hi)
            csum = s
            frac1 = frac1 + lo
        h = np.sqrt(csum - 1.0 + (frac1 + frac2))
        hi, lo = _two_product(-h, h)
        s = csum + hi
        frac2 = frac2 + ((csum - s) + hi)
        csum = s
        frac1 = frac1 + lo
        corr = csum - 1.0 + (frac1 + frac2)
        h = h + corr / (2.0 * h)
        out = h / scale
    out = np.where(big == 0.0, big, out)
    out = np.where(np.isnan(ax) | np.isnan(ay), np.nan, out)
    out = np.where(np.isinf(big), np.inf, out)  # an infinity wins over a NaN, as in CPython
    tiny = np.flatnonzero(exp2 < -1022)
    for k in tiny:  # max_e < -1023 in CPython's frexp convention
        out[k] = math.hypot(float(x.flat[k]), float(y.flat[k]))
    return out
