"""The error-state layout and the aggregated transition of the ESKF's covariance propagation.

The per-sample discrete transition is in :mod:`navigation.eskf`'s docstring.

Lazy covariance: ``predict`` only records the nominal rotation ``R_i`` and the nav-frame
increment ``a_i = R_i dv_i`` of each sample; every ``covariance_every`` samples (and before an
update, a change of ``dt``, or a read of ``P``) :meth:`ErrorStateEKF._propagate` applies the
product of the N per-sample transitions in one ``F P F^T + Q``. With the nav-frame attitude
error ``phi_i = R_i dtheta_i`` (which the attitude rows leave constant but for the gyro bias), the
product is, with ``T = N dt``, ``w_i = (N - i - 1/2) dt``, ``pa = phi_a(dt)``, ``pg = phi_g(dt)``
and ``G_i = dt sum_{j<i} pg^j R_{j+1}``:

    F[V, TH] = -[S1]x R_0,  S1 = sum a_i          F[P, TH] = -[S2]x R_0,  S2 = sum w_i a_i
    F[V, BA] = -dt sum pa^i R_i                   F[P, BA] = -dt sum w_i pa^i R_i
    F[V, BG] = sum [a_i]x G_i                     F[P, BG] = sum w_i [a_i]x G_i
    F[TH, TH] = R_N^T R_0 (= prod Exp(dtheta_i)^T)  F[TH, BG] = -R_N^T G_N
    F[P, V] = T I,  bias blocks phi(T) I

This is the exact product of the per-sample transitions; the code takes ``G_i = i dt R_0`` in the
two second-order F[., BG] blocks (``[S3]x R_0``, ``[S4]x R_0`` with ``S3 = sum i dt a_i``,
``S4 = sum w_i i dt a_i``; the neglected rotation within one interval changed P by ~2e-10
relative in the tests) and is exact to round-off elsewhere. The process noise keeps
the direct terms: accelerometer white noise ``q_v = vrw^2 dt`` per sample gives
``Qvv = N q_v``, ``Qpv = sum w_i q_v``, ``Qpp = sum w_i^2 q_v``; attitude ``N arw^2 dt``;
biases ``sum_i phi^(2 i) q_dt`` (= ``bias_discrete(kind, T)``'s q); each per-sample term floored
at ``min_variance`` as in the per-sample filter. (Left out:
the second-order paths of the gyro and bias noise into v and p within one interval.) With
``covariance_every = 1`` this is the per-sample propagation.

Optional DVL velocity bias (``dvl_bias_sd > 0``): 3 more states, body frame, last (``_BD``,
indices 15:18), a random constant: F[BD, BD] = I with no coupling, and no process noise but
the ``min_variance`` floor per sample (``Q[BD, BD] = N min_variance I``), like the other states.

Here: the state layout (``STATE_SIZE``, the base 15, and the block slices), :class:`_Interval`
(the constants of one aggregated step over N samples: the history weights ``W``, ``F0``, ``Q``
and ``index``, where :meth:`ErrorStateEKF._propagate` writes its blocks of F, ``_F_INDEX`` for
15 states).
"""

from __future__ import annotations

import numpy as np

from navigation.imu_model import ImuErrorModel
from navigation.mat9 import _mul9, _skew_mul, _tmul

__all__ = ["STATE_SIZE"]

STATE_SIZE = 15
_P, _V, _TH, _BA, _BG = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12), slice(12, 15)
_BD = slice(15, 18)  # the optional DVL velocity bias (body frame)
DVL_BIAS_STATE_SIZE = 18


