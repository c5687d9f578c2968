"""The master action of ``Glovebox-v0``: its layout, decoding, and the resting action.

One owner for the nine numbers an operator sends each env step; everyone who builds or reads
an action (the env, the simulated and scripted operators, the arbiter, the effort meter,
generation, handover) takes the indices from here.

| index | name | meaning |
|---|---|---|
| 0-2 | handle velocity | master frame, x ``max_handle_speed_m_s`` [m/s] |
| 3-5 | handle angular velocity | master frame, x ``max_handle_rate_rad_s`` [rad/s] |
| 6 | clutch | > 0 pressed (indexing) |
| 7 | gripper | -1 open .. +1 closed |
| 8 | dead-man | >= 0 hand on the handle |

Every entry lies in [-1, 1]; the env clips larger values and refuses NaN or inf.
"""

from __future__ import annotations

import math

import numpy as np

from glovebox_env.errors import InvalidActionError
from glovebox_env.haptics.teleop import OperatorInput
from glovebox_env.validation import action_array

ACTION_SIZE = 9
#: Handle velocity, then angular velocity, then both (slices of the action).
ACTION_VELOCITY = slice(0, 3)
ACTION_RATE = slice(3, 6)
ACTION_MOTION = slice(0, 6)
ACTION_CLUTCH = 6
ACTION_GRIPPER = 7
ACTION_DEADMAN = 8


def gripper_command(closure: float) -> float:
    """The gripper entry for a closure (0 open .. 1 closed)."""
    return 2.0 * closure - 1.0


def resting_action(*, gripper_entry: float = -1.0) -> np.ndarray:
    """The hand resting on the handle: no motion, no clutch, dead-man held; (9,).

    ``gripper_entry`` is the action's gripper entry (-1 open .. +1 closed; from a closure:
    :func:`gripper_command`), where the hand holds the trigger.
    """
    action = np.zeros(ACTION_SIZE)
    action[ACTION_CLUTCH] = -1.0
    action[ACTION_GRIPPER] = gripper_entry
    action[ACTION_DEADMAN] = 1.0
    return action


def decode_action(action: object, *, max_handle_speed_m_s: float, max_handle_rate_rad_s: float) -> OperatorInput:
    """The operator's input in physical units from a (9,) action; NaN or inf is refused by index."""
    values = action_array(action, shape=(ACTION_SIZE,)).tolist()
    # A finite sum has no NaN or inf in it; only a non-finite one needs the closer look.
    if not math.isfinite(sum(values)):
        bad = [index for index, value in enumerate(values) if not math.isfinite(value)]
        if bad:
            raise InvalidActionError(f"action contains NaN or inf at indices {bad}: {values}")
    clipped = [-1.0 if value < -1.0 else 1.0 if value > 1.0 else value for value in values]
    speed = max_handle_speed_m_s
    rate = max_handle_rate_rad_s
    return OperatorInput(
        velocity_m_s=(clipped[0] * speed, clipped[1] * speed, clipped[2] * speed),
        rate_rad_s=(clipped[3] * rate, clipped[4] * rate, clipped[5] * rate),
        clutch_pressed=clipped[ACTION_CLUTCH] > 0.0,
        gripper_closure=0.5 * (clipped[ACTION_GRIPPER] + 1.0),
        deadman_engaged=clipped[ACTION_DEADMAN] >= 0.0,
    )
