"""Operator effort, step by step: what the hand did on the master and what the arm touched.

One meter serves the effort study (its totals are the episode's metrics) and the learned-assist
env (its per-step increments are reward terms), so both count effort the same way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from glovebox_env.action_layout import ACTION_CLUTCH, ACTION_MOTION, ACTION_VELOCITY
from glovebox_env.sim.spatial import quat_angle_rad


@dataclass(frozen=True)
class StepEffort:
    """What one env step cost the operator.

    Attributes:
        path_m: handle translation this step, master frame [m].
        rotation_rad: handle rotation this step [rad].
        clutch_presses: clutch presses that began this step (0 or 1).
        clutched: the clutch was held (re-indexing) this step.
        active: the hand moved the handle or pressed the clutch this step.
        work_j: work the hand did against the rendered force this step [J].
        contact: some part of the arm touched the glovebox (walls, panel, glove ports).
        contact_onset: that contact began this step.
    """

    path_m: float
    rotation_rad: float
    clutch_presses: int
    clutched: bool
    active: bool
    work_j: float
    contact: bool
    contact_onset: bool


class EffortMeter:
    """Accumulates :class:`StepEffort` over an episode.

    Args:
        handle_pose: the handle's pose at the episode's start, (7,) (the observation's
            ``master_pose``).
        max_handle_speed_m_s: the master's full-scale hand speed [m/s] (action 1.0).
        dt_s: env step [s].
    """

    def __init__(self, *, handle_pose: NDArray[np.floating], max_handle_speed_m_s: float, dt_s: float) -> None:
        self.max_handle_speed_m_s = max_handle_speed_m_s
        self.dt_s = dt_s
        self._handle_previous = np.array(handle_pose, dtype=float)
        self._clutch_previous = False
        self._in_contact = False
        self.path_m = self.rotation_rad = self.clutched_s = self.active_s = self.work_j = 0.0
        self.clutch_presses = 0
        self.peak_contact_force_n = 0.0
        self.contact_events = 0

    def update(self, action: NDArray[np.floating], observation: dict[str, np.ndarray], info: dict) -> StepEffort:
        """Count one env step: the operator's ``action`` and the step's ``observation`` and ``info``."""
        handle = observation["master_pose"]
        path = float(np.linalg.norm(handle[:3] - self._handle_previous[:3]))
        rotation = quat_angle_rad(handle[3:], self._handle_previous[3:])
        self._handle_previous = np.array(handle, dtype=float)
        clutch = bool(action[ACTION_CLUTCH] > 0.0)
        presses = int(clutch and not self._clutch_previous)
        self._clutch_previous = clutch
        clutched = bool(info["clutch_engaged"])
        active = bool(np.any(action[ACTION_MOTION] != 0.0)) or clutch
        work = 0.0
        if active:
            # Work against the rendered force: hand velocity opposite the force on the handle.
            hand_velocity = np.clip(action[ACTION_VELOCITY], -1.0, 1.0) * self.max_handle_speed_m_s
            work = max(0.0, -float(observation["feedback_wrench"][:3] @ hand_velocity)) * self.dt_s
        contact = int(info["unsafe_contact_count"]) > 0
        onset = contact and not self._in_contact
        self._in_contact = contact
        self.path_m += path
        self.rotation_rad += rotation
        self.clutch_presses += presses
        self.clutched_s += self.dt_s if clutched else 0.0
        self.active_s += self.dt_s if active else 0.0
        self.work_j += work
        self.peak_contact_force_n = max(self.peak_contact_force_n, float(info["max_unsafe_contact_force_n"]))
        self.contact_events += int(onset)
        return StepEffort(
            path_m=path,
            rotation_rad=rotation,
            clutch_presses=presses,
            clutched=clutched,
            active=active,
            work_j=work,
            contact=contact,
            contact_onset=onset,
        )
