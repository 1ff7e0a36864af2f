"""Independent checks of the reference's corrected equations: virtual work and energy.

The corrected variant (reference/equations.py ``corrected``, docs/derivation.md) is exact planar
rigid-body mechanics, so it must agree with a virtual-work (Lagrange) solve built only from the
points' positions, and conserve energy at any amplitude.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from feeddrive_reference.integration import ReferenceModel, program_segments
from scipy.integrate import simpson

from feeddrive_mj.inputs.presets import preset
from feeddrive_mj.linearization import central_jacobian

#: Virtual-work (Lagrange) cross-check with 4th-order finite differences of the positions
#: (step 1e-3: truncation ~1e-12, rounding ~1e-16/1e-6 = 1e-10 relative): 1e-7 relative.
LAGRANGE_TOL = 1e-7
#: Nonlinear remainder of the exact equations at 3x the deflection scale (above every run's
#: amplitude), relative to the linear response: measured 8.8e-5; it scales with amplitude, so
#: at the paper presets' amplitudes it is ~1e-5. A first-order model would drop this much.
NONLIN_TOL = 1e-4
#: Energy balance: DOP853 at rtol 1e-12 plus Simpson quadrature of the power on a 1e-3 grid
#: (error ~ (h omega)^4 / 180 ~ 1e-9 relative): 1e-7 of the largest energy term.
ENERGY_TOL = 1e-7


def paper():
    return preset("cycloidal-v0.01")


# ---------------------------------------------------------------------------------------------
# Independent check of the corrected equations: virtual work with finite-difference kinematics
# ---------------------------------------------------------------------------------------------


def _rot(th):
    return np.array([math.cos(th), math.sin(th)]), np.array([-math.sin(th), math.cos(th)])


def _points(mc, z):
    """World points as functions of z = (s, h1, h3, h5, theta_M, theta_B)."""
    s, h1, h3, h5, thm, thb = z
    tb, nb = _rot(thb)
    tm, nm = _rot(thm)
    D = np.array([h5, h3])
    A = D + s * tb + h1 * nb
    P = A + mc.a * tm - mc.H * nm
    return {
        "P": P,
        "Q": D + 0.5 * mc.L * tb,
        "nut": P + mc.H_P * nm,
        "cut": A + mc.c * tm - (mc.H + mc.H_W) * nm,
    }


def _jac(f, z, h=1e-6):
    """d f / d z (6 columns) by central differences of step ``h``."""
    return central_jacobian(f, np.asarray(z, dtype=float), [h] * 6)


def _conv(f, z, v, h=1e-3):
    """Second directional derivative d^2/de^2 f(z + e v) at 0 (4th-order stencil)."""
    f2, f1, f0, fm1, fm2 = (f(z + k * h * v) for k in (2, 1, 0, -1, -2))
    return (-f2 + 16 * f1 - 30 * f0 + 16 * fm1 - fm2) / (12 * h * h)


def _virtual_work_solve(sc, z, zd, acc, sigma):
    """Accelerations and f_P from sum_j (F - m a) . dr/dz_j = 0, independent of the model's
    equations (reference/equations.py): only the points' positions and the forces' laws."""
    mc = sc.machine
    fcx, fcy = sc.cutting.f_cx, sc.cutting.f_cy
    pts = lambda name: lambda zz: _points(mc, zz)[name]  # noqa: E731
    JP, JQ, Jn, Jc = (_jac(pts(k), z) for k in ("P", "Q", "nut", "cut"))
    cP, cQ = _conv(pts("P"), z, zd), _conv(pts("Q"), z, zd)
    eM, eB = np.eye(6)[4], np.eye(6)[5]
    mass = mc.M * JP.T @ JP + mc.I_M * np.outer(eM, eM) + mc.m * JQ.T @ JQ
    mass += mc.I_B * np.outer(eB, eB)
    bias = mc.M * JP.T @ cP + mc.m * JQ.T @ cQ
    s, h1, h3, h5, thm, thb = z
    sd, h1d, h3d, h5d, thmd, thbd = zd
    l, L = mc.l, mc.L
    phi, phid = thm - thb, thmd - thbd

    def potential(zz):
        _, a1, a3, a5, am, ab = zz
        return 0.5 * (
            mc.k1 * a1**2 + mc.k1 * (a1 + l * (am - ab)) ** 2 + mc.k2 * a3**2
            + mc.k2 * (a3 + L * ab) ** 2 + mc.k3 * a5**2
        )  # fmt: skip

    grad_v = central_jacobian(potential, z, [1e-6] * 6)[0]
    q = -grad_v
    q += mc.M * mc.g * JP[1] + mc.m * mc.g * JQ[1]  # gravity, +y
    # Rayleigh dissipation -dR/dzdot
    f2 = mc.c1 * h1d
    f4 = mc.c1 * (h1d + l * phid)
    q += -np.array([0, f2 + f4, 0, 0, l * f4, -l * f4])  # phi = theta_M - theta_B
    f6 = mc.c2 * h3d
    f8 = mc.c2 * (h3d + L * thbd)
    q += -np.array([0, 0, f6 + f8, mc.c3 * h5d, 0, L * f8])
    # friction pair along t_B on the guideway line at G = D + s t_B
    N = mc.k1 * h1 + f2 + mc.k1 * (h1 + l * phi) + f4
    tb, _ = _rot(thb)
    G = np.array([h5, h3]) + s * tb
    P = _points(mc, z)["P"]
    gT = np.array([[math.cos(thm), math.sin(thm)], [-math.sin(thm), math.cos(thm)]]) @ (G - P)

    def table_pt(zz):
        tm, nm = _rot(zz[4])
        return _points(mc, zz)["P"] + gT[0] * tm + gT[1] * nm

    def base_pt(zz):
        tb2, _ = _rot(zz[5])
        return np.array([zz[3], zz[2]]) + s * tb2

    Ff = -mc.mu * N * sigma * tb
    q += (_jac(table_pt, z) - _jac(base_pt, z)).T @ Ff
    q += Jc.T @ np.array([-fcx, fcy])
    # unknowns u = (h1'', h3'', h5'', thM'', thB'', f_P); thrust enters as f_P * Jn[0]
    A = np.zeros((6, 6))
    A[:, :5] = mass[:, 1:]
    A[:, 5] = -Jn[0]
    rhs = q - mass[:, 0] * acc - bias
    return np.linalg.solve(A, rhs)


def test_corrected_matches_virtual_work_at_large_amplitude():
    sc = paper().replace(machine={"g": 0.3}, cutting={"f_cx": 0.02, "f_cy": 0.03})
    model = ReferenceModel(sc, "corrected")
    rng = np.random.default_rng(7)
    for _ in range(5):
        z = np.array([0.5, 0.01, 0.02, -0.01, 0.0, 0.0]) + rng.normal(size=6) * [
            0.1, 0.01, 0.01, 0.01, 0.1, 0.1,
        ]  # fmt: skip
        zd = rng.normal(size=6) * [0.3, 0.1, 0.1, 0.1, 0.5, 0.5]
        acc, sigma = 0.2, 1.0
        y = [*z[1:], *zd[1:]]
        got = np.array(model.solve(y, z[0], zd[0], acc, sigma)[:6])
        want = _virtual_work_solve(sc, z, zd, acc, sigma)
        err = np.abs(got - want) / np.abs(want).max()
        assert err.max() < LAGRANGE_TOL, f"corrected vs virtual work: {err}"


def test_linearization_error_is_small():
    """What small-angle forms would drop (the corrected model keeps exact trigonometry):
    the paper's own small-angle Newton-Euler differs from the exact one by O(theta) relative.
    Measured here as the difference of the corrected run from its own linearization."""
    sc = paper()
    model = ReferenceModel(sc, "corrected")
    y = model.static_state(0.6)
    y[:5] += model.scales()[:5] * [3, 3, 3, 3, 3]
    y[5:] += model.scales()[5:] * 3
    seg = program_segments(sc.program())[0]
    full = model.rhs(20.0, y, seg)
    # first-order Taylor about the rigid configuration y = 0 (central differences)
    base = model.rhs(20.0, np.zeros(10), seg)
    jac = central_jacobian(lambda yy: model.rhs(20.0, yy, seg), np.zeros(10), 1e-3 * model.scales())
    lin = base + jac @ y
    rel = np.abs(full - lin)[5:] / np.abs(full[5:] - base[5:]).max()
    # quadratic terms relative to linear ones ~ amplitude (1e-5 rad): far below 1e-4
    assert rel.max() < NONLIN_TOL, f"nonlinear remainder {rel.max():.2e}"


# ---------------------------------------------------------------------------------------------
# Energy balance (corrected: exact mechanics, so it holds at any amplitude)
# ---------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_energy_balance_large_amplitude():
    sc = paper().replace(
        machine={"g": 0.05, "mu": 0.3},
        motion={"s_start": 0.2, "s_end": 0.7, "duration": 6.0},
        cutting={"f_cx": 0.01, "f_cy": 0.02},
        simulation={"t_end": 8.0},
    )
    mc = sc.machine
    model = ReferenceModel(sc, "corrected")
    y0 = model.static_state(0.2)
    y0[:5] += [0.005, 0.01, -0.01, 0.03, -0.02]
    y0[5:] += [0.02, -0.05, 0.05, 0.2, 0.1]
    t = np.linspace(0.0, 8.0, 8001)
    Y = model.integrate(y0, t, rtol=1e-12)
    prog = sc.program()
    s, V, acc = prog.evaluate(t)
    # sgn(V) of the piece each sample belongs to, taken from the LEFT at the stop (t = 6) so
    # that the power is smooth on [0, 6]; [6, 8] is integrated separately with sgn = 0. (The
    # perturbed start slides relative to the base even at V = 0, so sgn matters at t = 0+.)
    sigma = np.where(t <= 6.0, 1.0, 0.0)
    pts = {n: (lambda zz, n=n: _points(mc, zz)[n]) for n in ("P", "Q", "nut", "cut")}

    def energy_and_power(k, sig):
        z = np.array([s[k], *Y[:5, k]])
        zd = np.array([V[k], *Y[5:, k]])
        vP, vQ, vn, vc = (_jac(pts[n], z) @ zd for n in ("P", "Q", "nut", "cut"))
        h1, h3, h5, thm, thb, h1d, h3d, h5d, thmd, thbd = Y[:, k]
        phi, phid = thm - thb, thmd - thbd
        P, Q = pts["P"](z), pts["Q"](z)
        kin = 0.5 * (mc.M * vP @ vP + mc.I_M * thmd**2 + mc.m * vQ @ vQ + mc.I_B * thbd**2)
        pot = 0.5 * (
            mc.k1 * h1**2 + mc.k1 * (h1 + mc.l * phi) ** 2 + mc.k2 * h3**2
            + mc.k2 * (h3 + mc.L * thb) ** 2 + mc.k3 * h5**2
        ) - mc.g * (mc.M * P[1] + mc.m * Q[1])  # fmt: skip
        diss = (
            mc.c1 * h1d**2 + mc.c1 * (h1d + mc.l * phid) ** 2 + mc.c2 * h3d**2
            + mc.c2 * (h3d + mc.L * thbd) ** 2 + mc.c3 * h5d**2
        )  # fmt: skip
        N = mc.k1 * (2 * h1 + mc.l * phi) + mc.c1 * (2 * h1d + mc.l * phid)
        # friction power: force -mu N sgn t_B times the sliding velocity of the table over the
        # base at the guideway point G = D + s t_B (table material point minus base point)
        tb = np.array([math.cos(thb), math.sin(thb)])
        G = np.array([h5, h3]) + s[k] * tb
        rT = G - P
        vT = vP + thmd * np.array([-rT[1], rT[0]])
        vB = np.array([h5d, h3d]) + s[k] * thbd * np.array([-tb[1], tb[0]])
        p_fric = -mc.mu * N * sig * tb @ (vT - vB)
        f_p = model.solve(list(Y[:, k]), s[k], V[k], acc[k], sig)[5]
        return kin + pot, -diss + p_fric + f_p * vn[0] + np.array([-0.01, 0.02]) @ vc

    E = np.empty(t.size)
    power = np.empty(t.size)
    for k in range(t.size):
        E[k], power[k] = energy_and_power(k, sigma[k])
    i6 = 6000
    p6_right = energy_and_power(i6, 0.0)[1]
    w4 = simpson(power[:4001], x=t[:4001])
    w6 = simpson(power[: i6 + 1], x=t[: i6 + 1])
    w8 = w6 + simpson(np.concatenate([[p6_right], power[i6 + 1 :]]), x=t[i6:])
    scale = max(np.abs(E - E[0]).max(), abs(w4), abs(w6), abs(w8))
    for idx, w in ((4000, w4), (i6, w6), (8000, w8)):
        resid = abs(E[idx] - E[0] - w) / scale
        assert resid < ENERGY_TOL, f"energy balance off by {resid:.2e} at t = {t[idx]}"
