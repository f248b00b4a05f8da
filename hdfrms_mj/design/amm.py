"""The paper's assumed-mode model (AMM) of the arm: 5 degrees of freedom (theta1..3, q1, q2).

Derivation (hazard H1: the paper's eq. 3 is garbled, so T and V are built from the kinematics
of every mass element, not fitted to the printed text). In the arm's vertical plane, which
yaws with theta1, a point of link 2 at distance s from joint 2 sits at s (sin th2, cos th2)
above joint 2; a point of link 3 at distance r along its undeformed axis, deflected by
w(r, t) = Phi(r)^T q, sits at

    p = L2 (sin th2, cos th2) + r e + w n,   e = (sin a, cos a), n = (cos a, -sin a),

a = th2 + th3, (horizontal radius, height). With rho the horizontal radius of a point,

    T = 1/2 (I1 + m2 r1^2) th1_dot^2 + sum 1/2 m (rho_dot^2 + z_dot^2 + rho^2 th1_dot^2)
    V = sum m g z + 1/2 q^T K q,   K_ij = EI int_0^L3 Phi_i'' Phi_j'' dr,

over link 2 (rho2 ds), m3 at joint 3, link 3 (rho3 dr) and the payload M at r = L3 (a point
mass deflected by w(L3)). Integrals over the links are Gauss-Legendre quadratures (exact for
the polynomial link-2 terms; 32 points converge the link-3 mode integrals to 1e-12).
Equations of motion (paper eq. 7, signs restored):

    M(x) x_dd + b(x, x_d) + g(x) + [0; K q] + D x_d = B tau,

with b the Coriolis and centripetal terms sum m J^T (J_dot x_d) (projected in the rotating
cylindrical frame), g = dV/dx of gravity, D = beta K on q (the MuJoCo chain's stiffness-
proportional structural damping, optional).

Bases (hazard H1b), chosen by name:

- ``paper``: the paper's Phi_j = sinh(beta_j r) + zeta_j sin(beta_j r), beta_j = (j + 1/4) pi / L3,
  pinned at the root (theta3 is the chord angle), unnormalised; forcing B = [I; 0] as
  printed, although a cylinder acting on the root section also does work on q.
- ``pinned_loaded``: exact pinned-free modes of the beam with the tip payload (section 7
  frequency equation), unit tip deflection; forcing [I; 0] like the paper.
- ``clamped_loaded``: exact clamped-free modes with the tip payload, theta3 the angle of the
  root section (as in the MuJoCo chain); forcing [I; 0] is then exact.

Setting ``forcing="slope"`` gives a pinned basis the consistent forcing: the generalised force
on q_j from tau3 is Phi_j'(0) tau3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import eigh

from hdfrms_mj.design.beam import CLAMPED, PINNED, Beam, mode_shape, structural_damping_time
from hdfrms_mj.params import Preset

BASES = ("paper", "pinned_loaded", "clamped_loaded")


@dataclass(frozen=True)
class ModeBasis:
    """Two mode shapes of link 3: Phi_j(r) = A sin + B cos + C sinh + D cosh of beta_j r."""

    name: str
    root: str  # "pinned" or "clamped"
    betas: tuple[float, float]
    coefs: tuple[np.ndarray, np.ndarray]

    def shape(self, r, derivative: int = 0) -> np.ndarray:
        """Phi^(derivative)(r), shape (2, len(r))."""
        r = np.atleast_1d(np.asarray(r, float))
        return np.array([mode_shape(b, c, r, derivative)
                         for b, c in zip(self.betas, self.coefs, strict=True)])


def paper_basis(length: float) -> ModeBasis:
    betas, coefs = [], []
    for j in (1, 2):
        beta = (j + 0.25) * math.pi / length
        zeta = math.sinh(beta * length) / math.sin(beta * length)
        betas.append(beta)
        coefs.append(np.array([zeta, 0.0, 1.0, 0.0]))
    return ModeBasis("paper", PINNED, tuple(betas), tuple(coefs))


def loaded_basis(beam: Beam, root: str) -> ModeBasis:
    modes = beam.mode_coefficients(root, 2)
    name = "pinned_loaded" if root == PINNED else "clamped_loaded"
    return ModeBasis(name, root, tuple(b for b, _ in modes), tuple(c for _, c in modes))


def make_basis(name: str, preset: Preset, payload_kg: float) -> ModeBasis:
    m = preset.mechanism
    if name == "paper":
        return paper_basis(m.link3_length_m)
    beam = Beam(m.link3_length_m, m.link3_density_kg_m, m.link3_bending_stiffness_nm2,
                payload_kg)
    if name == "pinned_loaded":
        return loaded_basis(beam, PINNED)
    if name == "clamped_loaded":
        return loaded_basis(beam, CLAMPED)
    raise ValueError(f"basis must be one of {BASES}, not {name!r}")


class AssumedModeModel:
    """M(x), b(x, x_d), g(x), K, B of the 5-DOF model; x = [th1, th2, th3, q1, q2]."""

    def __init__(self, preset: Preset, payload_kg: float = 0.0, basis: str = "paper",
                 forcing: str = "paper", damping: bool = False, quadrature: int = 32):
        m = preset.mechanism
        self.preset = preset
        self.payload_kg = float(payload_kg)
        self.basis = make_basis(basis, preset, payload_kg)
        self.L1, self.L2, self.L3 = m.link1_length_m, m.link2_length_m, m.link3_length_m
        self.g = m.gravity_m_s2
        r1, r2 = m.link1_radius_top_m, m.link1_radius_bottom_m
        self.yaw_fixed = (m.link1_density_kg_m * self.L1 * (r1**2 + r1 * r2 + r2**2) / 6.0
                          + m.joint2_actuator_mass_kg * r1**2)
        nodes, weights = np.polynomial.legendre.leggauss(quadrature)
        # link 2 points (s), then m3 at s = L2
        s = 0.5 * self.L2 * (nodes + 1)
        self._s = np.concatenate([s, [self.L2]])
        self._m2pts = np.concatenate([0.5 * self.L2 * weights * m.link2_density_kg_m,
                                      [m.joint3_actuator_mass_kg]])
        # link 3 points (r), then the payload at r = L3
        r = 0.5 * self.L3 * (nodes + 1)
        self._r = np.concatenate([r, [self.L3]])
        self._m3pts = np.concatenate([0.5 * self.L3 * weights * m.link3_density_kg_m,
                                      [self.payload_kg]])
        self._phi = self.basis.shape(self._r)  # (2, n3)
        curvature = self.basis.shape(r, 2)
        w = 0.5 * self.L3 * weights
        self.K = m.link3_bending_stiffness_nm2 * (curvature * w) @ curvature.T
        self.D = structural_damping_time(preset) * self.K if damping else np.zeros((2, 2))
        self.B = np.zeros((5, 3))
        self.B[:3, :3] = np.eye(3)
        if forcing == "slope":
            if self.basis.root != PINNED:
                raise ValueError("slope forcing applies to a pinned basis only")
            self.B[3:, 2] = self.basis.shape(0.0, 1)[:, 0]
        elif forcing != "paper":
            raise ValueError("forcing must be 'paper' or 'slope'")
        self.forcing = forcing

    def set_payload_mass(self, mass_kg: float) -> None:
        """Change the payload's point mass; the mode shapes stay those of construction (a
        designer's model of the initial payload)."""
        self.payload_kg = float(mass_kg)
        self._m3pts[-1] = self.payload_kg

    # ---- kinematics ----------------------------------------------------------------------
    def _points(self, x, xd=None):
        """In-plane positions, Jacobians (2, n, 5) and, with xd, quadratic accelerations."""
        th2, th3 = x[1], x[2]
        q = x[3:5]
        a = th2 + th3
        s2, c2, sa, ca = math.sin(th2), math.cos(th2), math.sin(a), math.cos(a)
        L2 = self.L2
        # link 2 and m3
        s = self._s
        n2 = len(s)
        p2 = np.stack([s * s2, self.L1 + s * c2])
        j2 = np.zeros((2, n2, 5))
        j2[0, :, 1] = s * c2
        j2[1, :, 1] = -s * s2
        # link 3 and payload
        r = self._r
        w = q @ self._phi
        e = np.array([sa, ca])
        nrm = np.array([ca, -sa])
        p3 = (np.array([L2 * s2, self.L1 + L2 * c2])[:, None] + e[:, None] * r
              + nrm[:, None] * w)
        col3 = nrm[:, None] * r - e[:, None] * w  # dp/dth3
        j3 = np.zeros((2, len(r), 5))
        j3[:, :, 1] = np.array([L2 * c2, -L2 * s2])[:, None] + col3
        j3[:, :, 2] = col3
        j3[:, :, 3] = nrm[:, None] * self._phi[0]
        j3[:, :, 4] = nrm[:, None] * self._phi[1]
        pos = np.concatenate([p2, p3], axis=1)
        jac = np.concatenate([j2, j3], axis=1)
        mass = np.concatenate([self._m2pts, self._m3pts])
        if xd is None:
            return pos, jac, mass
        t2d = xd[1]
        ad = xd[1] + xd[2]
        wd = xd[3:5] @ self._phi
        acc2 = -s * t2d**2 * np.array([s2, c2])[:, None]
        acc3 = (-L2 * t2d**2 * np.array([s2, c2])[:, None]
                - ad**2 * (e[:, None] * r + nrm[:, None] * w)
                - 2.0 * ad * wd * e[:, None])
        return pos, jac, mass, np.concatenate([acc2, acc3], axis=1)

    # ---- dynamics --------------------------------------------------------------------------
    def mass_matrix(self, x) -> np.ndarray:
        pos, jac, mass = self._points(np.asarray(x, float))
        return self._mass_matrix(pos, jac, mass)

    def _mass_matrix(self, pos, jac, mass) -> np.ndarray:
        jr, jz = jac[0], jac[1]
        M = np.einsum("n,ni,nj->ij", mass, jr, jr) + np.einsum("n,ni,nj->ij", mass, jz, jz)
        M[0, 0] += self.yaw_fixed + np.sum(mass * pos[0] ** 2)
        return M

    def gravity(self, x) -> np.ndarray:
        """dV_gravity/dx (the generalised force of gravity is its negative)."""
        _, jac, mass = self._points(np.asarray(x, float))
        return self.g * (mass @ jac[1])

    def dynamics(self, x, xd):
        """(M, b, g) at one state from one pass over the mass points (what a time stepper
        needs; the same numbers as mass_matrix, bias and gravity)."""
        x, xd = np.asarray(x, float), np.asarray(xd, float)
        pos, jac, mass, acc = self._points(x, xd)
        return (self._mass_matrix(pos, jac, mass), self._bias(xd, pos, jac, mass, acc),
                self.g * (mass @ jac[1]))

    def bias(self, x, xd) -> np.ndarray:
        """Coriolis and centripetal terms b(x, x_d)."""
        x, xd = np.asarray(x, float), np.asarray(xd, float)
        return self._bias(xd, *self._points(x, xd))

    def _bias(self, xd, pos, jac, mass, acc) -> np.ndarray:
        rho = pos[0]
        rho_dot = jac[0] @ xd
        th1d = xd[0]
        radial = acc[0] - rho * th1d**2
        b = (mass * radial) @ jac[0] + (mass * acc[1]) @ jac[1]
        b[0] += np.sum(mass * rho * 2.0 * rho_dot * th1d)
        return b

    def gravity_potential(self, x) -> float:
        """sum m g z over every mass element (J)."""
        pos, _, mass = self._points(np.asarray(x, float))
        return float(self.g * mass @ pos[1])

    def potential_energy(self, x) -> float:
        """Gravity plus elastic energy 1/2 q^T K q (J)."""
        q = np.asarray(x, float)[3:5]
        return self.gravity_potential(x) + float(0.5 * q @ self.K @ q)

    def kinetic_energy(self, x, xd) -> float:
        xd = np.asarray(xd, float)
        return float(0.5 * xd @ self.mass_matrix(x) @ xd)

    def accelerations(self, x, xd, tau) -> np.ndarray:
        """x_dd from joint torques tau (3,) in N m."""
        x, xd = np.asarray(x, float), np.asarray(xd, float)
        mass, bias, gravity = self.dynamics(x, xd)  # one pass over the mass points
        rhs = self.B @ np.asarray(tau, float) - bias - gravity
        rhs[3:] -= self.K @ x[3:] + self.D @ xd[3:]
        return np.linalg.solve(mass, rhs)

    # ---- link-3 quantities ---------------------------------------------------------------------
    def tip_deflection(self, q) -> float:
        """w(L3) for modal coordinates q."""
        return float(np.asarray(q) @ self._phi[:, -1])

    def root_slope(self, q) -> float:
        """w'(0): zero for a clamped basis; the chord-to-root angle of a pinned one."""
        return float(np.asarray(q) @ self.basis.shape(0.0, 1)[:, 0])

    def linear_frequencies_hz(self, theta3_locked: bool) -> np.ndarray:
        """Bending frequencies about the straight upright pose, gravity off, theta1-2 held."""
        M = self.mass_matrix(np.zeros(5))
        idx = [3, 4] if theta3_locked else [2, 3, 4]
        Ms = M[np.ix_(idx, idx)]
        Ks = np.zeros_like(Ms)
        Ks[-2:, -2:] = self.K
        w2 = np.sort(eigh(Ks, Ms, eigvals_only=True))
        if not theta3_locked:
            w2 = w2[1:]
        return np.sqrt(np.maximum(w2, 0.0)) / (2 * math.pi)