class _Interval:
    """The n-dependent constants of one aggregated propagation over n samples of period dt."""

    __slots__ = ("F0", "Q", "W", "gn", "index")

    def __init__(
        self, n: int, dt: float, imu: ImuErrorModel, mv: float, size: int = STATE_SIZE
    ) -> None:
        T = n * dt
        i = np.arange(n, dtype=float)
        w = (n - i - 0.5) * dt  # weight of sample i's increment in the position
        phi_a1 = imu.bias_discrete("accel", dt)[0]
        phi_g1 = imu.bias_discrete("gyro", dt)[0]
        pa = phi_a1**i
        # Rows over the history [R_i (9), a_i (3)], i = 0..n-1. On the R part: -Rp, -Rs and
        # -G_n without its R_n term (G_n = dt sum_{i=1}^{n} pg^(i-1) R_i); on the a part:
        # -S2, -S1, S4 = sum w_i i dt a_i and S3 = sum i dt a_i (see ErrorStateEKF._propagate).
        W = np.zeros((7, n))
        W[0] = -dt * w * pa
        W[1] = -dt * pa
        W[2, 1:] = -dt * phi_g1 ** (i[1:] - 1.0)
        W[3] = -w
        W[4] = -1.0
        W[5] = w * i * dt
        W[6] = i * dt
        self.W = W
        self.gn = -dt * phi_g1 ** (n - 1)  # the R_n term of -R_n^T G_n: a multiple of I
        phi_a = imu.bias_discrete("accel", T)[0]
        phi_g = imu.bias_discrete("gyro", T)[0]
        eye3 = np.eye(3)
        F0 = np.eye(size)  # F[BD, BD] = I: a random constant
        F0[_P, _V] = T * eye3
        F0[_BA, _BA] = phi_a * eye3
        F0[_BG, _BG] = phi_g * eye3
        self.F0 = F0
        # R n_a has covariance q_v I for any R (isotropic), so Q needs no rotation.
        q_v = max(imu.accel_vrw**2 * dt, mv)
        Q = np.zeros((size, size))
        Q[_V, _V] = n * q_v * eye3
        Q[_P, _V] = Q[_V, _P] = float(w.sum()) * q_v * eye3
        Q[_P, _P] = float((w * w).sum()) * q_v * eye3
        Q[_TH, _TH] = n * max(imu.gyro_arw**2 * dt, mv) * eye3
        # Bias driving noise: the per-sample (floored) noises carried through phi to the end of
        # the interval, sum_i phi^(2 i) max(q_dt, mv); without the floor this is q(T) of
        # bias_discrete(kind, T) (exactly, for a GM or a random walk alone).
        for blk, kind in ((_BA, "accel"), (_BG, "gyro")):
            phi1, q1 = imu.bias_discrete(kind, dt)
            Q[blk, blk] = max(q1, mv) * float(np.sum(phi1 ** (2.0 * i))) * eye3
        if size > STATE_SIZE:  # no driving noise: only the per-sample floor, as for the others
            Q[_BD, _BD] = n * mv * eye3
        self.Q = Q
        self.index = _F_INDEX if size == STATE_SIZE else _F_INDEX18


def _block_index(blocks: tuple[tuple[int, int], ...], size: int = STATE_SIZE) -> np.ndarray:
    """Flat indices into a size x size array of the 3 x 3 blocks at (row, col), row-major each."""
    return np.array([(r + j) * size + c + m for r, c in blocks for j in range(3) for m in range(3)])


# The order of the values _propagate writes: F[P,TH], F[V,TH], F[P,BG], F[V,BG], F[P,BA],
# F[V,BA], F[TH,TH], F[TH,BG].
_F_BLOCKS = ((0, 6), (3, 6), (0, 12), (3, 12), (0, 9), (3, 9), (6, 6), (6, 12))
_F_INDEX = _block_index(_F_BLOCKS)
_F_INDEX18 = _block_index(_F_BLOCKS, DVL_BIAS_STATE_SIZE)


def assemble_transition_python(
    F: np.ndarray,
    index: np.ndarray,
    W: np.ndarray,
    hist: list[float],
    G: tuple[float, ...] | None,
    RN: tuple[float, ...],
    gn: float,
) -> None:
    """Write the aggregated transition's blocks (``_F_BLOCKS``) into ``F`` (a copy of F0) at
    ``index``, from the history ``hist`` (R_i and a_i, 12 floats per sample), its weights ``W``,
    the pending reset ``G`` (None: none) and the rotation ``RN`` at the interval's end."""
    n = len(hist) // 12
    Z = (W @ np.array(hist).reshape(n, 12)).tolist()
    R0 = hist[:9]
    # A pending reset Gf right-multiplies F: only the attitude columns, R_0 -> R_0 G.
    R0G = R0 if G is None else _mul9(R0, G)
    s2, s1, s4, s3 = Z[3], Z[4], Z[5], Z[6]
    F.put(
        index,
        [
            *_skew_mul(s2[9], s2[10], s2[11], R0G),  # -[S2]x R_0
            *_skew_mul(s1[9], s1[10], s1[11], R0G),  # -[S1]x R_0
            *_skew_mul(s4[9], s4[10], s4[11], R0),
            *_skew_mul(s3[9], s3[10], s3[11], R0),
            *Z[0][:9],  # -Rp
            *Z[1][:9],  # -Rs
            *_tmul(RN, R0G),  # R_N^T R_0
            *_tmul(RN, Z[2][:9], gn),  # -R_N^T G_N
        ],
    )


try:  # the compiled kernel (navigation/_ins.c), equal to the reference to round-off
    from navigation._ins import assemble_transition
except ImportError:
    assemble_transition = assemble_transition_python
