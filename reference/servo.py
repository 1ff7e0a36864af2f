"""The servo-driven machine: integration, the closed loop's rest state, poles and stability.

:class:`ServoModel` is :class:`~feeddrive_reference.integration.ReferenceModel` with the servo
right-hand side (:func:`feeddrive_reference.servo_equations.servo`, the corrected equations with
the table free, the drive and its loops; docs/drive.md) on the 16 states of
:data:`~feeddrive_reference.servo_equations.SERVO_STATE_NAMES`, integrated by the same
piecewise DOP853 between the program's breakpoints (the loops' reference r(t) has the program's
breakpoints) with the same tolerances. :func:`simulate_servo` is the engine contract for a
scenario with ``[drive]``. Imports numpy, the reference's modules and the contract.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from feeddrive_reference import compiled as compiled_rhs
from feeddrive_reference.integration import (
    ReferenceDivergenceError,
    ReferenceModel,
    solver_info,
)
from feeddrive_reference.segments import Segment, hold_segments
from feeddrive_reference.servo_equations import (
    FM,
    N_SERVO,
    SERVO_STATE_NAMES,
    DriveParameters,
    Z,
    nut_offset,
    servo,
)

from feeddrive_mj.contract import EQUILIBRIUM_KEYS, SERVO_SIGNALS, SIGNALS, EngineOutput
from feeddrive_mj.linearization import HELD_STEP, SERVO_RATE_STEP_OF_VS, central_jacobian

#: Real part of a closed-loop pole, relative to the largest |pole|, above which the loop is
#: unstable: a marginal pole of the exact loop sits at 0 to the rounding of the central
#: differences (~1e-10 of the largest pole here), and every pole of a damped loop lies left.
UNSTABLE_REAL_PART = 1e-8
#: The gains whose sensitivity names the key of an unstable loop, in the order they are tried.
GAIN_KEYS = ("K_p", "K_v", "T_i", "tau_c", "k_a", "c_a", "k_vff")


class ServoModel(ReferenceModel):
    """The machine with a servo drive (scenario ``[drive]``), corrected equations only.

    Parameters
    ----------
    scenario : Scenario
        With ``drive`` set.
    compiled : bool, optional
        The numba-compiled right-hand side (bit-identical) or, ``False``, the Python one;
        default compiled when numba is installed.
    integrator : str, optional
        ``"cyrk"`` (CyRK's DOP853 calling the servo kernel's C callback, the default where
        CyRK and numba import) or ``"scipy"``, as for :class:`ReferenceModel`.
    """

    n_states = N_SERVO

    def __init__(
        self, scenario: Any, compiled: bool | None = None, integrator: str | None = None
    ) -> None:
        if scenario.drive is None:
            raise ValueError("drive: the servo model needs a scenario with [drive]")
        super().__init__(scenario, "corrected", None, compiled=compiled, integrator=integrator)
        self.drive = scenario.drive
        self.dparams = DriveParameters.from_drive(scenario.drive, scenario.machine.M)

    # ------------------------------------------------------------------ right-hand side
    def servo_solve(self, y: Any, r: Any, rd: Any, rdd: Any, trig: Any = math) -> tuple:
        """:func:`~feeddrive_reference.servo_equations.servo` for this machine and drive."""
        return servo(self.params, self.dparams, y, r, rd, rdd, trig)

    def rhs(self, t: float, y: np.ndarray, segment: Segment) -> np.ndarray:
        """``dy/dt`` of the 16 servo states on one segment (the pure-Python definition)."""
        r, rd, rdd = segment.motion(t)
        yl = y.tolist()
        try:
            o = servo(self.params, self.dparams, yl, r, rd, rdd, math)
        except ZeroDivisionError:  # a trial stage off the solution: rejected (_kernels.ERROR_MODEL)
            return np.full(N_SERVO, np.nan)
        return np.array([*yl[7:14], *o[:9]])

    def segment_rhs(self, segment: Segment) -> tuple[Any, tuple]:
        """``(fun, args)`` for the integrator: the compiled servo kernel with the segment's
        data bound when this model is compiled and the piece is one the kernels evaluate (on
        the CyRK path its C callback, so that a process compiles one servo kernel), else
        :meth:`rhs` (bit for bit the same)."""
        if not self.compiled or not compiled_rhs.servo_supports(segment.piece):
            return self.rhs, (segment,)
        data = compiled_rhs.servo_data(self.params, self.dparams, segment.piece)
        if self.integrator == "cyrk":
            flat = data.view(np.float64)
            return compiled_rhs.CallbackRHS(compiled_rhs.servo_callback(), flat, N_SERVO), ()
        return _bind(compiled_rhs.servo_kernel(), data), ()

    def segment_callback(self, segment: Segment) -> tuple[int, np.ndarray, int] | None:
        """CyRK's C callback of the servo kernel, the segment's record as its float64 ``args``
        and the record's evaluation counter; ``None`` for a piece the kernel does not
        evaluate."""
        if not compiled_rhs.servo_supports(segment.piece):
            return None
        data = compiled_rhs.servo_data(self.params, self.dparams, segment.piece)
        address = int(compiled_rhs.servo_callback().address)
        return address, data.view(np.float64), compiled_rhs.SERVO_NFEV_AT

    def scales(self) -> np.ndarray:
        """Magnitudes of the 16 states for ``atol`` and difference steps.

        The machine's deflection scale ``x_c`` (:meth:`ReferenceModel.scales`) for the five
        coordinates, s and w too (their errors are what the following error and the
        screw-nut deflection measure); rates times the faster of the machine's frequency
        bound and the drive's axial frequency; z: ``F_c T_i / K_v``, F_m: ``F_c``, with ``F_c``
        the largest load plus ``m_d a_peak``.
        """
        base = super().scales()
        p, dr = self.params, self.drive
        x_c = float(base[0])
        prog = self.scenario.program()
        tt = np.linspace(0.0, prog.duration, 2001)
        acc = float(np.max(np.abs(prog.evaluate(tt)[2])))
        f_c = (p.M + dr.m_d) * acc + p.M * p.g + p.m * p.g + abs(p.f_cx) + abs(p.f_cy)
        omega = max(self.omega_bound, dr.axial_frequency(p.M))
        q = np.array([*base[:5], x_c, x_c])
        rates = np.array([*(base[:5] * omega), x_c * omega, x_c * omega])
        t_i = dr.T_i if dr.T_i is not None else 1.0 / dr.K_p
        return np.concatenate([q, rates, [f_c * t_i / dr.K_v, f_c]])

    # ------------------------------------------------------------------ rest and poles
    def active(self) -> list[int]:
        """The states that move: positions, rates, z with an integral, F_m with a lag."""
        idx = list(range(14))
        if self.drive.integral:
            idx.append(Z)
        if self.drive.lag:
            idx.append(FM)
        return idx

    def _unknowns(self) -> list[int]:
        """The rest state's unknowns: the seven positions, z and F_m where they are states."""
        return [i for i in self.active() if i < 7 or i >= 14]

    def rest_state(self, r: float) -> np.ndarray:
        """The closed loop at rest on the reference ``r`` [length]: the 16 states.

        Newton's method on the accelerations and the controller's derivatives (rates zero,
        r' = r'' = 0; tanh(0) = 0: no friction) in the positions and the active controller
        states, from the ideal drive's static equilibrium at ``s = r``. With an integral, y = r
        and the integral carries the static load; without, ``r - y = f_P / (K_p K_v)``.
        """
        ideal = ReferenceModel(self.scenario, "corrected", compiled=self.compiled)
        y = np.zeros(N_SERVO)
        y10 = ideal.static_state(r)
        y[:5] = y10[:5]
        y[5] = r
        f_p = float(ideal.solve(y10.tolist(), float(r), 0.0, 0.0, 0.0)[5])
        y[6] = nut_offset(self.params, y.tolist())[0] + f_p / self.drive.k_a  # w
        y[Z] = f_p / (self.drive.K_v * self.dparams.inv_T_i) if self.drive.integral else 0.0
        y[FM] = f_p if self.drive.lag else 0.0
        unknown = self._unknowns()
        residual_rows = [7 + i if i < 7 else i for i in unknown]  # accelerations, z', F_m'
        fun, args = self.segment_rhs(hold_segments(r)[0])
        scale = self.scales()

        def res(x: np.ndarray) -> np.ndarray:
            yy = y.copy()
            yy[unknown] = x
            return fun(0.0, yy, *args)[residual_rows]

        x = y[unknown].copy()
        steps = 1e-2 * scale[unknown]
        for _ in range(30):
            dx = np.linalg.solve(central_jacobian(res, x, steps), -res(x))
            x += dx
            if np.all(np.abs(dx) <= 1e-13 * scale[unknown] + 4e-16 * np.abs(x)):
                break
        else:
            raise ReferenceDivergenceError(
                f"reference (servo): scenario {self.scenario.name!r}: the closed loop's rest "
                f"at r = {r:g} did not converge"
            )
        y[unknown] = x
        return y

    def closed_loop_matrix(self, r: float) -> tuple[np.ndarray, list[int]]:
        """The closed loop linearised about its rest at ``r``: ``A`` over :meth:`active`.

        Central differences with steps 1e-2 of :meth:`scales` (the right-hand side is linear
        at that scale but for the trigonometry of angles ~1e-6 and friction's tanh), the
        table's speed's at most :data:`~feeddrive_mj.linearization.SERVO_RATE_STEP_OF_VS` of
        v_s, where tanh(s'/v_s) is its slope to 3e-9, and the travel's at least
        :data:`~feeddrive_mj.linearization.HELD_STEP` L: s is of the travel's size, and a step of
        the deflections' scale would carry the rounding of ``s + h`` (1e-5 relative on a rigid
        machine, whose deflection scale is 1e4 times smaller); the equations are linear in s
        at fixed angles.
        """
        y0 = self.rest_state(r)
        idx = self.active()
        fun, args = self.segment_rhs(hold_segments(r)[0])

        def f(x: np.ndarray) -> np.ndarray:
            yy = y0.copy()
            yy[idx] = x
            return fun(0.0, yy, *args)[idx]

        steps = 1e-2 * self.scales()
        steps[5] = max(steps[5], HELD_STEP * self.params.L)  # s: a step above its rounding
        steps[12] = min(steps[12], SERVO_RATE_STEP_OF_VS * self.drive.friction_velocity)  # s'
        return central_jacobian(f, y0[idx].copy(), steps[idx]), idx

    def poles(self, r: float) -> np.ndarray:
        """The closed loop's poles at rest on ``r`` [1/time], sorted by |pole|."""
        lam = np.linalg.eigvals(self.closed_loop_matrix(r)[0])
        return lam[np.argsort(np.abs(lam), kind="stable")]


