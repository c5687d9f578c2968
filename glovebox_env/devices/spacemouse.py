"""The 3Dconnexion SpaceMouse as a deflection device, through ``pyspacemouse``.

The puck's six axes are read in pyspacemouse's ``HID_Z_UP`` convention, which is the master
frame as the keyboard has it: a right-handed frame with x to the right, y away from the person
(into the box) and z up, and each rotation positive counter-clockwise about its axis seen from
its positive end. The mapping is one to one:

| puck | motion entry | sign |
|---|---|---|
| slide right / left | 0, vx | + right |
| push forward / pull back | 1, vy | + forward (into the box) |
| lift / press down | 2, vz | + up |
| tilt the front up / down (about x) | 3, wx | + front up |
| tilt to the right / left (about y) | 4, wy | + right side down |
| twist left / right (about z) | 5, wz | + twist left (counter-clockwise from above) |

Each axis (pyspacemouse scales it to about [-1, 1]; it is clipped there) goes through a dead
band (:attr:`SpaceMouseMapping.dead_band`, 0.1 of full deflection by default: the resting
puck's noise and the small crosstalk of a hand resting on it give no motion), rescaled so that
the motion rises from zero at the band's edge to one at full deflection, then times a gain
(translation and rotation separately, 1 by default) and clipped to [-1, 1].

Buttons: the left one (index 0) is the clutch, held; the right one (index 1) toggles the
gripper on each press, since a SpaceMouse button is a momentary switch. The dead-man is always
engaged: the puck has no such switch, and its spring brings it back to centre when the hand
lets go, where the dead band makes the motion exactly zero, so the arm holds still. A read that
fails (the puck unplugged) opens the dead-man for good: the arm holds still, the overlay shows
the dead-man released, and :attr:`SpaceMouseDevice.connected` turns false.

The mapping (:class:`SpaceMouseMapping`, pure) is apart from the I/O (:class:`SpaceMouseDevice`
wraps any object with ``read()`` and ``close()``), so the tests feed it fake states;
:meth:`SpaceMouseDevice.open` opens a real puck and raises :class:`DeviceUnavailableError` with
one line when the teleop extra, the hidapi library or the device itself is missing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from glovebox_env.devices.protocol import DeviceUnavailableError, MasterSample
from glovebox_env.errors import ConfigurationError

#: The pyspacemouse state's axes, in motion-entry order (vx, vy, vz, wx, wy, wz).
AXES = ("x", "y", "z", "roll", "pitch", "yaw")
#: The most HID reports one poll reads: the puck queues one every few ms per channel.
MAX_READS_PER_POLL = 64

MISSING_EXTRA = "the SpaceMouse needs the teleop extra: pip install 'glovebox[teleop]' (pyspacemouse, hidapi)"
OLD_PYSPACEMOUSE = "the SpaceMouse needs pyspacemouse 2.1 or later: pip install -U 'glovebox[teleop]'"
MISSING_HIDAPI = "the SpaceMouse needs the hidapi library: install libhidapi-hidraw0 (Debian, Ubuntu) or hidapi (macOS)"
NOT_FOUND = "no SpaceMouse found: plug one in (on Linux, a udev rule must let you read /dev/hidraw*)"


class SpaceMouseState(Protocol):
    """What the mapping reads of a pyspacemouse ``SpaceMouseState`` (a fake may stand in)."""

    x: float
    y: float
    z: float
    roll: float
    pitch: float
    yaw: float
    buttons: Sequence[int]


class SpaceMouseHandle(Protocol):
    """An open puck: pyspacemouse's ``SpaceMouseDevice``, or a fake."""

    def read(self) -> SpaceMouseState: ...

    def close(self) -> None: ...


@dataclass
class PressToggle:
    """A toggle worked by a momentary button: it flips on each press edge (up -> down).

    The first reading only learns the button's state, so a button already held when the device
    opens does not flip it.
    """

    on: bool = False
    _was_down: bool | None = field(default=None, repr=False)

    def update(self, down: bool) -> bool:
        """The toggle after a reading of the button (held or not)."""
        if down and self._was_down is False:
            self.on = not self.on
        self._was_down = down
        return self.on


def dead_band(values: np.ndarray, band: float) -> np.ndarray:
    """Deflections (any shape, clipped to [-1, 1]) with ``band`` cut out: 0 inside, rising to 1 at full."""
    clipped = np.clip(np.asarray(values, dtype=float), -1.0, 1.0)
    return np.sign(clipped) * np.clip((np.abs(clipped) - band) / (1.0 - band), 0.0, 1.0)


def button(buttons: Sequence[int], index: int) -> bool:
    """Whether button ``index`` is held; a button the device lacks is never held."""
    return 0 <= index < len(buttons) and bool(buttons[index])


