"""The right-hand side: the corrected and the as-printed equations at one instant.

At each instant the unknowns

    x = (h1'', h3'', h5'', theta_M'', theta_B'', f_P)

come from ONE linear system: the table's Newton-Euler equations (paper eqs 14-16) and the
base's (eqs 18-20), with s'' = a_Mt prescribed by the motion program. The system is block
triangular: the base moment equation (20) holds no unknown but theta_B''; the base force
equations (18-19) then give h5'' and h3''; the table's three equations (14-16) leave a 3x3
system in (h1'', theta_M'', f_P) that :func:`table_solve` eliminates by hand (two rows hold
f_P linearly, eq 15 does not hold it at all). :func:`corrected` is docs/derivation.md;
:func:`as_printed` is the text (docs/errata.md), with the fixes of
:data:`feeddrive_reference.errata.ERRATA_FIXES` applied one row at a time.

Both functions take the state as a sequence of 10 (see :data:`STATE_NAMES`) and work on floats
(``tr=math``, the integrator's fast path) and on arrays of shape (10, n) alike (``tr=numpy``,
the outputs on the whole grid). Imports the standard library and :mod:`feeddrive_mj.contract`
(the machine's fields and the states) only.
"""

from __future__ import annotations

import math
from collections.abc import Set
from dataclasses import make_dataclass
from types import ModuleType
from typing import Any

from feeddrive_mj.contract import MACHINE_FIELDS, STATES, ScenarioLike

#: Names of the state components, in order (paper frame, scenario units):
#: :data:`feeddrive_mj.contract.STATES`.
STATE_NAMES = STATES

#: What the equations return: ``(h1'', h3'', h5'', theta_M'', theta_B'', f_P, N)``.
Solved = tuple[Any, Any, Any, Any, Any, Any, Any]


def _parameter_names() -> list[str]:
    """The machine's fields (:data:`feeddrive_mj.contract.MACHINE_FIELDS`, in order) with the
    table length ``l`` after ``b``, then the cutting force."""
    names = []
    for key in MACHINE_FIELDS:
        names.append(key)
        if key == "b":
            names.append("l")
    return [*names, "f_cx", "f_cy"]


def _from_scenario(cls: type, scenario: ScenarioLike) -> Any:
    """The scenario's machine and cutting force."""
    mc = scenario.machine
    values = {k: getattr(mc, k) for k in MACHINE_FIELDS}
    return cls(**values, l=mc.a + mc.b, f_cx=scenario.cutting.f_cx, f_cy=scenario.cutting.f_cy)


#: The machine and cutting force as plain floats, in the paper's symbols (scenario units): one
#: field per machine key, ``l = a + b`` (the table length) and the cutting force ``f_cx``
#: (toward -x), ``f_cy`` (toward +y, down). ``Parameters.from_scenario(scenario)`` builds one.
Parameters = make_dataclass(
    "Parameters",
    [(name, float) for name in _parameter_names()],
    frozen=True,
    slots=True,
    namespace={"from_scenario": classmethod(_from_scenario), "__module__": __name__},
)
Parameters.__doc__ = (
    "The machine (feeddrive_mj.contract.MACHINE_FIELDS), l = a + b and the cutting force "
    "f_cx, f_cy, as plain floats (scenario units)."
)


def table_solve(mass, inertia, cx1, cx2, cy1, cy2, arm, rx, ry, rr):
    """Solve the table's three equations for ``(h1'', theta_M'', f_P)``.

    Rows (eqs 14, 15, 16 in the form both variants share)::

        M cx1 h1'' + M cx2 thM'' - f_P = rx       (x force)
        M cy1 h1'' + M cy2 thM''       = ry       (y force: no f_P)
        I_M thM''   + arm f_P          = rr       (moment about P)

    Eliminating f_P with the first row leaves a 2x2 system solved by Cramer's rule. Works on
    floats and on numpy arrays alike.
    """
    b11 = mass * cy1
    b12 = mass * cy2
    b21 = arm * mass * cx1
    b22 = inertia + arm * mass * cx2
    r2 = rr + arm * rx
    det = b11 * b22 - b12 * b21
    h1dd = (ry * b22 - b12 * r2) / det
    thmdd = (b11 * r2 - b21 * ry) / det
    f_p = mass * cx1 * h1dd + mass * cx2 * thmdd - rx
    return h1dd, thmdd, f_p


