"""Random problems and independent reference solutions shared by test_variants.py and
test_variants_closed_form.py (written with NumPy/SciPy only, never with qprr's formulas)."""

from __future__ import annotations

import numpy as np

import qprr

BACKENDS = qprr.installed_backends()
SHAPES = [(6, 7), (3, 5), (6, 6), (6, 3)]  # fat, fat, square, tall
KINDS = [
    "moore_penrose",
    "damped",
    "damped_wx",
    "weighted",
    "damped_weighted",
    "damped_weighted_wx",
]


# --- random problems ----------------------------------------------------------------------


def orthogonal(rng: np.random.Generator, k: int) -> np.ndarray:
    Q, R = np.linalg.qr(rng.standard_normal((k, k)))
    return Q * np.sign(np.diag(R))


def random_jacobian(
    rng: np.random.Generator, m: int, n: int, lo: float = 0.2, hi: float = 5.0
) -> np.ndarray:
    """m×n of full rank with singular values log-uniform in [lo, hi] (condition ≤ hi/lo)."""
    r = min(m, n)
    s = np.exp(rng.uniform(np.log(lo), np.log(hi), r))
    return orthogonal(rng, m)[:, :r] @ np.diag(s) @ orthogonal(rng, n)[:, :r].T


def random_spd(rng: np.random.Generator, n: int, lo: float = 0.2, hi: float = 5.0) -> np.ndarray:
    Q = orthogonal(rng, n)
    W = Q @ np.diag(np.exp(rng.uniform(np.log(lo), np.log(hi), n))) @ Q.T
    return 0.5 * (W + W.T)


def sqrtm_spd(W: np.ndarray) -> np.ndarray:
    """Symmetric square root W^{1/2} of an SPD matrix."""
    w, V = np.linalg.eigh(W)
    return V @ np.diag(np.sqrt(w)) @ V.T


class Problem:
    """A random (J, ξ, W, W_x, ρ) drawn from one seed."""

    def __init__(self, seed: int, shape: tuple[int, int], rho: float) -> None:
        rng = np.random.default_rng(seed)
        m, n = shape
        self.J = random_jacobian(rng, m, n)
        self.xi = rng.standard_normal(m)
        self.W = random_spd(rng, n)
        self.Wx = random_spd(rng, m)
        self.rho = rho

    def variant(self, kind: str) -> qprr.Variant:
        return {
            "moore_penrose": lambda: qprr.MoorePenrose(),
            "damped": lambda: qprr.Damped(rho=self.rho),
            "damped_wx": lambda: qprr.Damped(rho=self.rho, Wx=self.Wx),
            "weighted": lambda: qprr.Weighted(W=self.W),
            "damped_weighted": lambda: qprr.DampedWeighted(W=self.W, rho=self.rho),
            "damped_weighted_wx": lambda: qprr.DampedWeighted(W=self.W, rho=self.rho, Wx=self.Wx),
        }[kind]()

    def reference(self, kind: str) -> np.ndarray:
        J, xi = self.J, self.xi
        m, n = J.shape
        if kind == "moore_penrose":
            return ref_moore_penrose(J, xi)
        if kind == "weighted":
            return ref_weighted(J, xi, self.W)
        W = self.W if kind.startswith("damped_weighted") else np.eye(n)
        Wx = self.Wx if kind.endswith("_wx") else np.eye(m)
        return ref_damped_weighted(J, xi, self.rho, W, Wx)


# --- independent reference solutions ------------------------------------------------------


def ref_moore_penrose(J: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """J⁺ξ by the SVD (NumPy's pinv)."""
    return np.linalg.pinv(J) @ xi


def ref_weighted(J: np.ndarray, xi: np.ndarray, W: np.ndarray) -> np.ndarray:
    """Fat J: KKT of min ½xᵀWx s.t. Jx = ξ. Square/tall: the least-squares solution."""
    m, n = J.shape
    if m >= n:
        return np.linalg.lstsq(J, xi, rcond=None)[0]
    K = np.block([[W, J.T], [J, np.zeros((m, m))]])
    return np.linalg.solve(K, np.concatenate([np.zeros(n), xi]))[:n]


def ref_damped_weighted(
    J: np.ndarray, xi: np.ndarray, rho: float, W: np.ndarray, Wx: np.ndarray
) -> np.ndarray:
    """lstsq of [Wx^{1/2} J; ρ W^{1/2}] x = [Wx^{1/2} ξ; 0]."""
    Sx, S = sqrtm_spd(Wx), sqrtm_spd(W)
    A = np.vstack([Sx @ J, rho * S])
    b = np.concatenate([Sx @ xi, np.zeros(J.shape[1])])
    return np.linalg.lstsq(A, b, rcond=None)[0]


def close(x: np.ndarray, ref: np.ndarray, tol: float) -> bool:
    return float(np.max(np.abs(x - ref))) <= tol * max(1.0, float(np.max(np.abs(ref))))
