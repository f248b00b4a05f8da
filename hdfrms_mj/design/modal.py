"""Modal coordinates of link 3 from its hinge angles (the strain-gauge proxy).

In the N-segment chain each rigid piece k spans [x_k, x_{k+1}] (the rigid-finite-element
layout of :func:`hdfrms_mj.plant.model.link3_layout`). Its absolute angle is the root
angle theta3 plus the slope of the deflection, which a rigid piece represents by its chord
(w(x_{k+1}) - w(x_k)) / (x_{k+1} - x_k). A hinge angle is the difference of its two
neighbours' angles, a discrete curvature: theta3 cancels, and for w = Phi^T q

    phi_i = sum_j q_j [psi_{i+1}(Phi_j) - psi_i(Phi_j)] = (D q)_i,

so q is the least-squares solution q = D^+ phi, and q_dot = D^+ phi_dot. As N grows the chords
approach the slopes and the estimate becomes exact for any shape in the basis; for shapes
outside it, it is the curvature-weighted projection. Works with pinned and clamped bases
(a rigid rotation of the link produces no hinge angle).
"""

from __future__ import annotations

import numpy as np

from hdfrms_mj.plant.layout import link3_layout


class ModalEstimator:
    """q and q_dot (2,) from the N hinge angles and rates of link 3."""

    def __init__(self, basis, length_m: float, segments: int):
        _, bounds = link3_layout(length_m, segments)
        phi = basis.shape(bounds)  # (2, N + 2)
        chord = np.diff(phi, axis=1) / np.diff(bounds)  # (2, N + 1) piece slopes
        self.matrix = np.diff(chord, axis=1).T  # (N, 2)
        self.pinv = np.linalg.pinv(self.matrix)  # (2, N)

    def hinge_angles(self, q) -> np.ndarray:
        """The hinge angles the chain shows for modal coordinates q."""
        return self.matrix @ np.asarray(q, float)

    def estimate(self, hinge_angles, hinge_rates=None):
        """(q, q_dot) by projection; q_dot is None without rates."""
        q = self.pinv @ np.asarray(hinge_angles, float)
        qd = None if hinge_rates is None else self.pinv @ np.asarray(hinge_rates, float)
        return q, qd
