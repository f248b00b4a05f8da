"""Actuator coefficients packed for the compiled hydraulic kernels.

The three actuators are indexed 0 (motor on joint 1), 1 (cylinder on joint 2), 2 (cylinder
on joint 3). Each row of :attr:`ActuatorSet.coef` holds one actuator's constants in SI
units, columns named by the ``C_*`` indices below. The motor is written in the same form as
a cylinder: its "areas" are the displacement D, its moment arm is 1 and its chambers (the
two port lines) do not change volume.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hdfrms_mj.params import Preset

# column indices of ActuatorSet.coef
C_AREA1 = 0  # A1 (m^2) or D (m^3/rad)
C_AREA2 = 1  # A2 or D
C_KQKI = 2  # paper: K_q K_i, flow per ampere at P_L = 0 (m^3/(s A))
C_KCT = 3  # paper: K_c + C_tm (m^3/(Pa s))
C_STIFF = 4  # paper: 4 beta_e / V_t (Pa/m^3)
C_MOUNT_A = 5  # a (m); 0 for the motor
C_MOUNT_B = 6  # b (m)
C_OFFSET = 7  # phi (rad)
C_DIRECT = 8  # 1 for the direct-drive motor (J = 1), 0 for a cylinder
C_KV = 9  # physical: C_d w sqrt(2 / rho) (m^2 / sqrt(Pa) ... per m of spool)
C_KI = 10  # spool travel per ampere (m/A)
C_LEAK = 11  # physical: internal leakage (m^3/(Pa s))
C_V0 = 12  # physical: dead volume of chamber 1 (m^3)
C_VOL_AREA1 = 13  # physical: dV1/dy (A1 for a cylinder, 0 for the motor)
C_VOL_AREA2 = 14  # physical: -dV2/dy
C_YMIN = 15  # physical: length of the fully retracted cylinder (m)
C_YMAX = 16  # physical: fully extended
C_VISC = 17  # physical: viscous friction (N s/m or N m s/rad)
C_COUL = 18  # physical: Coulomb friction (N or N m)
C_STRIB = 19  # physical: static minus Coulomb
C_V0B = 20  # physical: dead volume of chamber 2 (m^3)
C_FORCE_WEIGHT = 21  # physical: weight of the end-of-step pressure in the force applied
NCOEF = 22

# indices of ActuatorSet.fluid
F_BETA = 0
F_SUPPLY = 1
F_TANK = 2
F_RELIEF = 3
F_CAVITATION = 4
F_LAMINAR = 5
F_STRIBECK_V = 6
F_SMOOTH_V = 7
F_LEAKAGE_ON = 8
F_FRICTION_ON = 9
F_RELIEF_ON = 10
F_CAVITATION_ON = 11
F_THETA = 12  # weight of the end-of-step flows (1: implicit Euler, 1/2: trapezoidal)
NFLUID = 13

MOTOR, CYL2, CYL3 = 0, 1, 2


def paper_flow_gain(discharge: float, width: float, supply: float, density: float) -> float:
    """K_q = C_d w sqrt((P_s - P_L) / rho) at P_L = 0 (paper eq. 13; H4: the printed form is
    not real once P_L > P_s, so paper fidelity keeps it constant)."""
    return discharge * width * math.sqrt(supply / density)


@dataclass(frozen=True)
class ActuatorSet:
    """Constants of the three actuators, for the kernels."""

    coef: np.ndarray  # (3, NCOEF)
    fluid: np.ndarray  # (NFLUID,)

    @classmethod
    def from_preset(cls, preset: Preset) -> ActuatorSet:
        fl, ph = preset.fluid, preset.physical
        coef = np.zeros((3, NCOEF))
        kv = lambda cd, w: cd * w * math.sqrt(2.0 / fl.density_kg_m3)  # noqa: E731
        mo = preset.motor
        row = coef[MOTOR]
        row[C_AREA1] = row[C_AREA2] = mo.displacement_m3_rad
        row[C_KQKI] = paper_flow_gain(mo.discharge_coefficient, mo.valve_width_m,
                                      fl.supply_pa, fl.density_kg_m3) * mo.valve_gain_m_a
        row[C_KCT] = mo.flow_pressure_coeff_m3_pa_s + mo.leakage_coeff_m3_pa_s
        row[C_STIFF] = 4.0 * fl.bulk_modulus_pa / mo.total_volume_m3
        row[C_DIRECT] = 1.0
        row[C_KV] = kv(mo.discharge_coefficient, mo.valve_width_m)
        row[C_KI] = mo.valve_gain_m_a
        row[C_LEAK] = mo.leakage_coeff_m3_pa_s
        row[C_V0] = row[C_V0B] = mo.port_volume_m3
        row[C_YMIN], row[C_YMAX] = -1e9, 1e9
        # the motor's oil column reaches omega h = 6.6 (H2b): its force must be implicit
        row[C_FORCE_WEIGHT] = 1.0
        row[C_VISC] = mo.viscous_friction_nms
        row[C_COUL] = mo.coulomb_friction_nm
        for j, cyl in ((CYL2, preset.cylinder2), (CYL3, preset.cylinder3)):
            row = coef[j]
            row[C_AREA1], row[C_AREA2] = cyl.area1_m2, cyl.area2_m2
            row[C_KQKI] = paper_flow_gain(cyl.discharge_coefficient, cyl.valve_width_m,
                                          fl.supply_pa, fl.density_kg_m3) * cyl.valve_gain_m_a
            row[C_KCT] = cyl.flow_pressure_coeff_m3_pa_s + cyl.leakage_coeff_m3_pa_s
            row[C_STIFF] = 4.0 * fl.bulk_modulus_pa / cyl.total_volume_m3
            row[C_MOUNT_A], row[C_MOUNT_B] = cyl.mount_previous_m, cyl.mount_driven_m
            row[C_OFFSET] = cyl.mount_offset_rad
            row[C_KV] = kv(cyl.discharge_coefficient, cyl.valve_width_m)
            row[C_KI] = cyl.valve_gain_m_a
            row[C_LEAK] = cyl.leakage_coeff_m3_pa_s
            row[C_V0] = row[C_V0B] = cyl.dead_volume_m3
            row[C_VOL_AREA1], row[C_VOL_AREA2] = cyl.area1_m2, cyl.area2_m2
            row[C_YMAX] = cyl.extended_length_m
            row[C_YMIN] = row[C_YMAX] - cyl.stroke_m
            # cylinder oil columns stay below omega h = 0.01 (H12e): the start-of-step force,
            # staggered with MuJoCo's velocity update like leapfrog, is 6x more accurate
            row[C_FORCE_WEIGHT] = 0.0
            row[C_VISC] = cyl.viscous_friction_ns_m
            row[C_COUL] = cyl.coulomb_friction_n
            row[C_STRIB] = cyl.stribeck_friction_n
        fluid = np.zeros(NFLUID)
        fluid[F_BETA] = fl.bulk_modulus_pa
        fluid[F_SUPPLY] = fl.supply_pa
        fluid[F_TANK] = fl.tank_pa
        fluid[F_RELIEF] = ph.relief_pressure_pa
        fluid[F_CAVITATION] = ph.cavitation_pressure_pa
        fluid[F_LAMINAR] = ph.laminar_pressure_pa
        fluid[F_STRIBECK_V] = ph.stribeck_velocity_m_s
        fluid[F_SMOOTH_V] = ph.friction_smoothing_m_s
        fluid[F_LEAKAGE_ON] = float(ph.leakage)
        fluid[F_FRICTION_ON] = float(ph.friction)
        fluid[F_RELIEF_ON] = float(ph.relief)
        fluid[F_CAVITATION_ON] = float(ph.cavitation)
        fluid[F_THETA] = 0.5  # trapezoidal flows: second order with the staggered force
        return cls(coef=coef, fluid=fluid)

    def capacity_per_moment_arm(self) -> np.ndarray:
        """max(A1, A2) (P_s - P_t): the largest force (N) or torque (N m) per unit |J|."""
        span = self.fluid[F_SUPPLY] - self.fluid[F_TANK]
        return np.maximum(self.coef[:, C_AREA1], self.coef[:, C_AREA2]) * span
