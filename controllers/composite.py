"""The composite controller I = I_s2 + I_f2 + I_f1 (paper Figure 6) and its SSS comparator.

Each 0.1 ms step, from measurements only (:class:`controllers.measurement.Measurement`):

1. Slow subsystem, I_s2 (ADP, :mod:`controllers.adp`; or the paper's ASMC comparator, eq. 86).
   The SSS law I_s2 = g+(x) (theta_dd_d - f(x) + v) is evaluated in force form: the desired
   joint torque tau_d = M1 (theta_dd_d + v) + h1 + G1 (rigid designer model at the measured
   state, :mod:`hdfrms_mj.design.rigid`), the actuator force through the damped
   pseudo-inverse of the moment arm F_d = J tau_d / (J^2 + delta^2) (hazard H3: regular at
   J = 0, where the joint cannot be driven; delta = 0.005 m), and the current that puts the
   slow hydraulic manifold there, I_s2 = ((K_c + C_tm) F_d + A_p^2 J theta_dot) / (A_p K_q K_i).
   This is g+(x) of the paper with g and f taken at the measured x rather than x_d (near a
   crossing g(x_d) and g(x) can have opposite signs, H3).
2. Second fast subsystem, I_f2 (LQR, :mod:`controllers.lqr`): modal coordinates from the
   strain gauges (:class:`hdfrms_mj.design.modal.ModalEstimator`), normalised to a 1 cm tip
   deflection and omega1 (H8), u = -K X; gains rescheduled every 10 ms at the measured pose
   from A_k, B_k of :mod:`hdfrms_mj.design.decomposition` (B_k changes sign with J, H3).
3. First fast subsystem, I_f1 (ASMC servo): s_f = F_s - F, F_s the slow-manifold force of
   I_s2 + I_f2 at the measured rod speed and F the measured actuator force,

       I_f1 = [a (F - F_s) + F_ref (F^ + xi sat(s_f / (F_ref phi))) / T1] / (c A_p K_q K_i),
       dF^/dt = Lambda s_f / (F_ref T1),

   a = c (K_c + C_tm), c = 4 beta / V_t: the paper's C~0^-1 [A~0 tau_f1 + F^ + xi sat(s/phi)]
   written for the force. Hazard H14 (time units): with ``time_units="real"`` sigma1 = t / T1,
   T1 = 1 s, and s_f is normalised by F_ref = max(A1, A2) P_s (the force at full supply), so
   the paper's xi, Lambda, phi give a boundary-layer bandwidth xi / phi = 2700-3600 1/s; with
   ``time_units="paper"`` sigma1 = beta_e t and s_f is in newtons, the literal reading, which
   makes the law a relay of about +-xi / C~ (H14; reported by the tests, not the default).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from controllers.adp import (
    CriticDesign,
    adp_control,
    critic_gradient,
    design_critic,
    update_weights,
)
from controllers.lqr import lqr
from controllers.measurement import Measurement, SinusoidReference
from hdfrms_mj.design.amm import AssumedModeModel
from hdfrms_mj.design.decomposition import fast_subsystem, peak_flow_currents
from hdfrms_mj.design.modal import ModalEstimator
from hdfrms_mj.design.rigid import rigid_dynamics, rigid_parameters
from hdfrms_mj.errors import HdfrmsError
from hdfrms_mj.params import Preset
from hdfrms_mj.plant.actuators import (
    C_AREA1,
    C_AREA2,
    C_DIRECT,
    C_KCT,
    C_KQKI,
    C_MOUNT_A,
    C_MOUNT_B,
    C_OFFSET,
    C_STIFF,
    F_SUPPLY,
    ActuatorSet,
)
from hdfrms_mj.plant.geometry import length_and_arm

PAPER_XI = (27.0, 36.0, 28.0)
PAPER_LAMBDA = (60.0, 90.0, 85.0)
PAPER_PHI = 0.01
PAPER_Q_SFS = (55.0, 65.0, 40.0, 60.0)
PAPER_R_SFS = (15.0, 10.0, 24.0)
ASMC_EPS = (40.0, 35.0, 20.0)
ASMC_LAMBDA = (25.0, 25.0, 45.0)
ASMC_UPSILON = (240.0, 185.0, 200.0)
SLOW_ADP, SLOW_ASMC = 0, 1
Q_REF_M = 0.01  # modal normalisation: 1 cm of tip deflection


@dataclass
class CompositeConfig:
    """Design choices of the composite controller; defaults are the documented ones."""

    slow_law: str = "adp"  # "adp" or "asmc" (paper eq. 86 comparator)
    omega: tuple = (20.0, 20.0, 20.0)  # ADP closed-loop bandwidth per joint (rad/s)
    learn: bool = True
    alpha: float = 0.02
    w0: tuple = (1.4, 1.7, 0.6, 1.3, 0.4, 1.9, 0.8, 0.9)  # the paper's (see controllers.adp)
    delta_m: float = 0.005  # damped pseudo-inverse of J (H3)
    xi: tuple = PAPER_XI
    lam: tuple = PAPER_LAMBDA
    phi: float = PAPER_PHI
    switching: str = "sat"  # "sat" or "sgn" (paper Figure 11)
    time_units: str = "real"  # "real" or "paper" (H14)
    vibration: bool = True
    q_sfs: tuple = PAPER_Q_SFS
    r_sfs: tuple = PAPER_R_SFS
    basis: str = "clamped_loaded"  # designer's AMM basis for the SFS and the estimator
    schedule_every: int = 500  # steps between LQR gain updates (50 ms)
    accel_filter_s: float = 0.002
    current_ref_a: tuple | None = None  # current scaling (H13); None: peak-flow currents
    asmc_eps: tuple = ASMC_EPS
    asmc_lambda: tuple = ASMC_LAMBDA
    asmc_upsilon: tuple = ASMC_UPSILON
    decouple: bool = True  # feedback through the diagonal of M1 only (collocated)
    pinv_feedforward: float = 1.0  # feed the rate of J / (J^2 + delta^2) forward (H3)
    start_blend_s: float = 0.3  # reference blend from the initial state (0 = off)
    rate_feedforward: float = 0.0  # feed the slow manifold's rate forward (0 = off)
    force_scale: float = 300.0  # F_ref = force_scale max(A1, A2) P_s (H14 normalisation)
    extra: dict = field(default_factory=dict)


@njit(cache=True)
def _sat(z: float, use_sgn: bool) -> float:
    if use_sgn:
        return 1.0 if z > 0 else (-1.0 if z < 0 else 0.0)
    return max(-1.0, min(1.0, z))


@njit(cache=True)
def composite_kernel(t, dt, theta, theta_dot, force, hinge, hinge_rate, ref, rigid, coef,
                     delta, f_ref, t1, xi, lam, phi, use_sgn, slow_law,
                     directions, eigenvalues, scales, w, w_low, w_high, q_diag, r_diag, alpha,
                     learn, asmc_eps, asmc_lam, asmc_ups, psi_hat,
                     vib_on, gains, pinv, q_ref, omega_ref, i_ref,
                     f_hat, acc, prev_rate, tau_acc, last_current, prev_target, target_rate,
                     first, rate_ff, vel_source, k2, blend_tau, start_gap, pinv_ff, decouple,
                     q_static,
                     out_parts, out_total, out_q, out_diag, scratch_m, scratch_h, scratch_g, grad,
                     eta):
    """One step of the composite law; see the module docstring. Writes out_parts (3, 3):
    rows slow, vibration, servo; out_total (3,); out_q (4,) = q, q_dot."""
    # reference (sinusoids) and errors
    # work arrays are views of eta's tail (scratch of 8 + 21): no allocation on the hot path
    work = eta[8:]
    e = work[0:6]
    thd = work[6:9]
    thd_d = work[9:12]
    thd_dd = work[12:15]
    # start blend: the tracked reference leaves the initial state at rest and merges with
    # theta_d critically (b = (1 + s) e^-s, c = t e^-s, s = t / tau)
    bb = bd = bdd = cc = cd = cdd = 0.0
    if blend_tau > 0.0:
        sb = t / blend_tau
        ex = math.exp(-sb)
        bb, bd, bdd = (1 + sb) * ex, -sb / blend_tau * ex, (sb - 1) / blend_tau**2 * ex
        cc, cd, cdd = t * ex, (1 - sb) * ex, (sb - 2) / blend_tau * ex
    for j in range(3):
        arg = ref[2, j] * t + ref[3, j]
        thd[j] = ref[0, j] + ref[1, j] * math.sin(arg) + bb * start_gap[0, j] + cc * start_gap[1, j]
        thd_d[j] = ref[1, j] * ref[2, j] * math.cos(arg) + bd * start_gap[0, j] \
            + cd * start_gap[1, j]
        thd_dd[j] = -ref[1, j] * ref[2, j] * ref[2, j] * math.sin(arg) + bdd * start_gap[0, j] \
            + cdd * start_gap[1, j]
        e[j] = theta[j] - thd[j]
        e[3 + j] = theta_dot[j] - thd_d[j]
        # filtered derivative of the measured rates: the joint accelerations for e_dot
        raw = (theta_dot[j] - prev_rate[j]) / dt
        acc[j] += (dt / (tau_acc + dt)) * (raw - acc[j])
        prev_rate[j] = theta_dot[j]
    # ---- slow subsystem: acceleration-level command v ----
    v = work[15:18]
    if slow_law == 0:
        critic_gradient(e, directions, eigenvalues, scales, grad)
        adp_control(grad, w, r_diag, v)
        if learn:
            cost = 0.0
            for i in range(6):
                cost += q_diag[i] * e[i] * e[i]
            for j in range(3):
                cost += r_diag[j] * v[j] * v[j]
            for k in range(grad.shape[0]):
                s = 0.0
                for i in range(3):
                    s += grad[k, i] * e[3 + i] + grad[k, 3 + i] * (acc[i] - thd_dd[i])
                eta[k] = s
            update_weights(w, eta, cost, alpha, dt, w_low, w_high)
        accel = work[18:21]
        for j in range(3):
            accel[j] = thd_dd[j] + (0.0 if vel_source[j] > 0.5 else v[j])
    else:
        # paper eq. 86: theta_r_dot = theta_d_dot + lambda (theta_d - theta),
        # s = theta_r_dot - theta_dot
        accel = work[18:21]
        for j in range(3):
            s = thd_d[j] - asmc_lam[j] * e[j] - theta_dot[j]
            psi_hat[j] += dt * asmc_ups[j] * s
            # theta_r_dd + (psi^ + eps sat(s)) in acceleration units (M1 multiplies below)
            accel[j] = (thd_dd[j] - asmc_lam[j] * e[3 + j] + psi_hat[j]
                        + asmc_eps[j] * _sat(s / 0.01, False))
            v[j] = accel[j] - thd_dd[j]
    rigid_dynamics(theta, theta_dot, rigid, scratch_m, scratch_h, scratch_g)
    # ---- vibration: modal estimate and LQR ----
    n = hinge.shape[0]
    q0 = q1 = qd0 = qd1 = 0.0
    for i in range(n):
        q0 += pinv[0, i] * hinge[i]
        q1 += pinv[1, i] * hinge[i]
        qd0 += pinv[0, i] * hinge_rate[i]
        qd1 += pinv[1, i] * hinge_rate[i]
    out_q[0], out_q[1], out_q[2], out_q[3] = q0, q1, qd0, qd1
    x0, x1 = (q0 - q_static[0]) / q_ref, (q1 - q_static[1]) / q_ref
    x2, x3 = qd0 / (q_ref * omega_ref), qd1 / (q_ref * omega_ref)
    for j in range(3):
        tau_d = scratch_h[j] + scratch_g[j]
        for k in range(3):
            if decouple and k != j:
                # feedback through the joint's own inertia only: collocated, hence passive
                # on the flexible link; the coupling keeps the feedforward part
                tau_d += scratch_m[j, k] * (accel[k] - (accel[k] - thd_dd[k]))
            else:
                tau_d += scratch_m[j, k] * accel[k]
        _, arm = length_and_arm(theta[j], coef[j, C_MOUNT_A], coef[j, C_MOUNT_B],
                                coef[j, C_OFFSET], coef[j, C_DIRECT])
        pinv_rate = 0.0
        if coef[j, C_DIRECT] > 0.5:
            f_slow = tau_d
        else:
            den = arm * arm + delta * delta
            f_slow = arm * tau_d / den
            # the pseudo-inverse swings through J = 0 faster than any servo error could
            # follow: feed its rate d/dt [J / (J^2 + delta^2)] tau forward (J_dot from theta_dot)
            a_m, b_m = coef[j, C_MOUNT_A], coef[j, C_MOUNT_B]
            th = theta[j] + coef[j, C_OFFSET]
            yy = math.sqrt(a_m * a_m + b_m * b_m + 2 * a_m * b_m * math.cos(th))
            djdth = -a_m * b_m * math.cos(th) / yy - (a_m * b_m * math.sin(th)) ** 2 / yy**3
            pinv_rate = tau_d * djdth * theta_dot[j] * (delta * delta - arm * arm) / (den * den)
        ap = coef[j, C_AREA1] if last_current[j] >= 0.0 else coef[j, C_AREA2]
        kqki, kct, c = coef[j, C_KQKI], coef[j, C_KCT], coef[j, C_STIFF]
        if vel_source[j] > 0.5:
            # velocity-source joint: keep the valve's leakage damping on the rate error
            # and command the rate; v / k2 is the critic's command as a rate correction
            ydot = arm * (thd_d[j] + v[j] / k2[j])
        else:
            ydot = arm * theta_dot[j]
        i_s2 = (kct * f_slow + ap * ap * ydot) / (ap * kqki)
        i_f2 = 0.0
        if vib_on:
            i_f2 = -i_ref[j] * (gains[j, 0] * x0 + gains[j, 1] * x1 + gains[j, 2] * x2
                                + gains[j, 3] * x3)
        f_target = f_slow + ap * kqki * i_f2 / kct
        # the slow manifold moves: its rate is fed forward (the paper's boundary-layer
        # argument drops it; H12 says the manifold is not slow), low-passed at 1 ms
        if first:
            prev_target[j] = f_target
        raw = (f_target - prev_target[j]) / dt
        target_rate[j] += (dt / (1e-3 + dt)) * (raw - target_rate[j])
        prev_target[j] = f_target
        s_f = (f_target - force[j]) / f_ref[j]
        sw = _sat(s_f / phi, use_sgn)
        i_f1 = (rate_ff * target_rate[j] + pinv_ff * pinv_rate + c * kct * (force[j] - f_target)
                + f_ref[j] * (f_hat[j] + xi[j] * sw) / t1) / (c * ap * kqki)
        f_hat[j] += dt * lam[j] * s_f / t1
        out_diag[0, j] = tau_d
        out_diag[1, j] = f_target
        out_diag[2, j] = force[j]
        out_parts[0, j] = i_s2
        out_parts[1, j] = i_f2
        out_parts[2, j] = i_f1
        total = i_s2 + i_f2 + i_f1
        out_total[j] = total
        last_current[j] = total


# packed layout of the compiled step (one buffer of constants, one of state; offsets in L):
# Python calls one function with 14 arguments instead of 65, which is most of the step's cost
CONST_FIELDS = ("ref", "rigid", "coef", "f_ref", "xi", "lam", "directions", "eigenvalues",
                "scales", "w_low", "w_high", "q_diag", "r_diag", "asmc_eps", "asmc_lam",
                "asmc_ups", "i_vib", "k2", "vel_source", "scalars", "pinv")
STATE_FIELDS = ("w", "psi_hat", "gains", "f_hat", "acc", "prev_rate", "last_current",
                "prev_target", "target_rate", "start_gap", "q_static", "scratch_m",
                "scratch_h", "scratch_g", "grad", "eta")
# order of the "scalars" field
SCALARS = ("dt", "delta", "t1", "phi", "use_sgn", "slow_law", "alpha", "learn", "vib_on",
           "q_ref", "omega_ref", "tau_acc", "rate_ff", "blend_tau", "pinv_ff", "decouple")


@njit(cache=True)
def composite_step(t, first, theta, theta_dot, force, hinge, hinge_rate, C, S, L,
                   out_parts, out_total, out_q, out_diag):
    """composite_kernel on the packed buffers (see CONST_FIELDS, STATE_FIELDS)."""
    n = hinge.shape[0]
    ncoef = (L[3] - L[2]) // 3
    sc = C[L[19]:L[20]]
    o = 21  # the state offsets follow the 21 constant ones
    composite_kernel(
        t, sc[0], theta, theta_dot, force, hinge, hinge_rate,
        C[L[0]:L[1]].reshape((4, 3)), C[L[1]:L[2]], C[L[2]:L[3]].reshape((3, ncoef)),
        sc[1], C[L[3]:L[4]], sc[2], C[L[4]:L[5]], C[L[5]:L[6]], sc[3], sc[4] > 0.5,
        int(sc[5]),
        C[L[6]:L[7]].reshape((8, 6)), C[L[7]:L[8]], C[L[8]:L[9]], S[L[o]:L[o + 1]],
        C[L[9]:L[10]], C[L[10]:L[11]], C[L[11]:L[12]], C[L[12]:L[13]], sc[6], sc[7] > 0.5,
        C[L[13]:L[14]], C[L[14]:L[15]], C[L[15]:L[16]], S[L[o + 1]:L[o + 2]],
        sc[8] > 0.5, S[L[o + 2]:L[o + 3]].reshape((3, 4)), C[L[20]:L[20] + 2 * n].reshape((2, n)),
        sc[9], sc[10], C[L[16]:L[17]],
        S[L[o + 3]:L[o + 4]], S[L[o + 4]:L[o + 5]], S[L[o + 5]:L[o + 6]], sc[11],
        S[L[o + 6]:L[o + 7]], S[L[o + 7]:L[o + 8]], S[L[o + 8]:L[o + 9]], first, sc[12],
        C[L[18]:L[19]], C[L[17]:L[18]], sc[13], S[L[o + 9]:L[o + 10]].reshape((2, 3)),
        sc[14], sc[15] > 0.5, S[L[o + 10]:L[o + 11]],
        out_parts, out_total, out_q, out_diag, S[L[o + 11]:L[o + 12]].reshape((3, 3)),
        S[L[o + 12]:L[o + 13]], S[L[o + 13]:L[o + 14]], S[L[o + 14]:L[o + 15]].reshape((8, 6)),
        S[L[o + 15]:L[o + 16]])


def _pack(fields):
    """One float buffer holding the arrays, the views onto it and the start offsets."""
    sizes = [np.asarray(a).size for _, a in fields]
    buf = np.zeros(int(sum(sizes)))
    views, offsets, off = {}, [], 0
    for (name, a), size in zip(fields, sizes, strict=True):
        a = np.asarray(a, float)
        view = buf[off:off + size].reshape(a.shape)
        view[...] = a
        views[name] = view
        offsets.append(off)
        off += size
    offsets.append(off)
    return buf, views, offsets


class CompositeController:
    """ADP (or ASMC) + LQR + ASMC servo on valve currents; see the module docstring."""

    name = "composite"

    def __init__(self, preset: Preset, payload_kg: float, segments: int,
                 config: CompositeConfig | None = None,
                 reference: SinusoidReference | None = None, dt: float = 1e-4):
        self.config = cfg = config or CompositeConfig()
        if cfg.slow_law not in ("adp", "asmc"):
            raise HdfrmsError(f"slow_law '{cfg.slow_law}' must be 'adp' or 'asmc'")
        if cfg.switching not in ("sat", "sgn"):
            raise HdfrmsError(f"switching '{cfg.switching}' must be 'sat' or 'sgn'")
        if cfg.time_units not in ("real", "paper"):
            raise HdfrmsError(f"time_units '{cfg.time_units}' must be 'real' or 'paper'")
        self.name = "composite" if cfg.slow_law == "adp" else "asmc"
        self.preset = preset
        self.payload_kg = float(payload_kg)
        self.segments = segments
        self.dt = dt
        self.reference = reference or SinusoidReference.paper()
        self._ref = self.reference.as_array()
        act = ActuatorSet.from_preset(preset)
        self.coef = act.coef.copy()
        self.rigid = rigid_parameters(preset, payload_kg)
        self.critic: CriticDesign = design_critic(cfg.omega, w0=cfg.w0, alpha=cfg.alpha)
        self.amm = AssumedModeModel(preset, payload_kg, cfg.basis)
        self.estimator = ModalEstimator(self.amm.basis, preset.mechanism.link3_length_m,
                                        segments)
        self.i_ref = (np.asarray(cfg.current_ref_a, float) if cfg.current_ref_a is not None
                      else peak_flow_currents(preset))
        cap = np.maximum(self.coef[:, C_AREA1], self.coef[:, C_AREA2]) * act.fluid[F_SUPPLY]
        if cfg.time_units == "real":
            self.t1 = 1.0
            self.f_ref = cfg.force_scale * cap
        else:
            self.t1 = 1.0 / preset.fluid.bulk_modulus_pa
            self.f_ref = np.ones(3)
        self.q_sfs = np.diag(cfg.q_sfs)
        self.r_sfs = np.diag(cfg.r_sfs)
        self.omega_ref = 2 * math.pi * self.amm.linear_frequencies_hz(True)[0]
        self.i_vib = self._vibration_current_scale()
        self.parts = np.zeros((3, 3))
        self.current = np.zeros(3)
        self.modal = np.zeros(4)
        self.diagnostics = np.zeros((3, 3))  # rows: tau_d (N m), F target, F measured
        self.last_design = None
        # joints whose leakage-damping pole (A~^-1 B~ / M_jj) is beyond the control rate are
        # run as velocity sources (H12c: 2.4e9 1/s for the motor, 1e3 1/s for the cylinders)
        mode = cfg.extra.get("velocity_source", "auto")
        self.velocity_source = (self._velocity_source_joints() if mode == "auto"
                                else np.array(mode, bool))
        self._k2 = 2.0 * np.asarray(cfg.omega, float)
        self.reset()

    def _velocity_source_joints(self) -> np.ndarray:
        from hdfrms_mj.design.decomposition import hydraulic_coefficients

        theta = np.array([0.0, 0.9, 0.5])  # the largest |J| of the paper's mounts
        hc = hydraulic_coefficients(self.preset, theta)
        mass, h, g = np.zeros((3, 3)), np.zeros(3), np.zeros(3)
        rigid_dynamics(np.zeros(3), np.zeros(3), self.rigid, mass, h, g)
        pole = hc.leakage_damping / np.maximum(np.diag(mass), 1e-9)
        return pole * self.dt > 1.0

    # ---- design (pure) -----------------------------------------------------------------------
    def design_vibration(self, theta) -> tuple:
        """LQR of the normalised SFS at pose theta: (design, A, B) in sigma2 = omega t, omega
        the slowest SFS mode at this pose.

        The states are the modal coordinates of D4 K itself (q = V xi, normalised to a 1 cm
        tip deflection and omega1), so A is block-diagonal and the Riccati equation is well
        conditioned; the gain returned acts on [q / q_ref, q_dot / (q_ref omega1)].
        """
        fs = fast_subsystem(self.amm, self.preset, theta)
        # fast time: the slowest mode of the SFS at this pose, sigma2 = omega t (H8)
        w = math.sqrt(max(np.linalg.eigvals(-fs.A_k[2:, :2]).real.min(), 1e-6))
        stiff = -fs.A_k[2:, :2] / (w * w)  # D4 K / omega^2
        lam, vec = np.linalg.eig(stiff)
        order = np.argsort(lam.real)
        lam, vec = lam.real[order], vec.real[:, order]
        # unit largest entry, positive: the same coordinates from one pose to the next, so
        # the last pose's Riccati solution starts the next design (lqr's P0)
        vec /= vec[np.abs(vec).argmax(axis=0), np.arange(vec.shape[1])]
        vinv = np.linalg.inv(vec)
        A = np.zeros((4, 4))
        A[:2, 2:] = np.eye(2)
        A[2:, :2] = -np.diag(lam)
        B = np.zeros((4, 3))
        B[2:, :] = vinv @ fs.B_k[2:, :] * self.i_vib / (w * w * Q_REF_M)
        design = lqr(A, B, self.q_sfs, self.r_sfs, P0=getattr(self, "_last_p", None))
        self._last_p = design.P
        to_modal = np.zeros((4, 4))
        to_modal[:2, :2] = vinv
        # the kernel normalises rates by omega_ref, the design by this pose's omega
        to_modal[2:, 2:] = vinv * (self.omega_ref / w)
        self._last_gain_q = design.K @ to_modal
        return design, A, B

    def _vibration_current_scale(self) -> np.ndarray:
        """Current per unit SFS input (H13): the current that accelerates the modes by
        omega1^2 q_ref at a nominal pose, so that B is O(1) and the paper's Q and R give
        closed-loop poles of the order of omega1 (the steady gain of H12d is 1e5 larger)."""
        fs = fast_subsystem(self.amm, self.preset, np.array([0.0, 0.5, 0.5]))
        per_amp = np.abs(fs.B_k[2:, :]).max(axis=0) / (self.omega_ref**2 * Q_REF_M)
        with np.errstate(divide="ignore"):
            return np.where(per_amp > 0, 1.0 / per_amp, 0.0)

    def _schedule(self, theta) -> None:
        try:
            design, _, _ = self.design_vibration(theta)
        except (np.linalg.LinAlgError, ValueError):
            return  # not stabilisable here (both cylinders at J = 0): keep the last gains
        self.gains[:] = self._last_gain_q
        self.last_design = design
        # the SFS state is the deviation from the quasi-static deflection under gravity
        x = np.zeros(5)
        x[:3] = theta
        self.q_static[:] = -np.linalg.solve(self.amm.K, self.amm.gravity(x)[3:])

    # ---- run ---------------------------------------------------------------------------------
    def reset(self, theta0=None) -> None:
        cfg = self.config
        start_gap = np.zeros((2, 3))
        if theta0 is not None:
            th_d, rate_d, _ = self.reference.at(0.0)
            start_gap[0] = np.asarray(theta0, float) - th_d  # the arm starts at rest
            start_gap[1] = -rate_d
        state = {"w": self.critic.w0, "psi_hat": np.zeros(3), "gains": np.zeros((3, 4)),
                 "f_hat": np.zeros(3), "acc": np.zeros(3), "prev_rate": np.zeros(3),
                 "last_current": np.zeros(3), "prev_target": np.zeros(3),
                 "target_rate": np.zeros(3), "start_gap": start_gap, "q_static": np.zeros(2),
                 "scratch_m": np.zeros((3, 3)), "scratch_h": np.zeros(3),
                 "scratch_g": np.zeros(3), "grad": np.zeros((8, 6)), "eta": np.zeros(8 + 21)}
        self._S, views, s_offsets = _pack([(k, state[k]) for k in STATE_FIELDS])
        for name in ("w", "psi_hat", "gains", "f_hat", "acc", "prev_rate", "last_current",
                     "prev_target", "target_rate", "start_gap", "q_static"):
            setattr(self, name, views[name])  # the controller's state is the buffer
        self.steps = 0
        self._last_p = None  # each run designs its first gains from scratch
        self._qd = np.diag(self.critic.Q).copy()
        self._rd = np.diag(self.critic.R).copy()
        self._xi = np.asarray(cfg.xi, float)
        self._lam = np.asarray(cfg.lam, float)
        self._aeps = np.asarray(cfg.asmc_eps, float)
        self._alam = np.asarray(cfg.asmc_lambda, float)
        self._aups = np.asarray(cfg.asmc_upsilon, float)
        self._slow = SLOW_ADP if cfg.slow_law == "adp" else SLOW_ASMC
        scalars = {"dt": self.dt, "delta": cfg.delta_m, "t1": self.t1, "phi": cfg.phi,
                   "use_sgn": float(cfg.switching == "sgn"), "slow_law": float(self._slow),
                   "alpha": self.critic.alpha, "learn": float(cfg.learn),
                   "vib_on": float(cfg.vibration), "q_ref": Q_REF_M,
                   "omega_ref": self.omega_ref, "tau_acc": cfg.accel_filter_s,
                   "rate_ff": cfg.rate_feedforward, "blend_tau": cfg.start_blend_s,
                   "pinv_ff": cfg.pinv_feedforward, "decouple": float(cfg.decouple)}
        const = {"ref": self._ref, "rigid": self.rigid, "coef": self.coef, "f_ref": self.f_ref,
                 "xi": self._xi, "lam": self._lam, "directions": self.critic.directions,
                 "eigenvalues": self.critic.eigenvalues, "scales": self.critic.scales,
                 "w_low": self.critic.w_low, "w_high": self.critic.w_high, "q_diag": self._qd,
                 "r_diag": self._rd, "asmc_eps": self._aeps, "asmc_lam": self._alam,
                 "asmc_ups": self._aups, "i_vib": self.i_vib, "k2": self._k2,
                 "vel_source": self.velocity_source.astype(float),
                 "scalars": np.array([scalars[k] for k in SCALARS]),
                 "pinv": self.estimator.pinv}
        self._C, _, c_offsets = _pack([(k, const[k]) for k in CONST_FIELDS])
        # offsets: 21 constant starts, then the pinv start again is L[20], then the state
        self._L = np.array(c_offsets[:-1] + s_offsets, dtype=np.int64)
        self._kernel = composite_step
        if theta0 is not None and cfg.vibration:
            self._schedule(np.asarray(theta0, float))

    def __call__(self, t: float, m: Measurement) -> np.ndarray:
        cfg = self.config
        if cfg.vibration and self.steps % cfg.schedule_every == 0:
            self._schedule(m.theta)
        if self.steps == 0:
            self.prev_rate[:] = m.theta_dot
        self._kernel(t, self.steps == 0, m.theta, m.theta_dot, m.actuator_force,
                     m.hinge_angles, m.hinge_rates, self._C, self._S, self._L, self.parts,
                     self.current, self.modal, self.diagnostics)
        self.steps += 1
        if self.steps == 1 and len(composite_step.signatures) == 1:
            # skip the dispatcher's type resolution on every later step
            self._kernel = composite_step.overloads[composite_step.signatures[0]].entry_point
        return self.current

    @property
    def critic_weights(self) -> np.ndarray:
        return self.w
