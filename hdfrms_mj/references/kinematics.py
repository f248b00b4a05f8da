"""The rigid arm's tip kinematics and joint ranges (links straight, q = 0).

The plant's geometry (:mod:`hdfrms_mj.plant.model`): joint 1 turns the column about the
vertical z at height :data:`BASE_HEIGHT_M`; joint 2 sits L1 above that, joint 3 at the end of
link 2 (L2), the tip (the payload's site) at the end of link 3 (L3). Joints 2 and 3 turn
about the column's y, their angles measured from the vertical, so with r the horizontal reach:

    r = L2 sin th2 + L3 sin(th2 + th3),     z = z0 + L1 + L2 cos th2 + L3 cos(th2 + th3),
    tip = (r cos th1, r sin th1, z) (m).

Inverse (:func:`inverse_kinematics`): th1 = atan2(y, x) (r >= 0: the tip in front of the
column), cos th3 = (D^2 - L2^2 - L3^2) / (2 L2 L3) with D the distance from joint 2, th3 of
the stated sign (branch ``"positive"``: th3 > 0, link 3 turned further from the vertical
than link 2; ``"negative"``: th3 < 0) and
th2 = atan2(r, h) - atan2(L3 sin th3, L2 + L3 cos th3).
Refused with one line: points out of reach (D > L2 + L3 or D < |L2 - L3|), points within
:data:`SINGULAR_MARGIN` of the stretched or folded arm (|sin th3| small: the Jacobian is
singular there) and points within :data:`AXIS_MARGIN_M` of the column's axis (th1 undefined).

Joint ranges (:func:`joint_range`): the motor (joint 1) within +-2 pi; a cylinder joint where
its length y(th) = sqrt(a^2 + b^2 + 2 a b cos(th + phi)) stays within its stroke
[extended - stroke, extended] (the end stops), on the branch of sin(th + phi) >= 0 (both
branches where the fully extended rod passes a + b, as with the paper's collinear mounts).
"""

from __future__ import annotations

import math

import numpy as np

from hdfrms_mj.errors import HdfrmsError
from hdfrms_mj.params import Preset

BASE_HEIGHT_M = 0.1  # the column's foot above the floor (the model's link1 body)
SINGULAR_MARGIN = 1e-3  # |sin th3| below this: the arm stretched or folded (singular)
AXIS_MARGIN_M = 1e-3  # horizontal reach below this: th1 undefined
MOTOR_RANGE_RAD = 2 * math.pi
BRANCHES = ("positive", "negative")


def _lengths(preset: Preset):
    m = preset.mechanism
    return m.link1_length_m, m.link2_length_m, m.link3_length_m


def tip_position(preset: Preset, theta) -> np.ndarray:
    """The rigid tip (..., 3) m at joint angles theta (..., 3) rad."""
    L1, L2, L3 = _lengths(preset)
    th = np.asarray(theta, float)
    th1, th2, th23 = th[..., 0], th[..., 1], th[..., 1] + th[..., 2]
    r = L2 * np.sin(th2) + L3 * np.sin(th23)
    z = BASE_HEIGHT_M + L1 + L2 * np.cos(th2) + L3 * np.cos(th23)
    return np.stack([r * np.cos(th1), r * np.sin(th1), z], -1)


def inverse_kinematics(preset: Preset, points, branch: str = "positive",
                       what: str = "tip point") -> np.ndarray:
    """Joint angles (n, 3) rad of the tip points (n, 3) m on ``branch`` (see the module
    docstring); th1 unwrapped along the points (a continuous path stays continuous)."""
    if branch not in BRANCHES:
        raise HdfrmsError(f"branch '{branch}' must be one of {', '.join(BRANCHES)}")
    L1, L2, L3 = _lengths(preset)
    p = np.atleast_2d(np.asarray(points, float))
    r = np.hypot(p[:, 0], p[:, 1])
    h = p[:, 2] - BASE_HEIGHT_M - L1
    dist = np.hypot(r, h)
    cos3 = (dist**2 - L2**2 - L3**2) / (2 * L2 * L3)
    for i in range(len(p)):
        shown = np.round(p[i], 4).tolist()
        if not (abs(L2 - L3) <= dist[i] <= L2 + L3):
            raise HdfrmsError(f"{what} {shown} m is out of reach: {dist[i]:.4g} m from joint "
                              f"2, the arm reaches {abs(L2 - L3):.4g} to {L2 + L3:.4g} m")
        if math.sqrt(max(0.0, 1 - cos3[i] ** 2)) < SINGULAR_MARGIN:
            raise HdfrmsError(f"{what} {shown} m is singular: the arm is stretched or folded "
                              "there (no unique joint rates)")
        if r[i] < AXIS_MARGIN_M:
            raise HdfrmsError(f"{what} {shown} m is on the column's axis, where joint 1's "
                              "angle is undefined")
    sign = 1.0 if branch == "positive" else -1.0
    th3 = sign * np.arccos(np.clip(cos3, -1.0, 1.0))
    th2 = np.arctan2(r, h) - np.arctan2(L3 * np.sin(th3), L2 + L3 * np.cos(th3))
    th1 = np.unwrap(np.arctan2(p[:, 1], p[:, 0]))
    return np.stack([th1, th2, th3], -1)


def _cylinder_range(cyl) -> tuple[float, float]:
    a, b, phi = cyl.mount_previous_m, cyl.mount_driven_m, cyl.mount_offset_rad
    y_max, y_min = cyl.extended_length_m, cyl.extended_length_m - cyl.stroke_m
    c_max = (y_max**2 - a * a - b * b) / (2 * a * b)
    c_min = (y_min**2 - a * a - b * b) / (2 * a * b)
    near, far = math.acos(min(1.0, c_max)), math.acos(max(-1.0, c_min))
    if near == 0.0:  # the rod reaches past the collinear pose: both branches
        return -far - phi, far - phi
    return near - phi, far - phi


def joint_range(preset: Preset) -> np.ndarray:
    """(3, 2): the lowest and highest angle (rad) of each joint (see the module docstring)."""
    rows = [(-MOTOR_RANGE_RAD, MOTOR_RANGE_RAD), _cylinder_range(preset.cylinder2),
            _cylinder_range(preset.cylinder3)]
    return np.array(rows, float)


def check_in_range(preset: Preset, theta, what: str, times=None) -> None:
    """One line where any of the joint angles theta (n, 3) rad leaves :func:`joint_range`."""
    th = np.atleast_2d(np.asarray(theta, float))
    rng = joint_range(preset)
    bad = (th < rng[:, 0] - 1e-12) | (th > rng[:, 1] + 1e-12)
    if np.any(bad):
        i, j = np.argwhere(bad)[0]
        when = "" if times is None else f" at t = {float(np.asarray(times)[i]):.4g} s"
        raise HdfrmsError(f"{what}{when}: joint {j + 1} at {th[i, j]:.6g} rad is outside its "
                          f"range [{rng[j, 0]:.6g}, {rng[j, 1]:.6g}] rad ({preset.name} "
                          "preset: the motor within +-2 pi, the cylinders within their "
                          "strokes)")