@dataclass(frozen=True)
class SpaceMouseMapping:
    """From a puck state to a master sample (pure; the gripper toggle lives in the device).

    Attributes:
        dead_band: the deflection cut out around the centre, fraction of full, [0, 1).
        translation_gain: motion per deflection of the three sliding axes (> 0).
        rotation_gain: motion per deflection of the three turning axes (> 0).
        clutch_button: the button held for the clutch (the left one).
        gripper_button: the button that toggles the gripper (the right one).
    """

    dead_band: float = 0.1
    translation_gain: float = 1.0
    rotation_gain: float = 1.0
    clutch_button: int = 0
    gripper_button: int = 1

    def __post_init__(self) -> None:
        if not 0.0 <= self.dead_band < 1.0:
            raise ConfigurationError(f"a SpaceMouse dead band lies in [0, 1), got {self.dead_band!r}")
        for name in ("translation_gain", "rotation_gain"):
            gain = getattr(self, name)
            if not (math.isfinite(gain) and gain > 0.0):
                raise ConfigurationError(f"SpaceMouseMapping.{name} must be positive and finite, got {gain!r}")

    def motion(self, state: SpaceMouseState) -> np.ndarray:
        """The motion (6,) in [-1, 1], master frame, for the puck's deflection."""
        raw = np.array([float(getattr(state, axis)) for axis in AXES])
        gains = np.repeat([self.translation_gain, self.rotation_gain], 3)
        return np.clip(gains * dead_band(raw, self.dead_band), -1.0, 1.0)

    def sample(self, state: SpaceMouseState, *, gripper_closed: bool) -> MasterSample:
        """The sample for one puck state, with the gripper toggle's current value."""
        return MasterSample(
            motion=self.motion(state),
            clutch=button(state.buttons, self.clutch_button),
            gripper_closure=1.0 if gripper_closed else 0.0,
            deadman=True,
        )


class SpaceMouseDevice:
    """A SpaceMouse behind the input protocol.

    Args:
        mouse: the open puck (:meth:`open` makes one), or a fake with ``read()`` and ``close()``.
        mapping: axes, dead band, gains and buttons (:class:`SpaceMouseMapping`).
    """

    name = "spacemouse"

    def __init__(self, mouse: SpaceMouseHandle, *, mapping: SpaceMouseMapping | None = None) -> None:
        self.mouse = mouse
        self.mapping = mapping if mapping is not None else SpaceMouseMapping()
        self.gripper = PressToggle()
        self.connected = True

    @classmethod
    def open(cls, *, mapping: SpaceMouseMapping | None = None) -> SpaceMouseDevice:
        """The first SpaceMouse connected; :class:`DeviceUnavailableError` (one line) when there is none."""
        try:
            import pyspacemouse  # type: ignore[import-untyped]
        except (ImportError, OSError):  # OSError: easyhid could not load a library at import
            raise DeviceUnavailableError(MISSING_EXTRA) from None
        convention = getattr(pyspacemouse, "AxisConvention", None)
        if convention is None:
            raise DeviceUnavailableError(OLD_PYSPACEMOUSE)
        try:
            mouse = pyspacemouse.open(axis_convention=convention.HID_Z_UP)
        except Exception as error:  # whatever the HID layer raises, the person gets one line
            # pyspacemouse says "HID API is probably not installed" when libhidapi is missing.
            raise DeviceUnavailableError(MISSING_HIDAPI if "HID API" in str(error) else NOT_FOUND) from None
        if not mouse:  # pyspacemouse 1.x returned None or False for no device
            raise DeviceUnavailableError(NOT_FOUND)
        return cls(mouse, mapping=mapping)

    def _read_latest(self) -> SpaceMouseState:
        """The newest state: reads until the reports queued since the last poll are all in."""
        state = self.mouse.read()
        for _ in range(MAX_READS_PER_POLL - 1):
            # pyspacemouse updates one state object in place and stamps it when a report lands.
            stamp = getattr(state, "t", None)
            if stamp is None:
                break
            state = self.mouse.read()
            if getattr(state, "t", None) == stamp:
                break
        return state

    def poll(self, time_s: float) -> MasterSample:
        """The puck's state now (``time_s``, the env's clock, is unused: the puck is read as it is)."""
        if self.connected:
            try:
                state = self._read_latest()
            except Exception:  # unplugged mid-session: hold the arm still from now on
                self.connected = False
            else:
                gripper_closed = self.gripper.update(button(state.buttons, self.mapping.gripper_button))
                return self.mapping.sample(state, gripper_closed=gripper_closed)
        return MasterSample.resting(gripper_closure=1.0 if self.gripper.on else 0.0, deadman=False)

    def feedback(self, wrench_master: np.ndarray) -> None:
        """A SpaceMouse has no force output."""

    def close(self) -> None:
        """Close the HID device."""
        self.mouse.close()
