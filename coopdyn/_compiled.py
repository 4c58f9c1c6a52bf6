"""Compiled (numba) primitives of the hot path: 3-D rotations, a scaled Cholesky solve, and the array form the
compiled functions take.

numba compiles each function once per argument signature and caches the machine code on disk (``cache=True``,
in ``__pycache__``): the first call after an install compiles (about a minute for the whole hot path), later
processes load it (~0.2 s). A
signature includes every array's dtype, layout and read-only flag, so the callers hand over
:func:`as_compiled` arrays only — one signature, one compilation.
"""

from __future__ import annotations

import numba
import numpy as np

_C_CONTIGUOUS_WRITEABLE = 0x0001 | 0x0400  # NPY_ARRAY_C_CONTIGUOUS | NPY_ARRAY_WRITEABLE (ndarray.flags.num)
_FLOAT64 = np.dtype(np.float64)


def as_compiled(value: np.ndarray, dtype: np.dtype = _FLOAT64) -> np.ndarray:
    """``value`` as the compiled functions take it: C-contiguous, writable, of ``dtype`` (copied only if not)."""
    flags = _C_CONTIGUOUS_WRITEABLE
    if type(value) is np.ndarray and value.dtype == dtype and value.flags.num & flags == flags:
        return value
    return np.array(value, dtype=dtype, order="C")


@numba.njit(cache=True)
def cross(a, b):
    """``a × b`` (3,) of two (3,) vectors."""
    return np.array((a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]))


@numba.njit(cache=True)
def rotate6(rotation, a):
    """``blockdiag(R, R) a`` (6, k) for a (6, k) ``a``: twists, wrenches or a Jacobian to other axes."""
    out = np.empty(a.shape)
    out[:3] = matmul(rotation, a[:3])
    out[3:] = matmul(rotation, a[3:])
    return out


@numba.njit(cache=True)
def exp3(phi):
    """``exp3(phi)`` (3, 3), Rodrigues' formula for a rotation vector ``phi`` (3,) (Taylor terms below 1e-4 rad)."""
    angle2 = phi @ phi
    if angle2 < 1e-8:
        a, b = 1.0 - angle2 / 6.0 + angle2 * angle2 / 120.0, 0.5 - angle2 / 24.0 + angle2 * angle2 / 720.0
    else:
        angle = np.sqrt(angle2)
        a, b = np.sin(angle) / angle, (1.0 - np.cos(angle)) / angle2
    x, y, z = phi[0], phi[1], phi[2]
    # I + a φ̂ + b φ̂², φ̂² = φ φᵀ − |φ|² I
    return np.array(
        (
            (1.0 - b * (y * y + z * z), b * x * y - a * z, b * x * z + a * y),
            (b * x * y + a * z, 1.0 - b * (x * x + z * z), b * y * z - a * x),
            (b * x * z - a * y, b * y * z + a * x, 1.0 - b * (x * x + y * y)),
        )
    )


@numba.njit(cache=True)
def small_rotation_log(rotation):
    """``log3(rotation)`` (3,) when its angle is below 1e-3 rad (θ/sin θ = 1 + θ²/6 to 1e-13), else ``inf``: the
    cheap half of a closure check, which defers larger errors to Pinocchio's ``log3``."""
    half = 0.5 * np.array(
        (rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0], rotation[1, 0] - rotation[0, 1])
    )  # sin θ · axis
    sine2 = half @ half
    if sine2 > 1e-6 or rotation[0, 0] + rotation[1, 1] + rotation[2, 2] < 1.0:
        return np.full(3, np.inf)
    return half * (1.0 + sine2 / 6.0)


@numba.njit(cache=True)
def cholesky(matrix):
    """Cholesky factor ``L`` (n, n, lower) of ``D A D`` with the Jacobi scaling ``D = diag(|A_ii|^-1/2)`` (n,) of a
    symmetric ``matrix`` A (n, n), which keeps a mixed-unit (m, rad, modal) system well-equilibrated: returns
    ``(L, D, positive)``, ``positive`` False when A is not positive definite (LAPACK ``potrf``'s ``info > 0``)."""
    n = matrix.shape[0]
    scale = 1.0 / np.sqrt(np.abs(np.diag(matrix)))
    factor = np.zeros((n, n))
    for j in range(n):
        pivot = matrix[j, j] * scale[j] * scale[j]
        for k in range(j):
            pivot -= factor[j, k] * factor[j, k]
        if not pivot > 0.0:
            return factor, scale, False
        factor[j, j] = np.sqrt(pivot)
        for i in range(j + 1, n):
            value = matrix[i, j] * scale[i] * scale[j]
            for k in range(j):
                value -= factor[i, k] * factor[j, k]
            factor[i, j] = value / factor[j, j]
    return factor, scale, True