def _bind(kern: Any, data: np.ndarray) -> Any:
    def fun(t: float, y: np.ndarray) -> np.ndarray:
        return kern(data, t, y)

    return fun


def unstable_pole(poles: np.ndarray) -> complex | None:
    """The pole furthest right if it lies right of :data:`UNSTABLE_REAL_PART` x max |pole|."""
    worst = poles[int(np.argmax(poles.real))]
    if worst.real > UNSTABLE_REAL_PART * float(np.max(np.abs(poles))):
        return complex(worst)
    return None


# --------------------------------------------------------------------------------------------
# The engine contract
# --------------------------------------------------------------------------------------------


def rest_values(model: ServoModel, r: float) -> dict[str, float]:
    """The contract's equilibrium keys of the closed loop at rest on ``r``."""
    y = model.rest_state(r)
    o = model.servo_solve(y.tolist(), float(r), 0.0, 0.0)
    out = {k: float(y[SERVO_STATE_NAMES.index(k)]) for k in EQUILIBRIUM_KEYS[:5]}
    out["f_P"] = float(o[9])
    out["N"] = float(o[11])
    return out


def simulate_servo(
    scenario: Any, rtol: float, compiled: bool | None = None, integrator: str | None = None
) -> EngineOutput:
    """Run a scenario with ``[drive]`` (the engine contract; docs/drive.md).

    Starts at the closed loop's rest on ``r = s_start`` and integrates piecewise between the
    program's breakpoints with DOP853 (``integrator``: CyRK's or SciPy's, as
    :func:`feeddrive_reference.simulate`), ``atol = rtol * ServoModel.scales()``.
    """
    model = ServoModel(scenario, compiled=compiled, integrator=integrator)
    prog = scenario.program()
    y0 = model.rest_state(prog.s_start)
    t = scenario.times()
    atol = rtol * model.scales()
    stats: dict[str, Any] = {}
    Y = model.integrate(y0, t, rtol=rtol, atol=atol, stats=stats)
    r, rd, rdd = prog.evaluate(t)
    o = model.servo_solve(list(Y), r, rd, rdd, np)
    sig = {
        "s": Y[5],
        "v": Y[12],
        "a": o[5],
        "h1": Y[0],
        "h3": Y[1],
        "h5": Y[2],
        "theta_M": Y[3],
        "theta_B": Y[4],
        "f_P": o[9],
        "N": o[11],
        "h1_dot": Y[7],
        "h3_dot": Y[8],
        "h5_dot": Y[9],
        "theta_M_dot": Y[10],
        "theta_B_dot": Y[11],
        "s_ref": r,
        "u": Y[5] + Y[6],
        "F_m": o[10] * np.ones_like(r),
        "e": r - Y[5],
    }
    signals = {k: np.ascontiguousarray(sig[k], dtype=float) for k in (*SIGNALS, *SERVO_SIGNALS)}
    info = {
        "engine": "reference",
        "variant": "corrected",
        "drive": "servo",
        **solver_info(stats, rtol, atol, SERVO_STATE_NAMES, prog.breakpoints),
        "friction_sign": "tanh(s' / drive.friction_velocity) of the table's own speed",
    }
    return {
        "t": t,
        "signals": signals,
        "equilibrium_start": rest_values(model, prog.s_start),
        "equilibrium_end": rest_values(model, prog.s_end),
        "info": info,
    }
