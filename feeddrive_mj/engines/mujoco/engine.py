"""One scenario in MuJoCo: the compiled model, its data and the thrust/friction/cutting callback.

:class:`ScenarioEngine` is what :mod:`.stepping` steps and :mod:`.statics` holds still; it is
internal to this package (it holds an ``MjModel``/``MjData`` and does not pickle).

The control callback
--------------------
MuJoCo calls ``mjcb_control`` inside every ``mj_forward``, i.e. at every RK4 stage, after the
position and velocity stages (mass matrix factorised, ``qfrc_passive``, ``qfrc_bias`` and the
actuator moment ready) and before the actuation and acceleration stages. The callback

1. evaluates the program's acceleration ``a`` with the CURRENT STEP's piece (set by the stepping
   loop with :meth:`ScenarioEngine.set_piece`, never looked up from the stage time);
2. applies the guideway friction ``-mu N sgn(V) t_B`` (``sgn`` from the step's piece) as the
   generalized force of an equal and opposite pair on table and base at the guideway point
   ``D + s t_B``; that pair's generalized force is exactly ``F`` on ``s`` and ``F h1`` on
   ``phi`` (``F = -mu N sgn``; zero on the base's joints), written into ``qfrc_applied``;
   ``N = -qfrc_passive[h1]`` (the only passive forces on ``h1`` are f1..f4). A test checks
   this against ``mj_applyFT`` on both bodies;
3. applies the constant cutting force at site ``cutting_point`` through ``xfrc_applied`` of the
   table (force at the table's mass centre plus the moment of the offset; MuJoCo turns it into
   generalized forces with ``mj_applyFT``);
4. solves for the thrust: ``qacc`` is affine in ``ctrl``, so two passes of
   ``mj_fwdActuation`` + ``mj_fwdAcceleration`` (ctrl = 0 and 1) give
   ``qacc_s = x + y f_P`` (``x`` = (M^-1 rhs)_s with rhs = qfrc_passive - qfrc_bias +
   qfrc_applied, ``y`` = (M^-1 J_thrust)_s), and ``f_P = (a - x) / y`` makes ``qacc_s = a``.
   (Same numbers as two ``mj_solveM`` calls, at half the Python cost.)

The callback is installed only for one computation, with
:func:`feeddrive_mj.engines.mujoco.callback.control_callback`; it returns at once for any data
but its own. This Python callback is the definition; on the native path
(:mod:`feeddrive_mj.engines.mujoco.native`) the engine installs its compiled transcription
instead, bit-identical.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

from feeddrive_mj.engines.mujoco import native
from feeddrive_mj.engines.mujoco.callback import NativeHook
from feeddrive_mj.engines.mujoco.model import JOINTS, build_model
from feeddrive_mj.engines.mujoco.physics import FeedDrive
from feeddrive_mj.inputs.scenario import Scenario
from feeddrive_mj.motion import AccelerationSeries, MotionProgram

#: The held table: s'' = 0.
_HELD = AccelerationSeries(0.0, (0.0,))

#: Coordinates free while the table is held (all joints but ``s``), MuJoCo joint names. The
#: engine contract's mode coordinates (contract.MODE_COORDINATES) name the last one theta_M;
#: here it is the joint phi = theta_M - theta_B.
FREE_JOINTS = ("h5", "h3", "theta_B", "h1", "phi")


class ScenarioEngine:
    """Model, data and the control callback for one scenario (not picklable).

    Parameters
    ----------
    scenario : Scenario
        Machine, motion program and cutting force.
    diagnostics : bool
        Enable MuJoCo's energy computation (for the energy-balance diagnostics).
    path : {"auto", "native", "python"}, optional
        The callback's (and the stepping loop's) implementation
        (:func:`feeddrive_mj.engines.mujoco.native.resolve`; default: the environment).
    """

    def __init__(
        self, scenario: Scenario, diagnostics: bool = False, path: str | None = None
    ) -> None:
        if scenario.drive is not None:
            raise ValueError(
                f"scenario {scenario.name!r}: a servo drive runs on its own model "
                "(feeddrive_mj.engines.mujoco.servo), not on the ideal drive's"
            )
        self.scenario = scenario
        self.machine = scenario.machine
        self.program: MotionProgram = scenario.program()
        self.pieces = self.program.pieces
        #: "native" or "python": the implementation this engine runs.
        self.path = native.resolve(path)
        self.model = build_model(self.machine, physics_only=True)
        if diagnostics:
            self.model.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_ENERGY)
        self.data = mujoco.MjData(self.model)
        self.fd = FeedDrive(self.model, self.data)
        m = self.model
        self.mu = float(m.numeric("mu").data[0])
        self.q = {n: self.fd.qpos_index(n) for n in JOINTS}
        self.v = {n: self.fd.dof_index(n) for n in JOINTS}
        self.free_q = np.array([self.q[n] for n in FREE_JOINTS])
        self.free_v = np.array([self.v[n] for n in FREE_JOINTS])
        self.i_table = int(m.body("table").id)
        self.i_base = int(m.body("base").id)
        self.i_cut = int(m.site("cutting_point").id)
        self.i_thrust = int(m.actuator("thrust").id)
        # Cutting force, world frame: -f_cx along x, f_cy along paper +y = world -z.
        cut = scenario.cutting
        self.cut_force = np.array([-cut.f_cx, 0.0, -cut.f_cy])
        self.has_cutting = bool(cut.f_cx != 0.0 or cut.f_cy != 0.0)
        self.data.xfrc_applied[self.i_table, :3] = self.cut_force
        # [acceleration series, mu*sgn]: the current step's piece (see set_piece).
        self.state: list[Any] = [_HELD, 0.0]
        self.python_callback = self._make_callback()
        #: The compiled callback and stepping loop (native path), else None.
        self.native: native.NativeController | None = None
        if self.path == "native":
            v, q = self.v, self.q
            self.native = native.NativeController(
                m,
                self.data,
                (v["s"], v["phi"], v["h1"], q["h1"], self.i_thrust, self.i_cut, self.i_table),
                (float(self.cut_force[0]), float(self.cut_force[2])),
                self.has_cutting,
                [p.acceleration_series() for p in self.pieces],
                [self.mu * self.program.sliding_sign(i) for i in range(len(self.pieces))],
            )
        #: What :func:`~feeddrive_mj.engines.mujoco.callback.control_callback` installs.
        self.callback: Callable[[Any, Any], None] | NativeHook = (
            self.native if self.native is not None else self.python_callback
        )
        self.warnings = self.data.warning.number  # a live view of the warning counters

    # ------------------------------------------------------------------ piece selection
    def set_piece(self, index: int) -> None:
        """Drive with piece ``index`` of the program (acceleration and friction sign).

        The callback evaluates the piece's acceleration series
        (:class:`~feeddrive_mj.motion.AccelerationSeries`, the one form every piece kind
        provides) rather than the general ``program.evaluate``, which costs several times more
        per RK4 stage.
        """
        self.state[0] = self.pieces[index].acceleration_series()
        self.state[1] = self.mu * self.program.sliding_sign(index)
        if self.native is not None:
            self.native.set_piece(index)

    def set_hold(self) -> None:
        """Hold the table: s'' = 0 and no friction (sgn 0), as for the static equilibrium."""
        self.state[0] = _HELD
        self.state[1] = 0.0
        if self.native is not None:
            self.native.set_hold()

    def qacc_free(self) -> np.ndarray:
        """``mj_forward`` of the current state; ``qacc`` of :data:`FREE_JOINTS` (a copy)."""
        mujoco.mj_forward(self.model, self.data)
        return self.data.qacc[self.free_v].copy()

    def perturbations(self) -> np.ndarray:
        """Central-difference steps of the free coordinates (FREE_JOINTS order) [length, rad]."""
        L = self.machine.L
        return np.array([1e-6 * L, 1e-6 * L, 1e-6, 1e-6 * L, 1e-6])  # h5 h3 thB h1 phi

    # ------------------------------------------------------------------ the callback
    def _make_callback(self) -> Callable[[Any, Any], None]:
        model, data, st = self.model, self.data, self.state
        qpos, qfrc_passive, qfrc_applied = data.qpos, data.qfrc_passive, data.qfrc_applied
        qacc_smooth, ctrl = data.qacc_smooth, data.ctrl
        site_xpos, xipos = data.site_xpos, data.xipos
        xfrc_table = data.xfrc_applied[self.i_table]
        i_s, i_phi, i_h1v, i_h1q = self.v["s"], self.v["phi"], self.v["h1"], self.q["h1"]
        i_u, i_cut, i_table = self.i_thrust, self.i_cut, self.i_table
        fx, fz = float(self.cut_force[0]), float(self.cut_force[2])
        cutting = self.has_cutting
        fwd_act, fwd_acc = mujoco.mj_fwdActuation, mujoco.mj_fwdAcceleration

        def callback(m: Any, d: Any) -> None:
            if d is not data:
                return
            a = st[0].at(d.time)
            # friction on the table along t_B, F = -mu sgn N with N = -qfrc_passive[h1].
            # Python floats throughout: a diverging state gives inf/nan (caught by the stepping
            # loop) instead of numpy warnings inside MuJoCo's call.
            f_t = st[1] * float(qfrc_passive[i_h1v])
            qfrc_applied[i_s] = f_t
            qfrc_applied[i_phi] = f_t * float(qpos[i_h1q])
            if cutting:  # moment about the table's mass centre of the force at the cut point
                rx = float(site_xpos[i_cut, 0]) - float(xipos[i_table, 0])
                rz = float(site_xpos[i_cut, 2]) - float(xipos[i_table, 2])
                xfrc_table[4] = rz * fx - rx * fz
            ctrl[i_u] = 0.0
            fwd_act(model, data)
            fwd_acc(model, data)
            x = float(qacc_smooth[i_s])
            ctrl[i_u] = 1.0
            fwd_act(model, data)
            fwd_acc(model, data)
            y = float(qacc_smooth[i_s]) - x
            ctrl[i_u] = (a - x) / y if y != 0.0 else math.nan

        return callback
