"""A gamepad as a deflection device, through pygame's joystick API (SDL 2).

The default :class:`GamepadLayout` is an Xbox-style pad with the numbering SDL gives it through
pygame 2 (the "Xbox 360 Controller" of pygame's joystick docs; other pads, or other drivers,
number differently: give the layout their numbers). Sticks read -1 .. +1, up and left negative:

| control | SDL number | motion entry | sign |
|---|---|---|---|
| left stick right / left | axis 0 | 0, vx | + right |
| left stick up / down | axis 1 | 1, vy | + up (into the box) |
| right stick up / down | axis 4 | 2, vz | + up |
| right stick right / left | axis 3 | 5, wz | + left (yaw left, counter-clockwise from above) |
| left bumper (LB), held | button 4 | clutch | |
| right bumper (RB), held | button 5 | dead-man | hand on the handle |
| A, each press | button 0 | gripper | toggles open / closed |

Roll and pitch (entries 3 and 4) have no control by default, as on the keyboard; the triggers
(axes 2 and 5, which rest at -1) are left free. Each stick axis goes through a dead band
(:attr:`GamepadLayout.dead_band`, 0.2 of full deflection by default: a worn stick rests up to
about that far off centre; XInput recommends 0.24), rescaled to rise from zero at the band's
edge, then times a gain and clipped to [-1, 1].

The dead-man is the right bumper, held (like the enable button of ROS's ``teleop_twist_joy``):
a pad put down on the desk or dropped can land on a stick, and a held switch keeps that from
moving the arm. ``deadman_button=None`` makes it always engaged instead (the sticks spring back
to centre, where the dead band gives zero motion). The gripper button is a momentary switch,
so it toggles on each press; a pad unplugged mid-session opens the dead-man for good.

The mapping (:class:`GamepadLayout`, pure, from a :class:`GamepadState`) is apart from the I/O
(:class:`GamepadDevice` wraps a joystick-like object and an event pump), so the tests feed it
fake axes and buttons. :meth:`GamepadDevice.open` starts only pygame's joystick subsystem and a
headless video driver (SDL's ``dummy``: pygame's event pump needs a video subsystem, the pad
itself no display), and lets the pad be read while another program's window (the MuJoCo viewer)
has the focus.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from glovebox_env.devices.protocol import DeviceUnavailableError, MasterSample
from glovebox_env.devices.spacemouse import PressToggle, button, dead_band
from glovebox_env.errors import ConfigurationError

MISSING_EXTRA = "the gamepad needs the teleop extra: pip install 'glovebox[teleop]' (pygame)"
NOT_FOUND = "no gamepad found: plug one in (pygame sees no joystick)"

#: (SDL axis, sign) for each motion entry (vx, vy, vz, wx, wy, wz) of an Xbox-style pad; None: no control.
XBOX_MOTION_AXES: tuple[tuple[int, float] | None, ...] = (
    (0, +1.0),  # left stick x, right positive
    (1, -1.0),  # left stick y reads up negative: up is into the box
    (4, -1.0),  # right stick y: up is up
    None,
    None,
    (3, -1.0),  # right stick x: pushing right turns right, clockwise from above
)


@dataclass(frozen=True)
class GamepadState:
    """One reading of a pad: its axes (each -1 .. 1) and buttons (held or not), by SDL number."""

    axes: tuple[float, ...]
    buttons: tuple[bool, ...]


@dataclass(frozen=True)
class GamepadLayout:
    """From a pad's axes and buttons to a master sample (pure; the gripper toggle lives in the device).

    Attributes:
        motion_axes: (SDL axis, sign +1 or -1) for each of the six motion entries, or None.
        clutch_button: the button held for the clutch.
        gripper_button: the button whose presses toggle the gripper.
        deadman_button: the button held for the dead-man; None: always engaged.
        dead_band: the deflection cut out around each axis's centre, fraction of full, [0, 1).
        gain: motion per deflection (> 0).
    """

    motion_axes: tuple[tuple[int, float] | None, ...] = XBOX_MOTION_AXES
    clutch_button: int = 4
    gripper_button: int = 0
    deadman_button: int | None = 5
    dead_band: float = 0.2
    gain: float = 1.0

    def __post_init__(self) -> None:
        if len(self.motion_axes) != 6:
            raise ConfigurationError(f"a gamepad layout names six motion axes (or None), got {len(self.motion_axes)}")
        for entry in self.motion_axes:
            if entry is not None and (len(entry) != 2 or entry[0] < 0 or entry[1] not in (-1.0, 1.0)):
                raise ConfigurationError(f"a gamepad motion axis is (SDL axis >= 0, sign +1 or -1), got {entry!r}")
        if not 0.0 <= self.dead_band < 1.0:
            raise ConfigurationError(f"a gamepad dead band lies in [0, 1), got {self.dead_band!r}")
        if not (math.isfinite(self.gain) and self.gain > 0.0):
            raise ConfigurationError(f"a gamepad gain must be positive and finite, got {self.gain!r}")

    def motion(self, state: GamepadState) -> np.ndarray:
        """The motion (6,) in [-1, 1], master frame; an axis the pad lacks reads 0."""
        raw = np.zeros(6)
        for entry, mapped in enumerate(self.motion_axes):
            if mapped is not None and mapped[0] < len(state.axes):
                raw[entry] = mapped[1] * float(state.axes[mapped[0]])
        return np.clip(self.gain * dead_band(raw, self.dead_band), -1.0, 1.0)

    def sample(self, state: GamepadState, *, gripper_closed: bool) -> MasterSample:
        """The sample for one reading, with the gripper toggle's current value."""
        deadman = True if self.deadman_button is None else button(state.buttons, self.deadman_button)
        return MasterSample(
            motion=self.motion(state),
            clutch=button(state.buttons, self.clutch_button),
            gripper_closure=1.0 if gripper_closed else 0.0,
            deadman=deadman,
        )


