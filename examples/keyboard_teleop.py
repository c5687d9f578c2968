"""Drive the Glovebox-v0 master from the keyboard in the MuJoCo viewer.

Needs a display. Each key press nudges the hand on the master handle for a short moment (the
viewer reports presses, not releases), like tapping a joystick:

    W / S    hand forward / back (+y / -y, into / out of the box)
    A / D    hand left / right (-x / +x)
    R / F    hand up / down (+z / -z)
    Q / E    turn the handle about z (yaw left / right)
    space    toggle the clutch (hold to re-index: the arm stays, the handle moves freely)
    G        toggle the gripper (open / closed)
    X        toggle the dead-man switch (hand on / off the handle)

Usage: python examples/keyboard_teleop.py [--seconds 120]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import mujoco.viewer
import numpy as np

import glovebox_env  # noqa: F401  (registers Glovebox-v0)
from glovebox_env.action_layout import ACTION_CLUTCH, ACTION_DEADMAN, ACTION_GRIPPER, ACTION_MOTION, resting_action

NUDGE_S = 0.15
KEY_MOTION = {
    ord("W"): (1, +1.0),
    ord("S"): (1, -1.0),
    ord("A"): (0, -1.0),
    ord("D"): (0, +1.0),
    ord("R"): (2, +1.0),
    ord("F"): (2, -1.0),
    ord("Q"): (5, +1.0),
    ord("E"): (5, -1.0),
}


class KeyboardOperator:
    """Turns viewer key presses into Glovebox-v0 actions."""

    def __init__(self) -> None:
        self.action = resting_action()  # clutch released, gripper open, hand on the handle
        self._nudge_until = np.zeros(6)

    def on_key(self, keycode: int) -> None:
        now = time.monotonic()
        if keycode in KEY_MOTION:
            axis, sign = KEY_MOTION[keycode]
            self.action[axis] = 0.6 * sign
            self._nudge_until[axis] = now + NUDGE_S
        elif keycode == ord(" "):
            self.action[ACTION_CLUTCH] *= -1.0
        elif keycode == ord("G"):
            self.action[ACTION_GRIPPER] *= -1.0
        elif keycode == ord("X"):
            self.action[ACTION_DEADMAN] *= -1.0

    def current(self) -> np.ndarray:
        expired = time.monotonic() > self._nudge_until
        self.action[ACTION_MOTION][expired] = 0.0
        return self.action.astype(np.float32)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=120.0, help="session length [s] (default 120)")
    args = parser.parse_args()

    env = gym.make("Glovebox-v0", max_episode_steps=-1)  # no time limit while exploring
    env.reset(seed=0)
    core = env.unwrapped
    operator = KeyboardOperator()
    with mujoco.viewer.launch_passive(core.physics.model, core.physics.data, key_callback=operator.on_key) as viewer:
        start = time.monotonic()
        while viewer.is_running() and time.monotonic() - start < args.seconds:
            tick = time.monotonic()
            _, _, _, _, info = env.step(operator.current())
            if info["unsafe_contact_count"]:
                print("contact with the glovebox:", info["unsafe_contacts"][0])
            viewer.sync()
            time.sleep(max(0.0, core.dt - (time.monotonic() - tick)))
    env.close()


if __name__ == "__main__":
    main()
