"""Discrete operator of the plane-shear scheme in numpy: Laplacian, face mobility, the rate of
the semi-discrete system, its linear stability and the explicit step limit (independent of
FiPy, used to check the FiPy Newton update and the stability of returned states)."""

from __future__ import annotations

import numpy as np

__all__ = ["linear_growth_rate", "explicit_stable_dt"]


# ---------------------------------------------------------------------------------------------

def _mobility(phi: np.ndarray) -> np.ndarray:
    """1/phi at the interior faces (arithmetic face average of phi)."""
    return 1.0 / (0.5 * (phi[1:] + phi[:-1]))


def _laplacian(g: np.ndarray, dx: float) -> np.ndarray:
    """Cell Laplacian with d gamma/dz = 0 at the walls (as FiPy's zero-flux inner condition)."""
    lap = np.empty_like(g)
    lap[1:-1] = (g[2:] - 2 * g[1:-1] + g[:-2]) / dx ** 2
    lap[0] = (g[1] - g[0]) / dx ** 2
    lap[-1] = (g[-2] - g[-1]) / dx ** 2
    return lap


def _rate(S: np.ndarray, mf: np.ndarray, dx: float) -> np.ndarray:
    """d gamma/dt = d/dz [M dS/dz] with zero flux at the walls (finite volumes)."""
    flux = np.zeros(S.size + 1)
    flux[1:-1] = mf * np.diff(S) / dx
    return np.diff(flux) / dx


def linear_growth_rate(dtau: np.ndarray, phi: np.ndarray, dx: float, kxi2: float) -> float:
    r"""Largest growth rate of zero-mean perturbations of the semi-discrete system.

    The Jacobian is J = -G^T M G B with G the face difference operator, M = diag(1/phi_f) and
    B = diag(tau') - K xi^2 Lap; since A = G^T M G is symmetric positive semi-definite (null
    space: the constant, i.e. the conserved mean), J has the real spectrum of
    -A^{1/2} B A^{1/2} on range(A). Returns max(eig) [1/time, scaled]; > 0 means unstable.
    Dense: O(n^3), used for n <= 2000.
    """
    n = dtau.size
    G = (np.eye(n, k=1)[:-1] - np.eye(n)[:-1]) / dx
    A = G.T @ (_mobility(phi)[:, None] * G)
    L = np.zeros((n, n))
    for i in range(n):
        e = np.zeros(n)
        e[i] = 1.0
        L[:, i] = _laplacian(e, dx)
    B = np.diag(dtau) - kxi2 * L
    B = 0.5 * (B + B.T)
    lam, V = np.linalg.eigh(A)
    keep = lam > 1e-12 * lam.max()
    Vh = V[:, keep] * np.sqrt(lam[keep])
    C = Vh.T @ B @ Vh
    return float(-np.linalg.eigvalsh(0.5 * (C + C.T)).min())


def explicit_stable_dt(dtau: np.ndarray, phi: np.ndarray, dx: float, kxi2: float) -> float:
    """Forward-Euler limit (von Neumann, grid-scale mode k = 2/dz) of the same discretisation:
    dt < 2 / max(M (4/dz^2) (tau'+ + 4 K xi^2 / dz^2))."""
    lam = (1.0 / np.min(phi)) * (4.0 / dx ** 2) * (max(float(np.max(dtau)), 0.0)
                                                  + 4.0 * kxi2 / dx ** 2)
    return 2.0 / lam


