"""The Studio viewer plugin of ``feeddrive view``: the "Replay" window on every frame.

Studio reads a handler's message type from its annotation at class creation, so this module
keeps real annotations (no ``from __future__ import annotations``) and imports Studio at its
top; only :func:`feeddrive_mj.viz.view.studio.serve` imports it.
"""

import threading

from mujoco.studio import messages, plugin, viewer_protocol


class ControlsPlugin(plugin.ViewerPlugin):
    """Draws ``controls`` (a :class:`~feeddrive_mj.viz.view.studio.ReplayControls`) each frame.

    ``ready`` is set, and ``port`` known, once the viewer listens.
    """

    def __init__(self, controls) -> None:  # noqa: ANN001 - ReplayControls (import circle)
        self.controls = controls
        self.ready = threading.Event()
        self.port = 0

    @messages.handler
    def _on_init(self, event: viewer_protocol.ViewerInitEvent) -> None:
        self.port = int(event.viewer.port)
        self.ready.set()

    @messages.handler
    def _on_gui(self, event: messages.BuildGuiEvent) -> None:
        del event
        self.controls.build(self.viewer)