def simulate(model: AssumedModeModel, x0, xd0, t_end: float, torque=None, t_eval=None,
             rtol: float = 1e-9, atol: float = 1e-12, method: str = "DOP853"):
    """Integrate the AMM with SciPy; ``torque(t, x, xd)`` gives tau (3,). Returns the
    solve_ivp result (y = [x; xd])."""
    from scipy.integrate import solve_ivp

    def rhs(t, y):
        x, xd = y[:5], y[5:]
        tau = np.zeros(3) if torque is None else torque(t, x, xd)
        return np.concatenate([xd, model.accelerations(x, xd, tau)])

    y0 = np.concatenate([np.asarray(x0, float), np.asarray(xd0, float)])
    return solve_ivp(rhs, (0.0, t_end), y0, method=method, rtol=rtol, atol=atol, t_eval=t_eval)


def simulate_hydraulic(model: AssumedModeModel, preset, x0, t_end: float, current,
                       force0=None, t_eval=None, rtol: float = 1e-8, atol: float = 1e-10):
    """The AMM driven by valve currents through the paper-fidelity hydraulics.

    State [x (5), x_dot (5), F (3)] with the paper-fidelity actuator force (paper eqs. 11-15
    in force form, hazard H2): dF/dt = c [A_p K_q K_i I - (K_c + C_tm) F - A_p^2 J theta_dot],
    tau = J F (the motor with A_p = D, J = 1), A_p switching with the sign of I.
    ``current(t, x, x_dot, F)`` gives I (3,) in A. Integrated with SciPy's LSODA (the motor's
    oil column is stiff). The same scenario can thus run on this plant and on the MuJoCo
    plant.
    """
    from scipy.integrate import solve_ivp

    from hdfrms_mj.design.actuator_model import actuator_model, moment_arms, piston_area
    from hdfrms_mj.plant.hydraulics_paper import force_law

    act = actuator_model(preset)

    def arms(theta):
        return moment_arms(act, theta)

    def rhs(t, y):
        x, xd, force = y[:5], y[5:10], y[10:13]
        cur = np.asarray(current(t, x, xd, force), float)
        J = arms(x[:3])
        ap = piston_area(act, cur)
        fdot, _ = force_law(act.stiffness, ap, act.flow_gain, act.leakage, cur, force, J,
                            xd[:3])
        return np.concatenate([xd, model.accelerations(x, xd, J * force), fdot])

    x0 = np.asarray(x0, float)
    if force0 is None:
        force0 = model.gravity(x0)[:3] / arms(x0[:3])  # holds the pose at rest (H7)
    y0 = np.concatenate([x0, np.zeros(5), np.asarray(force0, float)])
    return solve_ivp(rhs, (0.0, t_end), y0, method="LSODA", t_eval=t_eval, rtol=rtol,
                     atol=atol)


def holding_currents(model: AssumedModeModel, preset, x0) -> np.ndarray:
    """Valve currents that hold the AMM at rest at x0 (the leakage make-up flow)."""
    from hdfrms_mj.design.actuator_model import actuator_model, moment_arms, piston_area

    act = actuator_model(preset)
    x0 = np.asarray(x0, float)
    J = moment_arms(act, x0[:3])
    force = model.gravity(x0)[:3] / J
    ap = piston_area(act, force)
    return act.leakage * force / (ap * act.flow_gain)
