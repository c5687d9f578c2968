"""The keyboard as a deflection device: key presses in the MuJoCo viewer nudge the hand.

The viewer's ``key_callback(keycode)`` reports presses only (GLFW key codes; a held key gives
no repeats and no release), so a press deflects one motion entry for :data:`NUDGE_S` of the
person's own time, like tapping a joystick; tapping again keeps the hand going. The clutch, the
gripper and the dead-man are toggles, since a release is never seen:

| key | meaning |
|---|---|
| W / S | hand forward / back (+y / -y, into / out of the box) |
| A / D | hand left / right (-x / +x) |
| R / F | hand up / down (+z / -z) |
| Q / E | turn the handle about z (yaw left / right: +wz / -wz) |
| space | toggle the clutch (re-index: the arm stays, the handle moves freely) |
| G | toggle the gripper (open / closed) |
| X | toggle the dead-man switch (hand on / off the handle) |

Two keys are left to the teleop session, and :meth:`KeyboardDevice.on_key` ignores them:
:data:`ASSIST_TOGGLE_KEY` (F8, assist on / off) and :data:`RESET_KEY` (F10, reset the task).
The viewer binds F1-F7 (panels, frame and label cycling), Backspace (its own reset of the
physics, which bypasses the env), Tab, Esc, the brackets, the arrows and the digits 0-5 (geom
groups; Shift: site groups), and most letters toggle one of its rendering flags (W wireframe,
S shadow, ...: the movement keys do that too, harmlessly); F8 and F10 are bound by neither the
viewer nor the common desktops, and sit apart so that a reset is not hit by mistake (on a
laptop they may need the Fn key).

The viewer calls :meth:`KeyboardDevice.on_key` from its own thread: a lock keeps a press and
a poll from interleaving. Time comes from an injectable ``clock`` (wall time by default), not
from the env's clock: a nudge lasts a fixed span of the person's time however fast the
simulation runs.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import numpy as np

from glovebox_env.devices.protocol import MasterSample
from glovebox_env.errors import ConfigurationError

#: How long one key press deflects its motion entry [s].
NUDGE_S = 0.15
#: The deflection of a nudged entry, as a fraction of the master's top speed or rate.
NUDGE_DEFLECTION = 0.6

# GLFW key codes: printable keys are their upper-case ASCII code.
KEY_SPACE = 32
KEY_F8 = 297
KEY_F10 = 299

#: The session's "assist on / off" key (F8); the device ignores it.
ASSIST_TOGGLE_KEY = KEY_F8
#: The session's "reset the task" key (F10); the device ignores it.
RESET_KEY = KEY_F10
SESSION_KEYS = frozenset({ASSIST_TOGGLE_KEY, RESET_KEY})

#: Key code -> (motion entry, sign): entries 0-2 handle velocity, 3-5 angular velocity.
KEY_MOTION: dict[int, tuple[int, float]] = {
    ord("W"): (1, +1.0),
    ord("S"): (1, -1.0),
    ord("A"): (0, -1.0),
    ord("D"): (0, +1.0),
    ord("R"): (2, +1.0),
    ord("F"): (2, -1.0),
    ord("Q"): (5, +1.0),
    ord("E"): (5, -1.0),
}
KEY_CLUTCH = KEY_SPACE
KEY_GRIPPER = ord("G")
KEY_DEADMAN = ord("X")

#: The device's keys as (key, meaning) pairs, for the docs and the viewer overlay.
KEY_HELP: tuple[tuple[str, str], ...] = (
    ("W / S", "hand forward / back (+y / -y, into / out of the box)"),
    ("A / D", "hand left / right (-x / +x)"),
    ("R / F", "hand up / down (+z / -z)"),
    ("Q / E", "turn the handle about z (yaw left / right)"),
    ("space", "toggle the clutch (re-index: the arm stays, the handle moves freely)"),
    ("G", "toggle the gripper (open / closed)"),
    ("X", "toggle the dead-man switch (hand on / off the handle)"),
)
#: The session's keys as (key, meaning) pairs.
SESSION_KEY_HELP: tuple[tuple[str, str], ...] = (
    ("F8", "assist on / off"),
    ("F10", "reset the task"),
)


class KeyboardDevice:
    """Turns viewer key presses into master samples (see the module docstring for the keys).

    Args:
        clock: the time source [s], monotonic; ``time.monotonic`` unless a test injects one.
        nudge_s: how long a press deflects its entry [s].
        deflection: the deflection of a nudged entry, fraction of top speed or rate, (0, 1].

    It starts at rest: clutch released, gripper open, hand on the handle (dead-man closed).
    """

    name = "keyboard"

    def __init__(
        self,
        *,
        clock: Callable[[], float] = time.monotonic,
        nudge_s: float = NUDGE_S,
        deflection: float = NUDGE_DEFLECTION,
    ) -> None:
        if not nudge_s > 0.0:
            raise ConfigurationError(f"a keyboard nudge must last a positive time, got {nudge_s!r} s")
        if not 0.0 < deflection <= 1.0:
            raise ConfigurationError(f"a keyboard deflection lies in (0, 1], got {deflection!r}")
        self.clock = clock
        self.nudge_s = float(nudge_s)
        self.deflection = float(deflection)
        self._lock = threading.Lock()
        self._motion = np.zeros(6)
        # When each entry's nudge wears off, on the clock [s]; -inf: never pressed.
        self._nudge_until = np.full(6, -np.inf)
        self.clutch = False
        self.gripper_closed = False
        self.deadman = True

    def on_key(self, keycode: int) -> None:
        """A key press from the viewer's ``key_callback`` (a GLFW key code); unknown keys are ignored."""
        if keycode in SESSION_KEYS:
            return  # the session's own keys
        with self._lock:
            if keycode in KEY_MOTION:
                entry, sign = KEY_MOTION[keycode]
                self._motion[entry] = sign * self.deflection
                self._nudge_until[entry] = self.clock() + self.nudge_s
            elif keycode == KEY_CLUTCH:
                self.clutch = not self.clutch
            elif keycode == KEY_GRIPPER:
                self.gripper_closed = not self.gripper_closed
            elif keycode == KEY_DEADMAN:
                self.deadman = not self.deadman

    def poll(self, time_s: float) -> MasterSample:
        """The keys' state now; ``time_s`` (the env's clock) is unused: nudges run on ``clock``."""
        with self._lock:
            # A nudge lasts through its end time: a poll at exactly press + nudge_s still moves.
            self._motion[self.clock() > self._nudge_until] = 0.0
            return MasterSample(
                motion=self._motion.copy(),
                clutch=self.clutch,
                gripper_closure=1.0 if self.gripper_closed else 0.0,
                deadman=self.deadman,
            )

    def feedback(self, wrench_master: np.ndarray) -> None:
        """A keyboard has no force output."""

    def close(self) -> None:
        """Nothing to release: the viewer owns the window and its callback."""
