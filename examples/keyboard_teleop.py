"""Drive the Glovebox-v0 master from the keyboard in the MuJoCo viewer: free motion, no task.

Needs a display. Each key press nudges the hand on the master handle for a short moment (the
viewer reports presses, not releases), like tapping a joystick; the keys are those of
:class:`glovebox_env.devices.keyboard.KeyboardDevice`:

    W / S    hand forward / back (+y / -y, into / out of the box)
    A / D    hand left / right (-x / +x)
    R / F    hand up / down (+z / -z)
    Q / E    turn the handle about z (yaw left / right)
    space    toggle the clutch (re-index: the arm stays, the handle moves freely)
    G        toggle the gripper (open / closed)
    X        toggle the dead-man switch (hand on / off the handle)

The full session (a task, the assist, recording, a SpaceMouse or gamepad) is ``glovebox teleop``.

Usage: python examples/keyboard_teleop.py [--seconds 120]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import mujoco.viewer

import glovebox_env  # noqa: F401  (registers Glovebox-v0)
from glovebox_env.devices.keyboard import KeyboardDevice
from glovebox_env.devices.protocol import sample_action


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=120.0, help="session length [s] (default 120)")
    args = parser.parse_args()

    env = gym.make("Glovebox-v0", max_episode_steps=-1)  # no time limit while exploring
    observation, _ = env.reset(seed=0)
    core = env.unwrapped
    keyboard = KeyboardDevice()
    with mujoco.viewer.launch_passive(core.physics.model, core.physics.data, key_callback=keyboard.on_key) as viewer:
        start = time.monotonic()
        steps = 0
        while viewer.is_running() and time.monotonic() - start < args.seconds:
            tick = time.monotonic()
            action = sample_action(
                keyboard.poll(steps * core.dt),
                master_pose=observation["master_pose"],
                max_handle_speed_m_s=core.master_params.max_handle_speed_m_s,
                max_handle_rate_rad_s=core.master_params.max_handle_rate_rad_s,
                dt_s=core.dt,
            )
            steps += 1
            observation, _, _, _, info = env.step(action.astype("float32"))
            if info["unsafe_contact_count"]:
                print("contact with the glovebox:", info["unsafe_contacts"][0])
            viewer.sync()
            time.sleep(max(0.0, core.dt - (time.monotonic() - tick)))
    keyboard.close()
    env.close()


if __name__ == "__main__":
    main()
