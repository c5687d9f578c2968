"""Shared fixtures and helpers for the glovebox tests."""

from __future__ import annotations

import functools
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import glovebox_env  # noqa: F401  (registers Glovebox-v0)


def operator_action(
    *,
    velocity_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0),
    rate_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0),
    clutch: bool = False,
    gripper: float = 0.0,
    deadman: bool = True,
    max_speed_m_s: float = 0.5,
    max_rate_rad_s: float = 1.5,
) -> np.ndarray:
    """A Glovebox-v0 action from physical units (defaults of MasterParams for the scaling)."""
    action = np.zeros(9)
    action[0:3] = np.asarray(velocity_m_s) / max_speed_m_s
    action[3:6] = np.asarray(rate_rad_s) / max_rate_rad_s
    action[6] = 1.0 if clutch else -1.0
    action[7] = 2.0 * gripper - 1.0
    action[8] = 1.0 if deadman else -1.0
    return action


@pytest.fixture
def env():
    environment = gym.make("Glovebox-v0")
    yield environment
    environment.close()


_GL_PROBE = (
    "import mujoco\n"
    "model = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=\"1\"/></worldbody></mujoco>')\n"
    "renderer = mujoco.Renderer(model, 16, 16)\n"
    "renderer.close()\n"
)


@functools.cache
def gl_unavailable_reason() -> str | None:
    """None when MuJoCo can render offscreen here, else why not.

    Probed in a child process: without a usable backend MuJoCo may abort the whole process.
    """
    probe = subprocess.run([sys.executable, "-c", _GL_PROBE], capture_output=True, text=True, timeout=120)
    if probe.returncode == 0:
        return None
    detail = (probe.stderr.strip().splitlines() or ["no output"])[-1]
    return f"no OpenGL backend for offscreen rendering ({detail}); install libosmesa6 and set MUJOCO_GL=osmesa"


@pytest.fixture(scope="session")
def small_data2(tmp_path_factory):
    """A small generated data 2 (one operator, tasks 1-6 in succession, 4 trials) and its recordings."""
    from glovebox_env.datasets.generation import generate
    from intent.recordings import load_recordings

    folder = tmp_path_factory.mktemp("data2")
    generate(preset="data2", out=folder, trials=4, seed=11, workers=2, progress=False)
    return folder, load_recordings(folder, successful_only=True)