def corrected(p: Parameters, y, s, V, acc, sig, tr: ModuleType = math) -> Solved:
    """Exact planar rigid-body mechanics of the machine (docs/derivation.md, section 3).

    Parameters
    ----------
    p : Parameters
        The machine and cutting force.
    y : sequence of 10 floats, or of 10 arrays
        State (:data:`STATE_NAMES`) [length, rad, length/time, rad/time].
    s, V, acc, sig : float or array
        Program position, velocity, acceleration of A along the base; sgn(V), sgn(0) = 0.
    tr : module
        ``math`` for floats, ``numpy`` for arrays.

    Returns
    -------
    tuple
        ``(h1'', h3'', h5'', theta_M'', theta_B'', f_P, N)`` (:data:`Solved`).
    """
    h1, h3, h5, thm, thb, dh1, dh3, dh5, dthm, dthb = y
    M, m, L, a, l, H = p.M, p.m, p.L, p.a, p.l, p.H
    mu, g = p.mu, p.g
    phi = thm - thb
    dphi = dthm - dthb
    cb, sb = tr.cos(thb), tr.sin(thb)  # t_B = (cb, sb), n_B = (-sb, cb)
    cm, sm = tr.cos(thm), tr.sin(thm)  # t_M = (cm, sm), n_M = (-sm, cm)
    cp = cm * cb + sm * sb  # cos(phi)
    sp = sm * cb - cm * sb  # sin(phi)
    # interface forces, eq 17 (17c mended): f1 = k1 h1, f2 = c1 h1', f3 = k1 (h1 + l phi)...
    f12 = p.k1 * h1 + p.c1 * dh1
    f34 = p.k1 * (h1 + l * phi) + p.c1 * (dh1 + l * dphi)
    N = f12 + f34
    # support forces, eq 21: generalized forces in (h5, h3, theta_B about D)
    f56 = p.k2 * h3 + p.c2 * dh3
    f78 = p.k2 * (h3 + L * thb) + p.c2 * (dh3 + L * dthb)
    f910 = p.k3 * h5 + p.c3 * dh5
    fr = mu * N * sig  # friction magnitude along t_B (on the table: -fr t_B)

    # --- base, eq 20 (moment about Q): interface wrench +N n_B at A and +l f34; the
    # friction line passes through Q; supports -L f78 about D moved to Q.
    tau_b = (s - 0.5 * L) * N + l * f34 - L * f78 + 0.5 * L * cb * (f56 + f78) - 0.5 * L * sb * f910
    thbdd = tau_b / p.I_B
    # eqs 18-19: m a_Q = N n_B + fr t_B - supports + m g j, a_Q = D'' + L/2 (thB'' n_B
    # - thB'^2 t_B) (eq 11 exact)
    fbx = -N * sb + fr * cb - f910
    fby = N * cb + fr * sb - (f56 + f78) + m * g
    h5dd = fbx / m + 0.5 * L * (thbdd * sb + dthb * dthb * cb)
    h3dd = fby / m - 0.5 * L * (thbdd * cb - dthb * dthb * sb)

    # --- table: a_P = D'' + a_Mt t_B + thB''(s n_B - h1 t_B) + h1'' n_B
    #     + thM''(a n_M + H t_M) + w     (eqs 8, 12-13 exact; derivation.md eq D8)
    # w: 2 V thB' n_B (Coriolis) - s thB'^2 t_B - 2 h1' thB' t_B - h1 thB'^2 n_B
    #    - a thM'^2 t_M + H thM'^2 n_M
    wb2 = dthb * dthb
    wm2 = dthm * dthm
    tcoef = acc - s * wb2 - 2.0 * dh1 * dthb - h1 * thbdd  # along t_B
    ncoef = 2.0 * V * dthb + s * thbdd - h1 * wb2  # along n_B
    apx = h5dd + tcoef * cb - ncoef * sb - a * wm2 * cm - H * wm2 * sm
    apy = h3dd + tcoef * sb + ncoef * cb - a * wm2 * sm + H * wm2 * cm
    # e = a n_M + H t_M multiplies thM''
    ex = -a * sm + H * cm
    ey = a * cm + H * sm
    # forces on the table (eqs 14-15 exact): -N n_B - fr t_B + f_P i + cutting + M g j
    rx = N * sb - fr * cb - p.f_cx - M * apx
    ry = -N * cb - fr * sb + p.f_cy + M * g - M * apy
    # moment about P (eq 16 exact): interfaces N (a cos phi + H sin phi) - l f34;
    # friction fr (H cos phi - h1 - a sin phi); cutting at (c - a) t_M - H_W n_M from P.
    ca = p.c - a
    rr = (
        N * (a * cp + H * sp)
        - l * f34
        + fr * (H * cp - h1 - a * sp)
        + p.f_cy * (ca * cm + p.H_W * sm)
        - p.f_cx * (p.H_W * cm - ca * sm)
    )
    # thrust f_P i at the nut P + H_P n_M: moment -H_P cos(thM) f_P
    arm = p.H_P * cm
    h1dd, thmdd, f_p = table_solve(M, p.I_M, -sb, ex, cb, ey, arm, rx, ry, rr)
    return h1dd, h3dd, h5dd, thmdd, thbdd, f_p, N


