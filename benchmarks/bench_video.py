"""Benchmark: 10 s of 1280x720 video at 30 fps (300 frames), rendered and encoded.

Budget (docs/benchmarks.md): at most 60 s on a 2-core CPU machine (Mesa llvmpipe through EGL).
The figure is also reported as a ratio to rendering the same 300 frames *bare* (no ghost, no
panel, no encoding; the 3D views then fill the whole 1280x720 frame) in the same run, so it can
be compared across machines. A second bare row renders only the 3D area of the full frame
(1280x518), which is what the full frame actually draws with OpenGL. A timing script, not a test:
it prints a table and asserts nothing.

    .venv/bin/python benchmarks/bench_video.py [--preset NAME] [--out FILE.mp4]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from feeddrive_mj.runs.runner import run
from feeddrive_mj.viz.video.backend import select_backend
from feeddrive_mj.viz.video.encode import VideoWriter
from feeddrive_mj.viz.video.render import PANEL_FRACTION, VideoRenderer

SIZE = (1280, 720)
FPS = 30
FRAMES = 300  # 10 s of video
BUDGET_S = 60.0


def _render(
    result, *, ghost: bool, panel: bool, out: Path | None, size: tuple[int, int] = SIZE
) -> tuple[float, float]:
    """Wall time of setting up and of rendering (and encoding, if ``out``) FRAMES frames [s].

    ``result`` is the finished run (the engines ran before the clock starts).
    """
    t0 = time.perf_counter()
    speed = float(result.mujoco.time[-1]) / (FRAMES / FPS)  # the run fills the 300 frames
    with VideoRenderer(result, size, fps=FPS, speed=speed, ghost=ghost, panel=panel) as vr:
        setup = time.perf_counter() - t0
        n = min(FRAMES, vr.n_frames)
        buf = np.empty((size[1], size[0], 3), np.uint8)
        t1 = time.perf_counter()
        if out is None:
            for k in range(n):
                vr.frame(k, buf)
        else:
            with VideoWriter(out, SIZE, FPS) as w:
                for k in range(n):
                    w.write(vr.frame(k, buf))
        return setup, time.perf_counter() - t1


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="cycloidal-v0.04")
    ap.add_argument("--out", type=Path, default=None, help="keep the video here")
    args = ap.parse_args(argv)

    backend = select_backend()
    t0 = time.perf_counter()
    result = run(args.preset)
    t_run = time.perf_counter() - t0

    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp) / "bench.mp4"
        rows = []
        s_bare, r_bare = _render(result, ghost=False, panel=False, out=None)
        rows.append(("bare render 1280x720 (no ghost/panel)", s_bare, r_bare))
        view_h = SIZE[1] - 2 * round(SIZE[1] * PANEL_FRACTION / 2)
        s_b2, r_b2 = _render(result, ghost=False, panel=False, out=None, size=(SIZE[0], view_h))
        rows.append((f"bare render {SIZE[0]}x{view_h} (3D area only)", s_b2, r_b2))
        s_full, r_full = _render(result, ghost=True, panel=True, out=None)
        rows.append(("full frames, not encoded", s_full, r_full))
        s_enc, r_enc = _render(result, ghost=True, panel=True, out=out)
        rows.append(("full frames + H.264 encoding", s_enc, r_enc))
        size_mb = out.stat().st_size / 1e6

    print(
        f"backend {backend}, preset {args.preset} (run both engines: {t_run:.1f} s), "
        f"{FRAMES} frames {SIZE[0]}x{SIZE[1]} @ {FPS} fps, video {size_mb:.1f} MB"
    )
    print(f"{'case':<40} {'setup [s]':>10} {'frames [s]':>11} {'ms/frame':>9} {'ratio':>7}")
    for name, setup, frames in rows:
        print(
            f"{name:<40} {setup:>10.2f} {frames:>11.2f} {1000 * frames / FRAMES:>9.1f} "
            f"{frames / r_bare:>7.2f}"
        )
    total = s_enc + r_enc
    verdict = "within" if total <= BUDGET_S else "OVER"
    print(
        f"rendered and encoded in {total:.1f} s (setup included): {verdict} the "
        f"{BUDGET_S:.0f} s budget; {total / r_bare:.2f} x the bare render"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