class JoystickHandle(Protocol):
    """What the device reads of a ``pygame.joystick.JoystickType`` (a fake may stand in)."""

    def get_numaxes(self) -> int: ...

    def get_axis(self, axis_number: int, /) -> float: ...

    def get_numbuttons(self) -> int: ...

    def get_button(self, button: int, /) -> bool: ...

    def quit(self) -> None: ...


def read_state(joystick: JoystickHandle) -> GamepadState:
    """The joystick's axes and buttons as the last event pump left them."""
    return GamepadState(
        axes=tuple(float(joystick.get_axis(axis)) for axis in range(joystick.get_numaxes())),
        buttons=tuple(bool(joystick.get_button(index)) for index in range(joystick.get_numbuttons())),
    )


class GamepadDevice:
    """A gamepad behind the input protocol.

    Args:
        joystick: the open pad (:meth:`open` makes one), or a fake.
        layout: the pad's numbering, dead band and gain (:class:`GamepadLayout`).
        pump: called once per poll before the pad is read: takes in the pending events and
            says whether the pad is still plugged in (a fake: always True).
    """

    name = "gamepad"

    def __init__(
        self,
        joystick: JoystickHandle,
        *,
        layout: GamepadLayout | None = None,
        pump: Callable[[], bool] = lambda: True,
    ) -> None:
        self.joystick = joystick
        self.layout = layout if layout is not None else GamepadLayout()
        self.pump = pump
        self.gripper = PressToggle()
        self.connected = True

    @classmethod
    def open(cls, *, index: int = 0, layout: GamepadLayout | None = None) -> GamepadDevice:
        """Joystick ``index`` (0: the first); :class:`DeviceUnavailableError` (one line) when there is none."""
        # pygame greets on import unless told not to.
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        try:
            import pygame
        except ImportError:
            raise DeviceUnavailableError(MISSING_EXTRA) from None
        try:
            with _sdl_environment():
                if not pygame.display.get_init():
                    pygame.display.init()
                pygame.joystick.init()
            count = pygame.joystick.get_count()
            if index >= count:
                raise DeviceUnavailableError(
                    NOT_FOUND if count == 0 else f"no gamepad number {index}: pygame sees {count} joystick(s)"
                )
            joystick = pygame.joystick.Joystick(index)
        except pygame.error as error:
            raise DeviceUnavailableError(f"the gamepad could not be opened: {error}") from None
        instance_id = joystick.get_instance_id()
        joystick_events = (
            pygame.JOYAXISMOTION,
            pygame.JOYBALLMOTION,
            pygame.JOYHATMOTION,
            pygame.JOYBUTTONDOWN,
            pygame.JOYBUTTONUP,
            pygame.JOYDEVICEADDED,
            pygame.JOYDEVICEREMOVED,
        )

        def pump() -> bool:
            # Taking the joystick events pumps SDL (which updates the pad's state) and keeps
            # the queue from filling; only a removal of this pad matters here.
            events = pygame.event.get(joystick_events)
            return not any(
                event.type == pygame.JOYDEVICEREMOVED and event.instance_id == instance_id for event in events
            )

        return cls(joystick, layout=layout, pump=pump)

    def poll(self, time_s: float) -> MasterSample:
        """The pad's state now (``time_s``, the env's clock, is unused: the pad is read as it is)."""
        if self.connected and not self.pump():
            self.connected = False  # unplugged: hold the arm still from now on
        if not self.connected:
            return MasterSample.resting(gripper_closure=1.0 if self.gripper.on else 0.0, deadman=False)
        state = read_state(self.joystick)
        gripper_closed = self.gripper.update(button(state.buttons, self.layout.gripper_button))
        return self.layout.sample(state, gripper_closed=gripper_closed)

    def feedback(self, wrench_master: np.ndarray) -> None:
        """A gamepad's rumble is no force feedback: ignored."""

    def close(self) -> None:
        """Close the joystick."""
        self.joystick.quit()


@contextmanager
def _sdl_environment() -> Iterator[None]:
    """SDL's settings while its subsystems start, put back after (SDL reads them at start)."""
    settings = {
        # No window is needed: the event pump only wants a video subsystem.
        "SDL_VIDEODRIVER": "dummy",
        # The focused window is the viewer's (GLFW, unknown to SDL): read the pad regardless.
        "SDL_JOYSTICK_ALLOW_BACKGROUND_EVENTS": "1",
    }
    previous = {name: os.environ.get(name) for name in settings}
    for name, value in settings.items():
        os.environ.setdefault(name, value)
    try:
        yield
    finally:
        for name, before in previous.items():
            if before is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = before
