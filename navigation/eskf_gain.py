"""The measurement updates' covariance arithmetic, on the filter's P in place.

``update_scalar`` and ``update_vector3`` are the compiled kernels (``navigation._ins``) when
built, else these Python references (``*_python``), which they match to round-off (the
references use numpy's matrix products, whose summation order BLAS chooses):

    update_scalar(P, j0, h, r, y, gate) -> (nis, dx | None)
        H nonzero only at columns j0.. (values h: one, or three for the attitude block).
    update_vector3(P, j0, H | None, Rm, y, gate) -> (nis, dx | None)
        H the 3 x m array at columns j0..j0+m (None: the identity, m = 3); Rm nested 3 x 3.

Both gate on the NIS (``nis <= gate``, so NaN is rejected), apply the standard form
``P - K S K^T`` as ``P - U U^T`` (``U = P H^T L^-T``, ``S = L L^T``) and return ``dx = K y``; P is
not symmetrised here (the scalar update's ``U U^T`` is symmetric exactly).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

Result = tuple[float, list[float] | None]


def update_scalar_python(
    P: np.ndarray, j0: int, h: Sequence[float], r: float, y: float, gate: float
) -> Result:
    if len(h) == 1:
        col = P[:, j0]
        h0 = h[0]
        if h0 != 1.0:
            col = col * h0
        S = float(col[j0]) * h0 + r
    else:
        col = P[:, j0 : j0 + 3] @ h
        c0, c1, c2 = col[j0 : j0 + 3].tolist()
        S = h[0] * c0 + h[1] * c1 + h[2] * c2 + r
    nis = y * y / S if S > 0.0 else math.nan
    if not nis <= gate:
        return nis, None
    k = 1.0 / math.sqrt(S)
    U = col * k  # P H^T / sqrt(S)
    dx = (U * (y * k)).tolist()  # K y = P H^T y / S
    P -= np.multiply.outer(U, U)  # P - K S K^T, exactly symmetric
    return nis, dx


def update_vector3_python(
    P: np.ndarray,
    j0: int,
    H: np.ndarray | None,
    Rm: Sequence[Sequence[float]],
    y: Sequence[float],
    gate: float,
) -> Result:
    if H is None:
        PHt = P[:, j0 : j0 + 3]
        HPHt = PHt[j0 : j0 + 3].tolist()
    else:
        PHt = P[:, j0 : j0 + H.shape[1]] @ H.T
        HPHt = (H @ PHt[j0 : j0 + H.shape[1]]).tolist()
    # S = H P H^T + Rm = L L^T (Cholesky, in floats; lower triangle of S).
    s00 = HPHt[0][0] + Rm[0][0]
    s10 = HPHt[1][0] + Rm[1][0]
    s11 = HPHt[1][1] + Rm[1][1]
    s20 = HPHt[2][0] + Rm[2][0]
    s21 = HPHt[2][1] + Rm[2][1]
    s22 = HPHt[2][2] + Rm[2][2]
    if not s00 > 0.0:
        return math.nan, None
    l00 = math.sqrt(s00)
    l10, l20 = s10 / l00, s20 / l00
    d = s11 - l10 * l10
    if not d > 0.0:
        return math.nan, None
    l11 = math.sqrt(d)
    l21 = (s21 - l20 * l10) / l11
    d = s22 - l20 * l20 - l21 * l21
    if not d > 0.0:
        return math.nan, None
    l22 = math.sqrt(d)
    # L^-1 (lower triangular) and e = L^-1 y: nis = |e|^2.
    i00, i11, i22 = 1.0 / l00, 1.0 / l11, 1.0 / l22
    i10 = -l10 * i00 * i11
    i21 = -l21 * i11 * i22
    i20 = -(l20 * i00 + l21 * i10) * i22
    y0, y1, y2 = y
    e0 = i00 * y0
    e1 = i10 * y0 + i11 * y1
    e2 = i20 * y0 + i21 * y1 + i22 * y2
    nis = e0 * e0 + e1 * e1 + e2 * e2
    if not nis <= gate:
        return nis, None
    U = PHt @ np.array(((i00, i10, i20), (0.0, i11, i21), (0.0, 0.0, i22)))  # P H^T L^-T
    dx = (U @ (e0, e1, e2)).tolist()  # K y = P H^T S^-1 y
    P -= U @ U.T  # P - K S K^T
    return nis, dx


try:
    from navigation._ins import update_scalar, update_vector3
except ImportError:  # not built: the references
    update_scalar, update_vector3 = update_scalar_python, update_vector3_python
