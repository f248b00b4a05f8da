"""Linear-quadratic regulator design (pure): the SFS vibration controller of the paper.

For dX/dt = A X + B u (paper eq. 69) minimising the integral of X^T Q X + u^T R u (eq. 70;
the paper's factor 1/2 does not change the gain), the gain is K = R^-1 B^T P (eq. 72,
u = -K X) with P the stabilising solution of the continuous algebraic Riccati equation
A^T P + P A - P B R^-1 B^T P + Q = 0 (eq. 71).

Theorem 2 of the paper (robustness): the closed loop stays stable under a perturbation
Delta A of A (eq. 73) with ||Delta A||_2 < lambda_min(Q + P B R^-1 B^T P) / (2 rho(P)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_are, solve_continuous_lyapunov

from hdfrms_mj.errors import HdfrmsError


@dataclass(frozen=True)
class LQRDesign:
    """Result of :func:`lqr`."""

    K: np.ndarray
    P: np.ndarray
    poles: np.ndarray
    riccati_residual: float  # ||A^T P + P A - P B R^-1 B^T P + Q|| / ||Q||
    robustness_bound: float  # Theorem 2


def _lyapunov(a, w) -> np.ndarray:
    """P with a^T P + P a = -w, by the Kronecker form (small n: 16 unknowns for the SFS)."""
    n = a.shape[0]
    eye, at = np.eye(n), a.T
    # kron(eye, a^T) + kron(a^T, eye), entry for entry (the same products and sums: the same
    # bits), in one broadcast: np.kron costs 40 us a call, four per rescheduled design
    op = (eye[:, None, :, None] * at[None, :, None, :]
          + at[:, None, :, None] * eye[None, :, None, :]).reshape(n * n, n * n)
    return np.linalg.solve(op, -w.reshape(-1)).reshape(n, n)


def _newton_from(A, B, Q, R, Rinv_Bt, P0, tol=1e-11, iterations=8):
    """Newton-Kleinman iterations from a guess P0 whose gain stabilises A (the previous
    pose's solution when the gains are rescheduled): P, or None where P0 does not stabilise
    or the iterations do not reach ``tol`` (relative Riccati residual)."""
    P = np.asarray(P0, float)
    if not np.all(np.linalg.eigvals(A - B @ (Rinv_Bt @ P)).real < 0):
        return None
    q_norm = np.linalg.norm(Q)
    for _ in range(iterations):
        K = Rinv_Bt @ P
        P = _lyapunov(A - B @ K, Q + K.T @ R @ K)
        P = 0.5 * (P + P.T)
        if not np.all(np.isfinite(P)):
            return None
        residual = A.T @ P + P @ A - P @ B @ Rinv_Bt @ P + Q
        if np.linalg.norm(residual) < tol * q_norm:
            return P
    return None


def lqr(A, B, Q, R, P0=None) -> LQRDesign:
    """Gain, Riccati solution, closed-loop poles and the Theorem 2 bound. ``P0``: a
    stabilising guess (e.g. the last solution of a gain schedule) to start Newton-Kleinman
    from, instead of the Schur method (same solution, a tenth of the cost); ignored where it
    does not stabilise or converge."""
    A, B, Q, R = (np.atleast_2d(np.asarray(m, float)) for m in (A, B, Q, R))
    n, m = B.shape
    if A.shape != (n, n) or Q.shape != (n, n) or R.shape != (m, m):
        raise HdfrmsError(f"lqr: shapes A {A.shape}, B {B.shape}, Q {Q.shape}, R {R.shape} "
                          "do not fit")
    Rinv_Bt = np.linalg.solve(R, B.T)
    P = None if P0 is None else _newton_from(A, B, Q, R, Rinv_Bt, P0)
    if P is not None:
        return _design(A, B, Q, Rinv_Bt, P)
    P = solve_continuous_are(A, B, Q, R)
    P = 0.5 * (P + P.T)
    # Newton-Kleinman refinement: badly scaled plants (modes far apart) leave the Schur
    # solution with a residual well above round-off
    for _ in range(3):
        K = Rinv_Bt @ P
        Acl = A - B @ K
        P_new = solve_continuous_lyapunov(Acl.T, -(Q + K.T @ R @ K))
        P_new = 0.5 * (P_new + P_new.T)
        if not np.all(np.isfinite(P_new)):
            break
        P = P_new
    return _design(A, B, Q, Rinv_Bt, P)


def _design(A, B, Q, Rinv_Bt, P) -> LQRDesign:
    K = Rinv_Bt @ P
    residual = A.T @ P + P @ A - P @ B @ Rinv_Bt @ P + Q
    rel = float(np.linalg.norm(residual) / np.linalg.norm(Q))
    bound = float(np.linalg.eigvalsh(Q + P @ B @ Rinv_Bt @ P).min()
                  / (2 * np.abs(np.linalg.eigvalsh(P)).max()))
    return LQRDesign(K=K, P=P, poles=np.linalg.eigvals(A - B @ K), riccati_residual=rel,
                     robustness_bound=bound)
