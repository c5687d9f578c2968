"""Helper functions the glovebox tests share (fixtures live in conftest.py).

Imported as ``from helpers import ...``: pytest puts ``tests/`` on the import path.
"""

from __future__ import annotations

import functools
import os
import subprocess
import sys
import threading
import time
from typing import Any

import numpy as np

from glovebox_env.action_layout import (
    ACTION_CLUTCH,
    ACTION_DEADMAN,
    ACTION_GRIPPER,
    ACTION_RATE,
    ACTION_SIZE,
    ACTION_VELOCITY,
    gripper_command,
)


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
    """A Glovebox-v0 action, (9,), from physical units (defaults of MasterParams for the scaling).

    ``velocity_m_s`` [m/s] and ``rate_rad_s`` [rad/s] are the master handle's; ``gripper`` is the
    closure in [0, 1].
    """
    action = np.zeros(ACTION_SIZE)
    action[ACTION_VELOCITY] = np.asarray(velocity_m_s) / max_speed_m_s
    action[ACTION_RATE] = np.asarray(rate_rad_s) / max_rate_rad_s
    action[ACTION_CLUTCH] = 1.0 if clutch else -1.0
    action[ACTION_GRIPPER] = gripper_command(gripper)
    action[ACTION_DEADMAN] = 1.0 if deadman else -1.0
    return action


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


def sleep_or_die(seconds: float) -> float:
    """A job for the runner's tests: sleeps ``seconds`` and returns them; a negative value kills its process."""
    if seconds < 0.0:
        os._exit(3)
    time.sleep(seconds)
    return seconds


def exit_if_negative(value: float) -> float:
    """A job for the runner's tests: ``value``; a negative one calls ``sys.exit`` with it instead."""
    if value < 0.0:
        sys.exit(int(value))
    return value


def _refuse_to_load() -> None:
    raise RuntimeError("refused to load")


class _RefusesToLoad:
    """Pickles, but raises when unpickled (a class the driver cannot rebuild)."""

    def __reduce__(self) -> tuple[Any, tuple[()]]:
        return _refuse_to_load, ()


def result_that_will_not_travel(value: float) -> object:
    """A job for the runner's tests: ``value`` itself; -1 gives a result that pickles but will not
    unpickle, -2 one that will not pickle at all (a lock)."""
    if value == -1.0:
        return _RefusesToLoad()
    if value == -2.0:
        return threading.Lock()
    return value


def die_when_marked(job: tuple[str, str]) -> str:
    """A job for the runner's tests: ("die", path) waits (up to a minute) for ``path`` to exist,
    then kills its process; ("mark", path) writes ``path`` and returns "rerun" if it was there
    already, else sleeps half a minute (for the other job to kill its worker) and returns "first"."""
    kind, path = job
    if kind == "mark":
        if os.path.exists(path):
            return "rerun"
        with open(path, "w") as marker:
            marker.write("started")
        time.sleep(30.0)
        return "first"
    deadline = time.monotonic() + 60.0
    while not os.path.exists(path) and time.monotonic() < deadline:
        time.sleep(0.01)
    os._exit(3)
