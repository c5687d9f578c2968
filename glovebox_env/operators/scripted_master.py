"""A scripted master motion: drives ``Glovebox-v0`` through TCP waypoints by the handle alone.

It reads only what an operator at the window sees (the TCP pose) and what the hand feels on
the handle (the handle pose), and it re-indexes like a person: when the handle nears the edge
of its translational workspace or its rotation range, it presses the clutch, brings the hand
back towards the centre, and lets go. It never touches the arm directly.
"""

from __future__ import annotations

import math

import numpy as np

from glovebox_env.action_layout import (
    ACTION_CLUTCH,
    ACTION_RATE,
    ACTION_VELOCITY,
    gripper_command,
    resting_action,
)
from glovebox_env.haptics.master_params import MasterParams
from glovebox_env.operators.reindexing import heading_out, recentred
from glovebox_env.sim.spatial import FloatArray, clamp_norm, quat_error_world, rotvec_from_quat
from glovebox_env.tasks.plans import Waypoint


class ScriptedMaster:
    """Waypoint follower through the master, with human-style clutch re-indexing.

    Args:
        waypoints: the TCP goals in order.
        master_params: the device (for its workspace, rotation range and action scaling).
        dt_s: env step [s].
        gain_per_s: proportional gain from TCP error to handle velocity [1/s].
        reindex_fraction: handle offset, as a fraction of the workspace half-extent (or of the
            rotation range), at which the clutch is pressed.
        recentre_fraction: the clutch is released once the hand is back within this fraction.
        rotation_tolerance_rad: arrival tolerance on orientation [rad].
    """

    def __init__(
        self,
        *,
        waypoints: list[Waypoint],
        master_params: MasterParams,
        dt_s: float,
        gain_per_s: float = 3.0,
        reindex_fraction: float = 0.85,
        recentre_fraction: float = 0.15,
        rotation_tolerance_rad: float = 0.05,
    ) -> None:
        if not waypoints:
            raise ValueError("at least one waypoint is needed")
        self.waypoints = waypoints
        self.params = master_params
        self.dt_s = dt_s
        self.gain_per_s = gain_per_s
        self.reindex_fraction = reindex_fraction
        self.recentre_fraction = recentre_fraction
        self.rotation_tolerance_rad = rotation_tolerance_rad
        self.index = 0
        self._dwell_left_s = math.nan
        self._clutching = False

    @property
    def done(self) -> bool:
        """All waypoints reached and held."""
        return self.index >= len(self.waypoints)

    def act(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        """The action for this env step (see ``GloveboxEnv`` for its layout)."""
        if self.done:
            return resting_action(gripper_entry=gripper_command(self.waypoints[-1].gripper_closure))
        waypoint = self.waypoints[self.index]
        action = resting_action(gripper_entry=gripper_command(waypoint.gripper_closure))
        handle_position = observation["master_pose"][:3]
        handle_rotation: FloatArray = np.array(rotvec_from_quat(observation["master_pose"][3:]))
        if self._clutching:
            # Bring the hand back to the centre of the device, then let go of the clutch.
            if recentred(
                handle_position_m=handle_position,
                handle_rotation_rad=handle_rotation,
                fraction=self.recentre_fraction,
                params=self.params,
            ):
                self._clutching = False
            else:
                action[ACTION_CLUTCH] = 1.0
                action[ACTION_VELOCITY] = self._scaled(
                    -self.gain_per_s * 2.0 * handle_position, self.params.max_handle_speed_m_s
                )
                action[ACTION_RATE] = self._scaled(
                    -self.gain_per_s * 2.0 * handle_rotation, self.params.max_handle_rate_rad_s
                )
                return action

        goal = np.asarray(waypoint.position_world_m)
        position_error = goal - observation["ee_pose"][:3]
        rotation_error: FloatArray = np.array(quat_error_world(waypoint.quat_world, observation["ee_pose"][3:]))
        arrived = (
            np.linalg.norm(position_error) < waypoint.tolerance_m
            and np.linalg.norm(rotation_error) < self.rotation_tolerance_rad
        )
        if arrived:
            if math.isnan(self._dwell_left_s):
                self._dwell_left_s = waypoint.dwell_s
            self._dwell_left_s -= self.dt_s
            if self._dwell_left_s <= 0.0:
                self.index += 1
                self._dwell_left_s = math.nan
            return action

        velocity = np.array(clamp_norm(self.gain_per_s * position_error / self.params.motion_scale, 0.25))
        rate: FloatArray = np.array(clamp_norm(self.gain_per_s * rotation_error, 0.8))
        if heading_out(
            handle_position_m=handle_position,
            handle_rotation_rad=handle_rotation,
            velocity_m_s=velocity,
            rate_rad_s=rate,
            threshold=self.reindex_fraction,
            params=self.params,
        ):
            self._clutching = True
            action[ACTION_CLUTCH] = 1.0
            return action
        action[ACTION_VELOCITY] = self._scaled(velocity, self.params.max_handle_speed_m_s)
        action[ACTION_RATE] = self._scaled(rate, self.params.max_handle_rate_rad_s)
        return action

    @staticmethod
    def _scaled(value: FloatArray, limit: float) -> FloatArray:
        return np.clip(value / limit, -1.0, 1.0)
