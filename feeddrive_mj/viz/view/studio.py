"""``feeddrive view``: a finished run replayed in the browser by MuJoCo Studio's web viewer.

The mujoco wheel brings MuJoCo Studio (``mujoco.studio``) and its browser client
(``mujoco-studio-wasm``: MuJoCo and the Filament renderer compiled to WebAssembly, rendering
with WebGL 2). Its Python side (``launch_web``) serves the client, the compiled model and a
stream of states over one HTTP/WebSocket port; the browser runs ``mj_forward`` on each state
and draws it. Nothing is fetched from the network: the page, the WebAssembly and the model come
from this process.

What it shows: the render model of the video (:func:`~feeddrive_mj.viz.video.scene.
build_render_model`: the machine posed from the MuJoCo run, the travel at true scale and the
deflections times X, and the reference run as a translucent green ghost), posed by this
process at the replay time of :class:`~feeddrive_mj.viz.view.replay.ReplayClock` and streamed
at :data:`FRAME_RATE`. A Dear ImGui window ("Replay", drawn by :class:`ReplayControls` in this
process and shown in the browser) has play/pause, the time slider, the playback speed, the
magnification X and the ghost switch. The camera starts on the machine (:meth:`ReplayControls.
frame`), then is Studio's own (drag and scroll).

It binds 127.0.0.1 only (:func:`check_host` refuses any other address with one line), on the
first free port from 8080 unless ``port`` is given, prints the address and opens a browser
only when asked. Ctrl-C ends it (exit 130, docs/reliability.md).
"""

from __future__ import annotations

import time
import webbrowser
from collections.abc import Callable
from typing import Any

from feeddrive_mj.checks import ScenarioError
from feeddrive_mj.viz.finished import FinishedRun, mujoco_response, reference_response
from feeddrive_mj.viz.video.options import default_speed
from feeddrive_mj.viz.video.scene import (
    GHOST_PREFIX,
    MAX_ROTATION,
    build_render_model,
    magnification,
    max_rotation,
)
from feeddrive_mj.viz.view.replay import (
    MIN_MAGNIFY_FRACTION,
    SPEED_RANGE,
    Poses,
    ReplayClock,
    ReplayState,
)

#: The one address the viewer binds (loopback: only this machine can connect).
HOST = "127.0.0.1"
#: Host names that mean that address.
LOOPBACK_NAMES = ("127.0.0.1", "localhost")
#: States streamed per second [1/s] (Studio's own frame rate).
FRAME_RATE = 60.0
#: The geom group of the ghost, switched by the "ghost" box (mjvOption.geomgroup).
GHOST_GROUP = 3
#: The Replay window's corner and size in the browser [px] (tests click its time slider).
CONTROLS_POS = (10.0, 10.0)
CONTROLS_SIZE = (520.0, 180.0)
#: The camera the replay starts with: looking at the machine's middle from the front (-y),
#: slightly from above; distance in base lengths L (Studio's camera afterwards: drag, scroll).
CAMERA_DISTANCE_L = 1.5
CAMERA_AZIMUTH_DEG = 90.0
CAMERA_ELEVATION_DEG = -20.0
#: How long the viewer may take to listen [s].
STARTUP_TIMEOUT_S = 30.0
#: Offscreen size the render model is compiled for (the browser draws at its own size) [px].
RENDER_SIZE = (1280, 720)


def check_host(host: str) -> str:
    """The address to bind: 127.0.0.1; any other host is refused with one line."""
    if host not in LOOPBACK_NAMES:
        raise ScenarioError(
            f"host: feeddrive view binds {HOST} only (the viewer has no authentication), "
            f"got {host!r}; reach it from elsewhere through an SSH tunnel"
        )
    return HOST


def check_port(port: int) -> int:
    """A TCP port, 0 for the first free one from 8080."""
    if not isinstance(port, int) or isinstance(port, bool) or not 0 <= port <= 65535:
        raise ScenarioError(
            f"port: must be an integer 0 .. 65535 (0: the first free), got {port!r}"
        )
    return port


