"""The servo drive's right-hand side: the machine with a free table, the drive and its loops.

docs/drive.md derives it. With a servo drive (scenario ``[drive]``) the table's travel s is a
free coordinate, the drive coordinate u (the nut's travel set by the screw's rotation) joins it,
and the controller adds its states; the state is :data:`SERVO_STATE_NAMES` (16)::

    y = (h1, h3, h5, theta_M, theta_B, s, w = u - s,   their rates (7),   z, F_m)

At each instant:

* the screw-nut force ``f_P = k_a (u - xi) + c_a (u' - xi')`` with ``xi = X_T - a`` the
  world-x displacement of the table point T where the ideal drive's thrust acts (the nut,
  ``X_T = h5 + s cos thB - h1 sin thB + a cos thM + (H - H_P) sin thM``), on the table at T
  along world x, ``-f_P`` on the drive;
* the table and base: :func:`feeddrive_reference.equations.corrected` with ``s'' = a_Mt``
  unknown and ``f_P`` given. Those equations are affine in ``a_Mt`` (their thrust is
  ``f_P(a_Mt) = f_0 + f_1 a_Mt``), so two evaluations give ``a_Mt = (f_P - f_0) / f_1`` and a
  third the accelerations at it: no formula of the machine is written twice;
* the friction ``mu N tanh(s' / v_s)`` (``sig = tanh(s' / v_s)`` in those equations);
* the drive ``m_d u'' = F_m - f_P - c_d u'``;
* the controller on the program ``r(t)`` (its ``r'``, ``r''``): ``v_c = K_p (r - y) + k_vff r'``,
  ``e_v = v_c - y'``, ``z' = e_v`` (integral only), ``F_cmd = K_v (e_v + z / T_i) +
  k_aff (M + m_d) r''``, ``tau_c F_m' = F_cmd - F_m`` (``tau_c > 0``), else ``F_m = F_cmd``
  (the state F_m then stays unused). ``y = u`` (motor feedback) or ``y = s`` (table).

Works on floats (``tr=math``) and on arrays (``tr=numpy``) alike, as the equations do; numba
compiles it unchanged (:mod:`feeddrive_reference.compiled`). Imports the standard library and
the equations only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import ModuleType
from typing import Any

from feeddrive_reference.equations import STATE_NAMES, corrected

#: The servo state: the machine's five coordinates, s and ``w = u - s`` (the drive's travel
#: relative to the table's: small, so the screw-nut deflection ``u - xi = w - (xi - s)`` is
#: computed without cancellation); their rates; the integral z of the velocity error [length]
#: and the motor force F_m [force] (a state with a force lag only).
SERVO_STATE_NAMES = (
    *STATE_NAMES[:5],
    "s",
    "w",
    *STATE_NAMES[5:],
    "s_dot",
    "w_dot",
    "z",
    "F_m",
)
#: Number of servo states.
N_SERVO = len(SERVO_STATE_NAMES)
#: Indices of the positions, the rates, z and F_m in the servo state.
POS, RATE, Z, FM = slice(0, 7), slice(7, 14), 14, 15

#: What :func:`servo` returns: the 16 derivatives' last nine (h1'' .. u'', z', F_m') and the
#: outputs f_P, F_m, N.
ServoSolved = tuple[Any, ...]


@dataclass(frozen=True, slots=True)
class DriveParameters:
    """The drive and its loops as plain floats (scenario units); docs/drive.md.

    ``inv_T_i`` is ``1 / T_i`` (0: no integral), ``table_feedback`` 1.0 for y = s and 0.0 for
    y = u, ``ff_mass`` the acceleration feedforward's mass ``M + m_d``, ``v_s`` the friction's
    velocity scale.
    """

    k_a: float
    c_a: float
    m_d: float
    c_d: float
    K_p: float
    K_v: float
    inv_T_i: float
    tau_c: float
    k_vff: float
    k_aff: float
    v_s: float
    ff_mass: float
    table_feedback: float

    @classmethod
    def from_drive(cls, drive: Any, table_mass: float) -> DriveParameters:
        """From a scenario's ``[drive]`` (:class:`feeddrive_mj.inputs.drive.Drive`)."""
        return cls(
            k_a=drive.k_a, c_a=drive.c_a, m_d=drive.m_d, c_d=drive.c_d, K_p=drive.K_p,
            K_v=drive.K_v, inv_T_i=0.0 if drive.T_i is None else 1.0 / drive.T_i,
            tau_c=drive.tau_c, k_vff=drive.k_vff, k_aff=drive.k_aff,
            v_s=drive.friction_velocity, ff_mass=table_mass + drive.m_d,
            table_feedback=1.0 if drive.feedback == "table" else 0.0,
        )  # fmt: skip