# It mirrors eqs 11-21 as printed, term by term and in the paper's order, so that each erratum
# of docs/errata.md is one visible switch next to the printed term it replaces.
# long: one function on purpose: split, the printed equations would no longer read as printed.
def as_printed(
    p: Parameters, y, s, V, acc, sig, tr: ModuleType = math, fixes: Set[str] = frozenset()
) -> Solved:
    """Eqs 11-21 as printed (17c mended, friction times sgn V): docs/errata.md.

    Each fix in ``fixes`` (:data:`feeddrive_reference.errata.ERRATA_FIXES`) swaps its printed
    term for the corrected one; without fixes the arithmetic is the printed equations' exactly.
    Arguments and result as :func:`corrected`.
    """
    h1, h3, h5, thm, thb, dh1, dh3, dh5, dthm, dthb = y
    M, m, L, a, b, l, H = p.M, p.m, p.L, p.a, p.b, p.l, p.H
    mu, g = p.mu, p.g
    fx = fixes
    phi = thm - thb
    dphi = dthm - dthb
    cb, sb = tr.cos(thb), tr.sin(thb)
    cm, sm = tr.cos(thm), tr.sin(thm)
    cp, sp = tr.cos(phi), tr.sin(phi)
    f12 = p.k1 * h1 + p.c1 * dh1  # eqs 17a-b
    f34 = p.k1 * (h1 + l * phi) + p.c1 * (dh1 + l * dphi)  # eqs 17c (mended), 17d
    N = f12 + f34
    f56 = p.k2 * h3 + p.c2 * dh3  # eqs 21a-b
    f78 = p.k2 * (h3 + L * thb) + p.c2 * (dh3 + L * dthb)  # eqs 21c-d
    f910 = p.k3 * h5 + p.c3 * dh5  # eqs 21e-f
    fr = mu * N * sig  # mu N of eqs 14-15, 18-19, times sgn(V) (docs/conventions.md)

    # eq 20; E12: supports ((f5+f6) - (f7+f8)) cos thB L/2 -> L/2 cos thB (f5..f8) - L f78
    if "E12-support-moment" in fx:
        t_sup = 0.5 * L * cb * (f56 + f78) - L * f78
    else:
        t_sup = (f56 - f78) * cb * 0.5 * L
    tau_b = t_sup - f12 * (0.5 * L - s) + f34 * (s + l - 0.5 * L) - f910 * sb * 0.5 * L
    thbdd = tau_b / p.I_B
    # eqs 18, 19 with a_B of eq 11:
    # a_Bx = h5'' - L/2 thB'' thB - L/2 thB'^2;  a_By = h3'' + L/2 thB'' - L/2 thB'^2 thB
    wb2 = dthb * dthb
    h5dd = (-f910 - N * sb + fr * cb) / m + 0.5 * L * (thbdd * thb + wb2)
    h3dd = (N * cb - (f56 + f78) + fr * sb + m * g) / m - 0.5 * L * (thbdd - wb2 * thb)

    # E2 (rows 2-3): Coriolis coefficient 3 -> 2
    k_cor = 2.0 if "E2-coriolis" in fx else 3.0
    # E4 (row 4): eq 12's H thB'' -> H thM'' (moves into the thM'' coefficient below)
    fix4 = "E4-H-thetaM" in fx
    # E5 (row 5): eq 12's + a thB'^2 - a thB' thM' -> absent
    fix5 = "E5-rate-squares" in fx
    # E6 (row 6): H thB'^2 thB, H thB'^2, H thB'' thB -> H thM'^2 thM, H thM'^2, H thM'' thM
    fix6 = "E6-H-thetaM-2nd" in fx
    # E7 (row 7): eq 12's -a thB'^2 thB^2 + a thB'^2 thB thM and eq 13's a thB'^2 thM
    # - a thB' thM' thM + a thB'' thB^2 - a thB'' thB thM -> absent
    fix7 = "E7-extra-terms" in fx
    wm2 = dthm * dthm
    # eq 12 without its h1'' and thM'' terms (-h1'' thB and -a thM'' thM)
    ax0 = (
        acc
        - k_cor * V * dthb * thb
        - k_cor * dh1 * dthb
        + (0.0 if fix5 else a * wb2)
        - s * wb2
        - (H * wm2 * thm if fix6 else H * wb2 * thb)
        + h1 * wb2 * thb
        - (0.0 if fix7 else a * wb2 * thb * thb)
        + (0.0 if fix7 else a * wb2 * thb * thm)
        - (0.0 if fix5 else a * dthb * dthm)
        - a * dthm * dthm
        + h5dd
        + (0.0 if fix4 else H * thbdd)
        - h1 * thbdd
        - s * thbdd * thb
    )
    # eq 13 without its h1'' and a thM'' terms
    ay0 = (
        acc * thb
        + k_cor * V * dthb
        - k_cor * dh1 * dthb * thb
        + (H * wm2 if fix6 else H * wb2)
        - h1 * wb2
        - s * wb2 * thb
        + (0.0 if fix7 else a * wb2 * thm)
        - (0.0 if fix7 else a * dthb * dthm * thm)
        - a * dthm * dthm * thm
        + h3dd
        + s * thbdd
        + (0.0 if fix6 else H * thbdd * thb)
        - h1 * thbdd * thb
        + (0.0 if fix7 else a * thbdd * thb * thb)
        - (0.0 if fix7 else a * thbdd * thb * thm)
    )
    # thM'' coefficients of eqs 12 (-a thM, + H with E4) and 13 (a, + H thM with E6)
    cx2 = -a * thm + H if fix4 else -a * thm
    cy2 = a + H * thm if fix6 else a
    # eq 14: N sin thB - mu N cos thB + f_P - f_cx = M a_Mx
    rx = N * sb - fr * cb - p.f_cx - M * ax0
    # eq 15: -N cos thB - mu N sin thB + f_cy + M g = M a_My
    ry = -N * cb - fr * sb + p.f_cy + M * g - M * ay0
    # eq 16 without -f_P h_P; h_P = H_P - [h1 + (a+b)/2 sin thM] (nomenclature)
    ca = p.c - a
    if "E10-interface-moment" in fx:  # row 10: the interface wrench's moment about P
        m_left, m_right = N * (a * cp + H * sp), l * f34
    else:
        m_left, m_right = f12 * cp * a, f34 * cp * b
    if "E11-cutting-arm" in fx:  # row 11: + f_cy H_W sin thM
        m_cut = p.f_cy * (ca * cm + p.H_W * sm)
    else:
        m_cut = p.f_cy * ca * cm
    if "E8-friction-arm" in fx:  # row 8: the right interface's friction on the same line
        arm_r = H * cp - h1 - a * sp
    else:
        arm_r = H - h1 - l * sp
    rr = (
        m_left
        + m_cut
        - m_right
        + mu * sig * f12 * (H - h1 - a * sp)
        - p.f_cx * (p.H_W * cm - ca * sm)
        + mu * sig * f34 * arm_r
    )
    if "E9-thrust-arm" in fx:  # row 9: table-fixed nut H_P below P
        h_p = p.H_P * cm
    else:
        h_p = p.H_P - (h1 + 0.5 * l * sm)
    h1dd, thmdd, f_p = table_solve(M, p.I_M, -thb, cx2, 1.0, cy2, h_p, rx, ry, rr)
    return h1dd, h3dd, h5dd, thmdd, thbdd, f_p, N
