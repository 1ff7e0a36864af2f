"""The servo drive's two studies of docs/drive.md, on the corrected reference.

1. ``idealisation``: how much the paper's ideal drive errs. Each of the paper's six programs
   run with the drive of servo-v0.01 and with the ideal drive: the following error, the
   settling time, and the change of the residual vibration (the after-stop peaks of h1, h3, h5
   and the deflections' NRMSE against the ideal run).
2. ``limits``: the servo run approaches the ideal drive's as the drive stiffens. With
   ``lam`` = 1, 2, 4, 8: k_a times lam^2, K_p, K_v and c_a times lam, T_i and v_s over
   lam (the loop's poles and the axial mode move out by lam, their damping ratios stay), full
   feedforward; the following error and the deflections' NRMSE against the ideal run, with
   the power law they fall by; for the motor feedback and for the table feedback.

Usage: ``python scripts/servo_study.py [idealisation|limits-motor|limits-table]`` (all by
default); prints
Markdown tables. Runs the reference only (compiled right-hand side).
"""

from __future__ import annotations

import sys

import feeddrive_reference as fr
import numpy as np

from feeddrive_mj.analysis.metrics import nrmse, peaks
from feeddrive_mj.analysis.servo import servo_metrics
from feeddrive_mj.inputs.presets import PAPER_PRESETS, preset
from feeddrive_mj.inputs.scenario import scenario_from_dict
from feeddrive_mj.results import Response
from feeddrive_mj.runs.acceptance import deflection_nrmse

DEFLECTIONS = ("h1", "h3", "h5")


def _response(sc) -> Response:
    return Response.from_engine("reference:corrected", fr.simulate(sc), sc.units)


def _with_drive(name: str, drive: dict):
    d = preset(name).to_dict()
    d["drive"] = drive
    return scenario_from_dict(d)


def idealisation() -> None:
    drive = preset("servo-v0.01").drive.to_dict()
    print(
        "| program | max e in motion / D | e at stop / D | settling (1e-3 D) | "
        "after-stop peak h1, h3, h5: servo / ideal | deflection NRMSE vs ideal |"
    )
    print("|---|---|---|---|---|---|")
    for name in PAPER_PRESETS:
        ideal = preset(name)
        servo = _with_drive(name, drive)
        ri, rs = _response(ideal), _response(servo)
        m = servo_metrics(rs, servo)
        travel = abs(servo.motion.s_end - servo.motion.s_start)
        pi, ps = peaks(ri, ideal), peaks(rs, servo)
        ratio = ", ".join(
            f"{ps[k]['after_stop']['peak'] / pi[k]['after_stop']['peak']:.3g}" for k in DEFLECTIONS
        )
        ts = m["settling"]["time"]
        print(
            f"| {name} | {m['following_error']['motion_peak'] / travel:.3g} | "
            f"{m['following_error']['at_stop'] / travel:.3g} | "
            f"{'not settled' if ts is None else f'{ts:.3g}'} | {ratio} | "
            f"{deflection_nrmse(rs, ri, ideal.machine.L):.3g} |",
            flush=True,
        )


def limits(feedback: str) -> None:
    base = preset("servo-v0.01").drive.to_dict()
    if feedback == "table":  # the stable table-feedback drive of tests/test_servo.py
        base.update(feedback="table", K_v=0.5, c_a=0.2)
    ideal = preset("cycloidal-v0.04").replace(simulation={"t_end": 30.0})
    ri = _response(ideal)
    travel = abs(ideal.motion.s_end - ideal.motion.s_start)
    rows = []
    print(f"\nfeedback = {feedback}\n")
    print("| lam | max e / D | deflection NRMSE vs ideal | per signal |")
    print("|---|---|---|---|")
    for lam in (1.0, 2.0, 4.0, 8.0):
        drive = {
            **base,
            "k_a": base["k_a"] * lam**2,
            "c_a": base["c_a"] * lam,
            "K_v": base["K_v"] * lam,
            "K_p": base["K_p"] * lam,
            "T_i": base["T_i"] / lam,
            "friction_velocity": base["friction_velocity"] / lam,
            "k_aff": 1.0,
        }
        d = ideal.to_dict()
        d["drive"] = drive
        d["simulation"]["output_step"] = ideal.output_step()  # one grid for the comparison
        sc = scenario_from_dict(d)
        rs = _response(sc)
        e = float(np.max(np.abs(rs["e"]))) / travel
        q = deflection_nrmse(rs, ri, ideal.machine.L)
        rows.append((lam, e, q))
        each = ", ".join(f"{k} {nrmse(rs[k], ri[k]):.2g}" for k in (*DEFLECTIONS, "theta_M"))
        print(f"| {lam:g} | {e:.3g} | {q:.3g} | {each} |", flush=True)
    lam, e, q = (np.array(c) for c in zip(*rows, strict=True))
    pe = np.polyfit(np.log(lam), np.log(e), 1)[0]
    pq = np.polyfit(np.log(lam), np.log(q), 1)[0]
    print(f"\nfitted: max e ~ lam^{pe:.2f}, deflection NRMSE ~ lam^{pq:.2f}")


if __name__ == "__main__":
    which = sys.argv[1:] or ["idealisation", "limits-motor", "limits-table"]
    for what in which:
        if what.startswith("limits-"):
            limits(what.split("-", 1)[1])
        else:
            idealisation()