def nut_offset(p, y, tr: ModuleType = math):
    """``(xi - s, xi' - s')``: the world-x displacement of the thrust point T, ``X_T - a``,
    less the table's travel s, and its rate (each a small number, computed without the
    cancellation that ``xi`` and ``s``, both of the travel's size, would bring).

    ``y`` is the servo state (:data:`SERVO_STATE_NAMES`).
    """
    h1, h5, thm, thb, s = y[0], y[2], y[3], y[4], y[5]
    dh1, dh5, dthm, dthb, ds = y[7], y[9], y[10], y[11], y[12]
    cb, sb = tr.cos(thb), tr.sin(thb)
    cm, sm = tr.cos(thm), tr.sin(thm)
    e = p.H - p.H_P  # T is H - H_P above the guideway line, a along the table from A
    xs = s * (cb - 1.0) + h5 - h1 * sb + p.a * (cm - 1.0) + e * sm
    dxs = ds * (cb - 1.0) + dh5 - dthb * (s * sb + h1 * cb) - dh1 * sb + dthm * (e * cm - p.a * sm)
    return xs, dxs


def servo(p, dp, y, r, rd, rdd, tr: ModuleType = math) -> ServoSolved:
    """The servo machine at one instant (module docstring; docs/drive.md).

    Parameters
    ----------
    p : Parameters
        The machine and cutting force (:class:`feeddrive_reference.equations.Parameters`).
    dp : DriveParameters
        The drive and its loops.
    y : sequence of 16 floats, or of 16 arrays
        The servo state (:data:`SERVO_STATE_NAMES`).
    r, rd, rdd : float or array
        The program's position, speed and acceleration (the loops' reference).
    tr : module
        ``math`` for floats, ``numpy`` for arrays.

    Returns
    -------
    tuple
        ``(h1'', h3'', h5'', theta_M'', theta_B'', s'', w'', z', F_m', f_P, F_m, N)``.
    """
    s, w, ds, dw, z, fm_state = y[5], y[6], y[12], y[13], y[14], y[15]
    xs, dxs = nut_offset(p, y, tr)
    f_p = dp.k_a * (w - xs) + dp.c_a * (dw - dxs)  # u - xi = w - (xi - s)
    sig = tr.tanh(ds / dp.v_s)
    q = (y[0], y[1], y[2], y[3], y[4], y[7], y[8], y[9], y[10], y[11])
    o0 = corrected(p, q, s, ds, 0.0, sig, tr)
    o1 = corrected(p, q, s, ds, 1.0, sig, tr)
    acc = (f_p - o0[5]) / (o1[5] - o0[5])
    o = corrected(p, q, s, ds, acc, sig, tr)
    if dp.table_feedback > 0.0:
        err, vel = r - s, ds
    else:
        err, vel = (r - s) - w, ds + dw  # r - u, u'
    e_v = dp.K_p * err + dp.k_vff * rd - vel
    f_cmd = dp.K_v * (e_v + z * dp.inv_T_i) + dp.k_aff * dp.ff_mass * rdd
    if dp.tau_c > 0.0:
        f_m = fm_state
        dfm = (f_cmd - fm_state) / dp.tau_c
    else:
        f_m = f_cmd
        dfm = 0.0 * fm_state
    dz = e_v if dp.inv_T_i > 0.0 else 0.0 * z
    udd = (f_m - f_p - dp.c_d * (ds + dw)) / dp.m_d
    return o[0], o[1], o[2], o[3], o[4], acc, udd - acc, dz, dfm, f_p, f_m, o[6]
