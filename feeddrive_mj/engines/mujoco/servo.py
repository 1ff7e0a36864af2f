"""The servo drive in MuJoCo: ``models/servo.xml``, its control callback, rest state and run.

docs/drive.md. The model
(:func:`~feeddrive_mj.engines.mujoco.servo_model.build_servo_model`) has the drive joint
``u`` and three actuators: ``screw_nut`` (the screw-nut spring-damper, a bias-only actuator
between the table's site ``nut`` and the drive's ``drive_nut``: exact, from MuJoCo's own
transmission length and velocity at every stage), ``motor`` (F_m on u; with a force lag
a filter whose activation is F_m) and ``velocity_integral`` (with ``T_i``: an integrator
activation z, no force). MuJoCo's RK4 integrates the activations with the machine at every
stage, so the loops are never a step behind.

The control callback (:meth:`ServoEngine._make_callback`), at every ``mj_forward``:

1. the program's ``r, r', r''`` with the current step's piece (never looked up by time);
2. friction ``-mu N tanh(s' / v_s)`` as the pair on table and base at the guideway point, the
   same generalized forces as the ideal drive's (``qfrc_applied`` of ``s`` and ``phi``);
3. cutting, as the ideal drive's;
4. the loops: ``e_v = K_p (r - y) + k_vff r' - y'``, ``ctrl[velocity_integral] = e_v``,
   ``ctrl[motor] = F_cmd = K_v (e_v + z / T_i) + k_aff (M + m_d) r''``.

The native path serves the ideal drive only: a servo scenario runs this Python callback and
the Python stepping loop (``info["mujoco_path"] = "python"``).
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

from feeddrive_mj.contract import EQUILIBRIUM_KEYS, SERVO_SIGNALS, SIGNALS
from feeddrive_mj.engines.mujoco.callback import control_callback
from feeddrive_mj.engines.mujoco.model import SERVO_JOINTS
from feeddrive_mj.engines.mujoco.servo_model import build_servo_model
from feeddrive_mj.engines.mujoco.stepping import (
    SimulationError,
    program_events,
    run,
    step_info,
)
from feeddrive_mj.linearization import central_jacobian
from feeddrive_mj.motion.base import hold

#: What the servo path says in ``info["mujoco_path"]`` and why.
SERVO_PATH_NOTE = "python (the native path serves the ideal drive only)"


class ServoEngine:
    """Model, data and the servo callback for one scenario with ``[drive]`` (not picklable)."""

    def __init__(self, scenario: Any) -> None:
        self.scenario = scenario
        self.machine = mc = scenario.machine
        self.drive = dr = scenario.drive
        self.program = scenario.program()
        self.pieces = self.program.pieces
        self.path = "python"
        self.native = None
        self.model = m = build_servo_model(mc, dr, physics_only=True)
        self.data = mujoco.MjData(m)
        self.mu = float(m.numeric("mu").data[0])
        self.q = {n: int(m.jnt_qposadr[m.joint(n).id]) for n in SERVO_JOINTS}
        self.v = {n: int(m.jnt_dofadr[m.joint(n).id]) for n in SERVO_JOINTS}
        self.i_screw = int(m.actuator("screw_nut").id)
        self.i_motor = int(m.actuator("motor").id)
        self.i_integral = int(m.actuator("velocity_integral").id) if dr.integral else -1
        self.i_table = int(m.body("table").id)
        self.i_cut = int(m.site("cutting_point").id)
        cut = scenario.cutting
        self.cut_force = np.array([-cut.f_cx, 0.0, -cut.f_cy])
        self.has_cutting = bool(cut.f_cx != 0.0 or cut.f_cy != 0.0)
        self.data.xfrc_applied[self.i_table, :3] = self.cut_force
        self.state: list[Any] = [hold(0.0, self.program.s_start)]
        self.callback = self._make_callback()
        self.warnings = self.data.warning.number
        #: Record columns: qpos, qvel, act, s'', f_P, F_m, N.
        self.record_width = m.nq + m.nv + m.na + 4

    def set_piece(self, index: int) -> None:
        """Drive the loops with piece ``index`` of the program."""
        self.state[0] = self.pieces[index]

    def set_hold(self, r: float) -> None:
        """Hold the reference at ``r`` [length] (r' = r'' = 0)."""
        self.state[0] = hold(0.0, float(r))

    # ------------------------------------------------------------------ the callback
    def _make_callback(self) -> Any:
        model, data, st, dr = self.model, self.data, self.state, self.drive
        qpos, qvel, act, ctrl = data.qpos, data.qvel, data.act, data.ctrl
        qfrc_passive, qfrc_applied = data.qfrc_passive, data.qfrc_applied
        site_xpos, xipos = data.site_xpos, data.xipos
        xfrc_table = data.xfrc_applied[self.i_table]
        i_sv, i_phi, i_h1v, i_h1q = self.v["s"], self.v["phi"], self.v["h1"], self.q["h1"]
        fb_q, fb_v = (self.q["s"], self.v["s"]) if dr.feedback == "table" else (
            self.q["u"], self.v["u"])  # fmt: skip
        i_motor, i_int = self.i_motor, self.i_integral
        a_int = int(model.actuator_actadr[i_int]) if dr.integral else -1
        inv_ti = 0.0 if dr.T_i is None else 1.0 / dr.T_i
        ff = dr.k_aff * (self.machine.M + dr.m_d)
        mu, v_s = self.mu, dr.friction_velocity
        K_p, K_v, k_vff = dr.K_p, dr.K_v, dr.k_vff
        i_cut, i_table = self.i_cut, self.i_table
        fx, fz = float(self.cut_force[0]), float(self.cut_force[2])
        cutting, tanh = self.has_cutting, math.tanh

        def callback(m: Any, d: Any) -> None:
            if d is not data:
                return
            r, rd, rdd = st[0].at(d.time)
            # friction -mu N tanh(s'/v_s) along t_B, N = -qfrc_passive[h1]; Python floats
            f_t = mu * tanh(float(qvel[i_sv]) / v_s) * float(qfrc_passive[i_h1v])
            qfrc_applied[i_sv] = f_t
            qfrc_applied[i_phi] = f_t * float(qpos[i_h1q])
            if cutting:
                rx = float(site_xpos[i_cut, 0]) - float(xipos[i_table, 0])
                rz = float(site_xpos[i_cut, 2]) - float(xipos[i_table, 2])
                xfrc_table[4] = rz * fx - rx * fz
            e_v = K_p * (r - float(qpos[fb_q])) + k_vff * rd - float(qvel[fb_v])
            z = float(act[a_int]) if a_int >= 0 else 0.0
            ctrl[i_motor] = K_v * (e_v + z * inv_ti) + ff * rdd
            if i_int >= 0:
                ctrl[i_int] = e_v

        return callback

    # ------------------------------------------------------------------ recording
    def recorder(self, rec: np.ndarray, diag: Any = None) -> Any:
        """``record(k, t)``: row ``k`` of ``rec`` from the forwarded state; fails on divergence."""
        d, m = self.data, self.model
        nq, nv, na = m.nq, m.nv, m.na
        i_sv, i_h1, i_screw, i_motor = self.v["s"], self.v["h1"], self.i_screw, self.i_motor
        warnings, isfinite = self.warnings, np.isfinite

        def record(k: int, t: float) -> None:
            row = rec[k]
            row[:nq] = d.qpos
            row[nq : nq + nv] = d.qvel
            row[nq + nv : nq + nv + na] = d.act
            j = nq + nv + na
            row[j] = d.qacc[i_sv]
            row[j + 1] = d.actuator_force[i_screw]
            row[j + 2] = d.actuator_force[i_motor]
            row[j + 3] = -d.qfrc_passive[i_h1]
            if not isfinite(row).all() or warnings.any():
                names = [mujoco.mjtWarning(i).name for i, n in enumerate(warnings) if n]
                why = f"MuJoCo warning {', '.join(names)}" if names else "non-finite state"
                raise SimulationError(
                    f"scenario {self.scenario.name!r}: MuJoCo run diverged at t = {t:.6g} ({why})"
                )

        return record

    # ------------------------------------------------------------------ rest
    def rest(self, r: float, max_iter: int = 12) -> float:
        """Put the data at the closed loop's rest on the reference ``r``; the residual.

        Newton on ``qacc = 0`` and ``act_dot = 0`` (the integral's e_v, the lag's
        ``(F_cmd - F_m) / tau_c``) in every qpos and activation, velocities zero, the
        reference held at ``r``, with a central-difference Jacobian, iterated until the scaled
        step stops falling. The callback must be installed.
        """
        m, d = self.model, self.data
        self.set_hold(r)
        d.qpos[:] = 0.0
        d.qpos[self.q["s"]] = d.qpos[self.q["u"]] = r
        d.qvel[:] = 0.0
        d.act[:] = 0.0
        d.time = 0.0
        L, dr = self.machine.L, self.drive
        steps = np.full(m.nq + m.na, 1e-6 * L)
        steps[self.q["theta_B"]] = steps[self.q["phi"]] = 1e-6
        for i in range(m.nu):
            adr = int(m.actuator_actadr[i])
            if adr >= 0:  # z (integral): a force change k_a 1e-6 L; F_m: the same force
                steps[m.nq + adr] = (
                    1e-6 * L * dr.k_a * (dr.T_i / dr.K_v if i == self.i_integral else 1.0)
                )
        nq = m.nq

        def residual(x: np.ndarray) -> np.ndarray:
            d.qpos[:] = x[:nq]
            d.act[:] = x[nq:]
            mujoco.mj_forward(m, d)
            return np.concatenate([d.qacc, d.act_dot])

        x = np.concatenate([d.qpos, d.act])
        res = residual(x)
        for _ in range(max_iter):
            dx = np.linalg.solve(central_jacobian(residual, x.copy(), steps), -res)
            x = x + dx
            res = residual(x)
            if float(np.max(np.abs(dx) / steps)) < 1e-9:
                break
        return float(np.max(np.abs(res[:nq])))

    def rest_values(self) -> dict[str, float]:
        """The contract's equilibrium keys at the current (rest, forwarded) state."""
        d, q = self.data, self.q
        out = {k: float(d.qpos[q[k]]) for k in ("h1", "h3", "h5", "theta_B")}
        out["theta_M"] = out["theta_B"] + float(d.qpos[q["phi"]])
        out["f_P"] = float(d.actuator_force[self.i_screw])
        out["N"] = -float(d.qfrc_passive[self.v["h1"]])
        return {k: out[k] for k in EQUILIBRIUM_KEYS}


def _signals(engine: ServoEngine, rec: np.ndarray, times: np.ndarray) -> dict[str, np.ndarray]:
    m, q, v = engine.model, engine.q, engine.v
    nq, nv, na = m.nq, m.nv, m.na
    j = nq + nv + na

    def col(i: int) -> np.ndarray:
        return np.ascontiguousarray(rec[:, i])

    s_ref = engine.program.evaluate(times)[0]
    out = {
        "s": col(q["s"]),
        "v": col(nq + v["s"]),
        "a": col(j),
        "h1": col(q["h1"]),
        "h3": col(q["h3"]),
        "h5": col(q["h5"]),
        "theta_M": rec[:, q["theta_B"]] + rec[:, q["phi"]],
        "theta_B": col(q["theta_B"]),
        "f_P": col(j + 1),
        "N": col(j + 3),
        "h1_dot": col(nq + v["h1"]),
        "h3_dot": col(nq + v["h3"]),
        "h5_dot": col(nq + v["h5"]),
        "theta_M_dot": rec[:, nq + v["theta_B"]] + rec[:, nq + v["phi"]],
        "theta_B_dot": col(nq + v["theta_B"]),
        "s_ref": np.ascontiguousarray(s_ref, dtype=float),
        "u": col(q["u"]),
        "F_m": col(j + 2),
        "e": np.ascontiguousarray(s_ref - rec[:, q["s"]]),
    }
    return {k: out[k] for k in (*SIGNALS, *SERVO_SIGNALS)}


def simulate_servo(scenario: Any) -> dict[str, Any]:
    """Run a scenario with ``[drive]`` in MuJoCo (the engine contract; docs/drive.md).

    Starts at the closed loop's rest on ``r = s_start``; RK4 with the scenario's steps,
    stepping onto the program's breakpoints, as the ideal drive's run.
    """
    times = scenario.times()
    substeps = scenario.substeps()
    engine = ServoEngine(scenario)
    with control_callback(engine.callback):
        res_end = engine.rest(scenario.motion.s_end)
        eq_end = engine.rest_values()
        res_start = engine.rest(scenario.motion.s_start)
        eq_start = engine.rest_values()
        engine.set_piece(engine.program.piece_index(float(times[0])))
        events = program_events(engine.program, times, substeps)
        rec, _, n_steps, n_split = run(engine, times, substeps, events)  # type: ignore[arg-type]
    return {
        "t": times,
        "signals": _signals(engine, rec, times),
        "equilibrium_start": eq_start,
        "equilibrium_end": eq_end,
        "info": {
            "engine": "mujoco",
            "mujoco_version": mujoco.__version__,
            "mujoco_path": SERVO_PATH_NOTE,
            "drive": "servo",
            "model": "models/servo.xml, physics only (no geoms, drawing tendons, sensors)",
            **step_info(scenario, n_steps, n_split),
            "equilibrium_residual_start": res_start,
            "equilibrium_residual_end": res_end,
        },
    }
