"""Offscreen frames (``rgb_array``) and the interactive MuJoCo viewer (``human``)."""

from __future__ import annotations

import os
import sys
from typing import Any

import mujoco
import numpy as np

from glovebox_env.errors import GloveboxError

CAMERAS: tuple[str, ...] = ("front_camera", "top_camera", "wrist_camera")


class SceneRenderer:
    """Offscreen renderer and viewer for one model.

    Both are created on first use, so headless envs that never render need no GL backend.
    """

    def __init__(self, *, model: mujoco.MjModel, data: mujoco.MjData, camera: str, width: int, height: int) -> None:
        if camera not in CAMERAS:
            raise ValueError(f"unknown camera {camera!r}; valid cameras: {list(CAMERAS)}")
        if not (0 < width <= model.vis.global_.offwidth and 0 < height <= model.vis.global_.offheight):
            raise ValueError(
                f"frame size {width}x{height} must be positive and at most "
                f"{model.vis.global_.offwidth}x{model.vis.global_.offheight}"
            )
        self.model = model
        self.data = data
        self.camera = camera
        self.width = width
        self.height = height
        self._renderer: mujoco.Renderer | None = None
        self._viewer: Any = None

    def render_rgb(self, camera: str | None = None) -> np.ndarray:
        """An RGB frame (height, width, 3) uint8 from ``camera`` (default: the env's)."""
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, height=self.height, width=self.width)
        self._renderer.update_scene(self.data, camera=camera or self.camera)
        return self._renderer.render()

    def sync_viewer(self) -> None:
        """Open the passive MuJoCo viewer on first call, then show the current state."""
        if self._viewer is None:
            if sys.platform.startswith("linux") and not (
                os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
            ):
                # Without a display MuJoCo's viewer would end the process; say so instead.
                raise GloveboxError(
                    'render_mode="human" needs a display (DISPLAY or WAYLAND_DISPLAY is unset); '
                    'use render_mode="rgb_array" headless'
                )
            import mujoco.viewer

            self._viewer = mujoco.viewer.launch_passive(self.model, self.data)
        self._viewer.sync()

    def close(self) -> None:
        """Release the GL context and close the viewer."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
