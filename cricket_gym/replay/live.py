"""The live browser view of an environment: ``render_mode="human", viewer="browser"``.

The first ``render()`` starts a viser server on http://127.0.0.1:PORT/ (``PORT`` from
``$CRICKET_GYM_VIEWER_PORT``, default 8080; a busy port: the next free one) and prints its
address; each later ``render()`` (every step, in human mode) sends the new state. The
environment's ``close()`` stops the server, and so does the end of the process.
"""

from __future__ import annotations

import atexit
import os
from pathlib import Path
from typing import Any

import numpy as np

from .record import LEGS, _yaml
from .urdf import UrdfModel, read_urdf
from .viewer import LiveViewer

__all__ = ["LiveView", "viewer_port"]

PORT_VARIABLE = "CRICKET_GYM_VIEWER_PORT"


def viewer_port() -> int:
    """The live view's port: ``$CRICKET_GYM_VIEWER_PORT`` or 8080 (0: any free port)."""
    text = os.environ.get(PORT_VARIABLE, "8080")
    try:
        port = int(text)
    except ValueError:
        raise ValueError(f"{PORT_VARIABLE}: expected a port number 0-65535, got {text!r}") from None
    if not 0 <= port <= 65535:
        raise ValueError(f"{PORT_VARIABLE}: expected a port number 0-65535, got {port}")
    return port


class LiveView:
    """What one environment's live view needs: its URDF and tracks, and the server."""

    def __init__(self, env: Any) -> None:
        from .. import CONFIG_DIR

        kwargs = dict(getattr(env, "_ezpickle_kwargs", {}))
        config_dir = Path(kwargs.get("config_dir") or CONFIG_DIR)
        robot_path = config_dir / "robot" / "cricket.yaml"
        robot = _yaml(robot_path.read_text())
        tracks = robot.get("tracks", {})
        legs = [leg for leg in LEGS if leg in tracks] or list(tracks)
        self.track_links = [str(tracks[leg]["link"]) for leg in legs]
        self.pulley_r = np.array([float(tracks[leg]["pulley_radius_m"]) for leg in legs])
        self.model: UrdfModel = read_urdf(
            robot_path.parent / str(robot.get("urdf", "cricket.urdf"))
        )
        names = list(env.obs_names)
        self._speed_cols = [
            names.index(f"track_speed_{i}") for i in range(len(legs)) if f"track_speed_{i}" in names
        ]
        if len(self._speed_cols) != len(legs):
            self._speed_cols = []
        self.viewer = LiveViewer(type(env).__name__, port=viewer_port())
        atexit.register(self.close)

    @property
    def url(self) -> str | None:
        return self.viewer.url

    def show(self, env: Any) -> None:
        """Send the environment's current state."""
        data = env._core.render_data(0)
        info = getattr(env, "_last_info", None) or {}
        belt = None
        log = info.get("actuator_log")
        if isinstance(log, np.ndarray) and log.ndim == 2 and log.shape[1] >= 4:
            belt = log[-1, -len(self.pulley_r) :] * self.pulley_r
        elif self._speed_cols:
            obs = getattr(env, "_obs", None)
            if obs is not None:
                belt = np.asarray(obs[0])[self._speed_cols]
        self.viewer.show(self.model, self.track_links, data, info, belt)

    def close(self) -> None:
        self.viewer.close()
        atexit.unregister(self.close)
