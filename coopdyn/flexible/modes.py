"""Free-free modal analysis and modal damping (paper §III.B: the object is modelled with free boundaries)."""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from coopdyn.errors import ModelError

RIGID_TOL = 1e-6
"""A rigid-body eigenvalue must satisfy |ω²| <= RIGID_TOL · (first elastic ω²) + ROUNDOFF · (largest ω²)."""

ROUNDOFF = 1e4 * np.finfo(float).eps
"""Round-off floor of the rigid-body eigenvalues of eigh(K, M), relative to the largest eigenvalue."""


def free_free_modes(
    K: np.ndarray,
    M: np.ndarray,
    n_rigid: int,
    n_modes: int | None = None,
    max_frequency_hz: float | None = None,
    rigid_modes: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Elastic modes of a free structure: ``scipy.linalg.eigh(K, M)``, rigid-body modes checked and removed.

    K, M (ndof, ndof) symmetric, M positive definite; ``n_rigid`` rigid-body modes expected (6 spatial,
    3 planar). Keeps the ``n_modes`` lowest elastic modes, or (when ``n_modes`` is None) those below
    ``max_frequency_hz``. Returns (omega2 (N,) rad²/s², Phi (ndof, N)) with ``Φᵀ M Φ = I``, ``Φᵀ K Φ = diag(ω²)``.

    ``rigid_modes`` (ndof, n_rigid), when given, are the exact rigid motions: the elastic modes are then
    M-projected off them (eigh leaves ~1e-11 of them, from round-off in the near-zero cluster) and re-normalised.
    """
    lam, vec = scipy.linalg.eigh(K, M)
    n_elastic = len(lam) - n_rigid
    if n_elastic < 1:
        raise ModelError(f"the FE model has {len(lam)} DOF, not more than its {n_rigid} rigid-body modes")
    first = lam[n_rigid]
    tol = RIGID_TOL * first + ROUNDOFF * abs(lam[-1])
    if first <= tol or np.any(np.abs(lam[:n_rigid]) > tol):
        raise ModelError(
            f"free-free model: expected {n_rigid} rigid-body modes near 0, got ω² = {lam[: n_rigid + 1]} "
            "(is the structure connected and unconstrained?)"
        )
    lam, vec = lam[n_rigid:], vec[:, n_rigid:]
    if n_modes is not None:
        if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or n_modes < 0:
            raise ModelError(f"n_modes must be a non-negative integer, got {n_modes!r}")
        if n_modes > n_elastic:
            raise ModelError(
                f"n_modes={n_modes} exceeds the {n_elastic} elastic modes available (maximum n_modes={n_elastic});"
                " use more elements"
            )
        keep = int(n_modes)
    elif max_frequency_hz is not None:
        f = float(max_frequency_hz)
        if not math.isfinite(f) or f <= 0:
            raise ModelError(f"max_frequency_hz must be finite and > 0, got {max_frequency_hz!r}")
        keep = int(np.sum(np.sqrt(lam) / (2 * np.pi) < f))
    else:
        keep = n_elastic
    phi = vec[:, :keep]
    if rigid_modes is not None and keep:
        Rm = np.asarray(rigid_modes, dtype=float)
        MR = M @ Rm
        phi = phi - Rm @ np.linalg.solve(Rm.T @ MR, MR.T @ phi)
        phi = phi / np.sqrt(np.einsum("in,in->n", phi, M @ phi))
    return lam[:keep].copy(), np.ascontiguousarray(phi)


def modal_damping(omega2: np.ndarray, ratio) -> np.ndarray:
    """Modal damping ``D_ee = diag(2 ζ_i ω_i)`` (N, N) of mass-normalised modes; ``ratio`` scalar or (N,)."""
    omega = np.sqrt(np.maximum(omega2, 0.0))
    zeta = np.broadcast_to(np.asarray(ratio, dtype=float), omega.shape) if np.ndim(ratio) == 0 else ratio
    zeta = np.asarray(zeta, dtype=float)
    if zeta.shape != omega.shape:
        raise ModelError(f"damping_ratio must be a scalar or have {len(omega)} entries (one per mode), got {ratio!r}")
    if not np.all(np.isfinite(zeta)) or np.any(zeta < 0):
        raise ModelError(f"damping_ratio must be finite and >= 0, got {ratio!r}")
    return np.diag(2.0 * zeta * omega)


def rayleigh_damping(alpha: float, beta: float, Phi: np.ndarray, M: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Rayleigh damping ``Φᵀ (α M + β K) Φ`` (N, N) projected on the modes."""
    for name, v in (("rayleigh alpha", alpha), ("rayleigh beta", beta)):
        if not math.isfinite(float(v)) or float(v) < 0:
            raise ModelError(f"{name} must be finite and >= 0, got {v!r}")
    D = Phi.T @ (alpha * M + beta * K) @ Phi
    return 0.5 * (D + D.T)