@numba.njit(cache=True)
def cholesky_solve(factor, scale, rhs):
    """``A⁻¹ rhs`` (n, k) for ``rhs`` (n, k), from :func:`cholesky`'s ``(L, D)``: ``x = D L⁻ᵀ L⁻¹ D rhs``."""
    n, k = rhs.shape
    x = np.empty((n, k))
    for col in range(k):
        for i in range(n):  # L y = D b
            value = scale[i] * rhs[i, col]
            for j in range(i):
                value -= factor[i, j] * x[j, col]
            x[i, col] = value / factor[i, i]
        for i in range(n - 1, -1, -1):  # Lᵀ z = y
            value = x[i, col]
            for j in range(i + 1, n):
                value -= factor[j, i] * x[j, col]
            x[i, col] = value / factor[i, i]
        for i in range(n):
            x[i, col] *= scale[i]
    return x


# Matrix products as loops: numba's ``@`` calls BLAS with ~1–2 µs of fixed cost per product, which dominates at
# the sizes of the hot path (3 × 3 to 28 × 28, ~50 products per model evaluation).
@numba.njit(cache=True)
def matmul(a, b):
    """``a @ b`` (m, n) for a (m, k) and b (k, n), any layouts."""
    m, k = a.shape
    n = b.shape[1]
    out = np.zeros((m, n))
    for i in range(m):
        for p in range(k):
            value = a[i, p]
            for j in range(n):
                out[i, j] += value * b[p, j]
    return out


@numba.njit(cache=True)
def matvec(a, x):
    """``a @ x`` (m,) for a (m, k) and x (k,), any layouts; ``x @ a`` is ``matvec(a.T, x)``."""
    m, k = a.shape
    out = np.empty(m)
    for i in range(m):
        value = 0.0
        for p in range(k):
            value += a[i, p] * x[p]
        out[i] = value
    return out


@numba.njit(cache=True)
def _bounded(array, limit):
    for value in array.flat:
        if not abs(value) <= limit:  # NaN fails too
            return False
    return True


@numba.njit(cache=True)
def state_is_valid(q, dq, twist, qe, dqe, pose, tau, limit, planar):
    """The numeric checks of a state (and torques ``tau``, possibly empty), all at once: every entry of the vectors
    at most ``limit`` in magnitude (finite), ``pose`` (4, 4) a rigid transform (``RᵀR = I`` within 1e-9, det > 0,
    last row ``0 0 0 1``), in the x–y plane within 1e-9 if ``planar``. False sends the caller to the checks that
    name the culprit."""
    for vector in (q, dq, twist, qe, dqe, tau):
        if not _bounded(vector, limit):
            return False
    if not _bounded(pose, limit):
        return False
    for a in range(3):
        for b in range(a, 3):
            gram = pose[0, a] * pose[0, b] + pose[1, a] * pose[1, b] + pose[2, a] * pose[2, b]
            if abs(gram - (1.0 if a == b else 0.0)) > 1e-9:
                return False
    if not (pose[3, 0] == 0.0 and pose[3, 1] == 0.0 and pose[3, 2] == 0.0 and pose[3, 3] == 1.0):
        return False
    determinant = (
        pose[0, 0] * (pose[1, 1] * pose[2, 2] - pose[1, 2] * pose[2, 1])
        - pose[0, 1] * (pose[1, 0] * pose[2, 2] - pose[1, 2] * pose[2, 0])
        + pose[0, 2] * (pose[1, 0] * pose[2, 1] - pose[1, 1] * pose[2, 0])
    )
    if determinant < 0.0:
        return False
    if planar and (
        abs(pose[2, 3]) > 1e-9 or max(abs(pose[2, 0]), abs(pose[2, 1])) > 1e-9 or abs(pose[2, 2] - 1) > 1e-9
    ):
        return False
    return True
