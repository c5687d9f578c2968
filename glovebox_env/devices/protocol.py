"""The input protocol every device speaks: one :class:`MasterSample` per env step.

A device is what a person holds: a keyboard, a 3Dconnexion SpaceMouse, a gamepad, or a lab's
own haptic master behind the UDP bridge. Each env step the teleop loop polls it for a sample:
the handle's motion (as a velocity, the deflection devices, or as a pose, a haptic master),
the clutch, the gripper trigger and the dead-man. :func:`sample_action` turns the sample into
the env's master action (:mod:`glovebox_env.action_layout`); the loop hands the rendered
feedback wrench back to the device after the step (:meth:`InputDevice.feedback`), where a
device with force output renders it.

A device that needs an optional package or a device node raises :class:`DeviceUnavailableError`
with one line naming what to install or plug in.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from glovebox_env.action_layout import (
    ACTION_CLUTCH,
    ACTION_DEADMAN,
    ACTION_GRIPPER,
    ACTION_RATE,
    ACTION_VELOCITY,
    gripper_command,
    resting_action,
)
from glovebox_env.errors import ConfigurationError, GloveboxError
from glovebox_env.sim.spatial import quat_error_world


class DeviceUnavailableError(GloveboxError, OSError):
    """A device's optional package is not installed, or the device is not connected.

    The message is one line that names what to install or plug in.
    """


@dataclass(frozen=True, eq=False)
class MasterSample:
    """What a device reports for one env step.

    Exactly one of ``motion`` and ``pose_master`` is set.

    Attributes:
        motion: handle velocity and angular velocity as fractions of the master's top speed and
            rate, master frame, (6,) in [-1, 1]: a deflection device (keyboard, SpaceMouse,
            gamepad).
        pose_master: the handle pose in the master workspace (centre = origin), position [m]
            and unit quaternion (w, x, y, z), (7,): a haptic master over the UDP bridge.
        clutch: the indexing button is held.
        gripper_closure: the gripper trigger, 0 open .. 1 closed.
        deadman: the hand is on the handle (dead-man switch closed).
    """

    clutch: bool = False
    gripper_closure: float = 0.0
    deadman: bool = True
    motion: np.ndarray | None = None
    pose_master: np.ndarray | None = field(default=None)

    def __post_init__(self) -> None:
        if (self.motion is None) == (self.pose_master is None):
            raise ConfigurationError("a MasterSample carries either a motion (6,) or a pose_master (7,), not both")
        for name, size in (("motion", 6), ("pose_master", 7)):
            value = getattr(self, name)
            if value is None:
                continue
            array = np.asarray(value, dtype=float)
            if array.shape != (size,) or not np.all(np.isfinite(array)):
                raise ConfigurationError(f"MasterSample.{name} must be ({size},) and finite, got {value!r}")
            if name == "pose_master":
                norm = float(np.linalg.norm(array[3:]))
                if not 0.5 < norm < 1.5:
                    raise ConfigurationError(
                        f"MasterSample.pose_master's quaternion is not a unit one (norm {norm:.3g})"
                    )
                array[3:] /= norm
            object.__setattr__(self, name, array)
        closure = float(self.gripper_closure)
        if not 0.0 <= closure <= 1.0:
            raise ConfigurationError(f"MasterSample.gripper_closure must lie in [0, 1], got {self.gripper_closure!r}")
        object.__setattr__(self, "gripper_closure", closure)

    def __eq__(self, other: object) -> bool:
        """The same buttons and the same motion or pose, value for value."""
        if not isinstance(other, MasterSample):
            return NotImplemented
        return (
            (self.clutch, self.gripper_closure, self.deadman) == (other.clutch, other.gripper_closure, other.deadman)
            and _same(self.motion, other.motion)
            and _same(self.pose_master, other.pose_master)
        )

    __hash__ = None  # type: ignore[assignment]  # it holds arrays

    @classmethod
    def resting(cls, *, gripper_closure: float = 0.0, deadman: bool = True) -> MasterSample:
        """The hand still on the handle: no motion, no clutch."""
        return cls(motion=np.zeros(6), gripper_closure=gripper_closure, deadman=deadman)


def _same(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    return (a is None and b is None) or (a is not None and b is not None and np.array_equal(a, b))


class InputDevice(Protocol):
    """A person's input device, polled once per env step."""

    #: The device's name, as ``glovebox teleop --device`` spells it.
    name: str

    def poll(self, time_s: float) -> MasterSample:
        """The device's state for the env step starting at ``time_s`` (the env's clock) [s]."""

    def feedback(self, wrench_master: np.ndarray) -> None:
        """The wrench rendered on the handle after the step, master frame [N, N m], (6,).

        A device without force output ignores it.
        """

    def close(self) -> None:
        """Release the device (its file, socket or thread)."""


def sample_action(
    sample: MasterSample,
    *,
    master_pose: np.ndarray,
    max_handle_speed_m_s: float,
    max_handle_rate_rad_s: float,
    dt_s: float,
) -> np.ndarray:
    """The env's master action (9,) for one sample.

    A pose is followed: the velocity that brings the simulated handle (``master_pose``, the
    observation's (7,)) onto the device's pose within one step of ``dt_s`` [s], as a fraction of
    the top speed and rate (clipped to [-1, 1]: a pose further than one step at top speed is
    reached over several).
    """
    action = resting_action(gripper_entry=gripper_command(sample.gripper_closure))
    if sample.motion is not None:
        action[:6] = np.clip(sample.motion, -1.0, 1.0)
    else:
        assert sample.pose_master is not None
        current = np.asarray(master_pose, dtype=float)
        velocity_m_s = (sample.pose_master[:3] - current[:3]) / dt_s
        rate_rad_s = np.asarray(quat_error_world(sample.pose_master[3:], current[3:])) / dt_s
        action[ACTION_VELOCITY] = np.clip(velocity_m_s / max_handle_speed_m_s, -1.0, 1.0)
        action[ACTION_RATE] = np.clip(rate_rad_s / max_handle_rate_rad_s, -1.0, 1.0)
    action[ACTION_CLUTCH] = 1.0 if sample.clutch else -1.0
    action[ACTION_DEADMAN] = 1.0 if sample.deadman else -1.0
    return action


def motion_sample(action: np.ndarray) -> MasterSample:
    """The deflection-device sample that gives ``action`` (9,) back through :func:`sample_action`."""
    values = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
    return MasterSample(
        motion=values[:6].copy(),
        clutch=bool(values[ACTION_CLUTCH] > 0.0),
        gripper_closure=float(0.5 * (values[ACTION_GRIPPER] + 1.0)),
        deadman=bool(values[ACTION_DEADMAN] >= 0.0),
    )