class ReplayControls:
    """The "Replay" window (a Studio viewer plugin, run on the viewer thread)."""

    def __init__(self, state: ReplayState, t_stop: float, speed0: float, length: float) -> None:
        self.state = state
        self.t_stop = t_stop
        self.speed0 = speed0  # the speed slider spans SPEED_RANGE times this
        self.length = length  # the base length L, which the first camera frames
        self._framed = False

    def frame(self, viewer: Any) -> None:
        """Point the viewer's camera at the machine, once its model is there."""
        import mujoco

        if self._framed or viewer.model is None or viewer.model.nbody < 2:
            return
        cam = viewer.camera
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = [0.5 * self.length, 0.0, 0.0]
        cam.distance = CAMERA_DISTANCE_L * self.length
        cam.azimuth = CAMERA_AZIMUTH_DEG
        cam.elevation = CAMERA_ELEVATION_DEG
        self._framed = True

    def build(self, viewer: Any) -> None:
        """Draw the window and apply what the user changed."""
        from mujoco.studio.dear_imgui import dear_imgui as imgui

        self.frame(viewer)
        st = self.state
        now = time.monotonic()
        imgui.SetNextWindowPos(imgui.Vec2(*CONTROLS_POS), imgui.Cond.Always)
        imgui.SetNextWindowSize(imgui.Vec2(*CONTROLS_SIZE), imgui.Cond.Always)
        imgui.Begin("Replay", None, int(imgui.WindowFlags.NoResize) | int(imgui.WindowFlags.NoMove))
        with st.lock:
            clock = st.clock
            t = clock.time(now)
            imgui.SetNextItemWidth(-90.0)
            changed, t_new = imgui.SliderFloat("time", t, clock.t_start, clock.t_end, "%.3f")
            if changed:
                clock.seek(t_new, now)
            if imgui.Button("Pause" if clock.playing else "Play", imgui.Vec2(70.0, 0.0)):
                (clock.pause if clock.playing else clock.play)(now)
            imgui.SameLine()
            imgui.Text(f"t = {clock.time(now):.3f}   stop T = {self.t_stop:g}")
            imgui.SetNextItemWidth(-90.0)
            lo, hi = (SPEED_RANGE[0] * self.speed0, SPEED_RANGE[1] * self.speed0)
            changed, speed = imgui.SliderFloat(
                "speed", clock.speed, lo, hi, "%.3g /s", imgui.SliderFlags.Logarithmic
            )
            if changed and speed > 0:
                clock.set_speed(speed, now)
            imgui.SetNextItemWidth(-90.0)
            lo, hi = st.magnify_range
            changed, x = imgui.SliderFloat(
                "magnify", st.magnify, lo, hi, "x %.4g", imgui.SliderFlags.Logarithmic
            )
            if changed and x > 0:
                st.magnify = x
            changed, ghost = imgui.Checkbox("reference ghost (green)", st.ghost)
            if changed:
                st.ghost = ghost
            viewer.vis_options.geomgroup[GHOST_GROUP] = 1 if st.ghost else 0
        imgui.End()


def _render_model(run: FinishedRun, ghost: bool) -> tuple[Any, dict, dict | None]:
    """The video's render model, the ghost's geoms put in :data:`GHOST_GROUP`."""
    import mujoco

    rm = build_render_model(run.scenario.machine, RENDER_SIZE, ghost=ghost)
    m = rm.model
    for g in range(m.ngeom):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
        body = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.geom_bodyid[g])) or ""
        if name.startswith(GHOST_PREFIX) or body.startswith(GHOST_PREFIX):
            m.geom_group[g] = GHOST_GROUP
    return m, rm.solid, rm.ghost


def serve(
    run: FinishedRun,
    *,
    host: str = HOST,
    port: int = 0,
    open_browser: bool = False,
    magnify: float | None = None,
    speed: float | None = None,
    on_ready: Callable[[str], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> None:
    """Replay ``run`` in the browser until Ctrl-C (or ``should_stop()``); see the module docs.

    Parameters
    ----------
    run : FinishedRun
        A scenario with a "mujoco" response (and a reference one for the ghost).
    host, port : str, int
        :func:`check_host`, :func:`check_port`.
    open_browser : bool
        Open the address in the default browser.
    magnify, speed : float, optional
        Initial X (default: the video's automatic factor) and playback speed [time units per
        second] (default: the video's).
    on_ready : callable, optional
        Called with the address once the server listens (default: print it).
    should_stop : callable, optional
        Polled every frame; True ends the replay (tests).
    """
    import mujoco
    from mujoco.studio import launch_web, viewer_protocol

    bind = check_host(host)
    check_port(port)
    solid = mujoco_response(run)
    reference = reference_response(run)
    drawn = [solid] + ([reference] if reference is not None else [])
    x0, _ = magnification(drawn, run.scenario.machine, magnify)
    rot = max_rotation(drawn)
    x_max = max(x0, MAX_ROTATION / rot) if rot > 0 else 100.0 * x0
    t0, t1 = float(solid.time[0]), float(solid.time[-1])
    speed0 = speed if speed is not None else default_speed(t1)
    state = ReplayState(
        ReplayClock(t0, t1, speed0), x0, (MIN_MAGNIFY_FRACTION * x0, x_max), reference is not None
    )
    poses = Poses(solid, reference)
    model, solid_adr, ghost_adr = _render_model(run, reference is not None)
    data = mujoco.MjData(model)
    config = viewer_protocol.ViewerConfig(
        title=f"feeddrive view: {run.scenario.name}", http_port=port, private=True
    )
    assert bind == HOST  # Studio's private viewer binds exactly this address
    from feeddrive_mj.viz.view.plugin import ControlsPlugin

    controls = ControlsPlugin(
        ReplayControls(state, run.scenario.motion.T, speed0, run.scenario.machine.L)
    )
    with launch_web.launch(config, plugins=[controls]) as handle:
        if not controls.ready.wait(STARTUP_TIMEOUT_S):
            raise RuntimeError(f"view: the viewer did not start within {STARTUP_TIMEOUT_S:g} s")
        url = f"http://{HOST}:{controls.port}/"
        (on_ready or (lambda u: print(f"feeddrive view: {u} (Ctrl-C to stop)", flush=True)))(url)
        if open_browser:
            webbrowser.open(url, new=2)
        period = 1.0 / FRAME_RATE
        while handle.is_running() and not (should_stop is not None and should_stop()):
            with state.lock:
                t = state.clock.time(time.monotonic())
                x = state.magnify
            _pose(data, solid_adr, poses.solid(t, x))
            if ghost_adr is not None:
                _pose(data, ghost_adr, poses.ghost(t, x))
            data.time = t
            mujoco.mj_kinematics(model, data)
            model, data = handle.sync(model, data)
            time.sleep(period)


def _pose(data: Any, addresses: dict[str, int], values: dict[str, float] | None) -> None:
    if values is None:
        return
    for name, adr in addresses.items():
        data.qpos[adr] = values[name]
