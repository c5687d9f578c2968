"""A simulated human operator: drives Glovebox-v0 through the master handle only.

It sees what a person at the window sees (the TCP pose, and through ``nominal_plan`` the objects'
poses) and feels what the hand feels (the handle pose and the rendered force); it never commands
the arm. Per waypoint it

* waits a reaction delay (and now and then hesitates a while longer);
* reaches with a minimum-jerk profile whose duration follows Fitts' law,
  T = a + b log2(2 D / W + 1) (and no faster than its peak speed allows), tracking the profile
  with a proportional correction, as visually guided reaching does;
* adds signal-dependent velocity noise and physiological tremor;
* sometimes aims off sideways and makes a corrective sub-movement; ends with corrective
  sub-movements until it is within the waypoint's tolerance;
* re-indexes when the handle nears the edge of its range at its persona's threshold, bringing
  the hand back towards the centre with the clutch held;
* yields to force feedback: when the force departs from the steady load it has adapted to by
  more than its ``yield_force_n``, it stops pushing against it.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from glovebox_env.master_params import MasterParams
from glovebox_env.operators.persona import Persona
from glovebox_env.operators.reindexing import heading_out, recentred
from glovebox_env.plans import Waypoint
from glovebox_env.spatial import FloatArray, norm, norm_sq, quat_error_world, rotate_world, rotvec_from_quat

if TYPE_CHECKING:
    from glovebox_env.env import GloveboxEnv

ACTION_CLUTCH = 6
ACTION_GRIPPER = 7
ACTION_DEADMAN = 8
#: Proportional correction of the reach towards its reference [1/s].
TRACKING_GAIN_PER_S = 3.0
#: Peak angular speed a person asks for [rad/s].
PEAK_RATE_RAD_S = 0.9
ROTATION_TOLERANCE_RAD = 0.05
#: Low-pass time constant of the motor noise [s].
NOISE_TIME_CONSTANT_S = 0.08
#: How quickly a person gets used to a steady force on the handle [s].
LOAD_ADAPTATION_S = 0.5


class _Mode(enum.Enum):
    WAIT = "wait"
    REACH = "reach"
    CLUTCH = "clutch"
    DWELL = "dwell"


@dataclass
class _Reach:
    """One minimum-jerk movement: from where the TCP was to the goal, over ``duration_s``."""

    start_m: FloatArray
    goal_m: FloatArray
    start_quat: FloatArray
    rotation_rad: FloatArray
    duration_s: float
    elapsed_s: float = 0.0


def _minimum_jerk(tau: float) -> tuple[float, float]:
    """Position fraction and its time derivative per unit duration at normalised time tau."""
    tau = min(1.0, max(0.0, tau))
    return 10 * tau**3 - 15 * tau**4 + 6 * tau**5, 30 * tau**2 - 60 * tau**3 + 30 * tau**4


class HumanOperator:
    """One persona working through a task's waypoints.

    Args:
        persona: how this person moves.
        waypoints: the task's plan (see ``Task.nominal_plan``).
        master_params: the device (workspace, rotation range, action scaling).
        dt_s: env step [s].
        rng: the person's randomness (noise, hesitation, mistakes).
    """

    def __init__(
        self,
        *,
        persona: Persona,
        waypoints: list[Waypoint],
        master_params: MasterParams,
        dt_s: float,
        rng: np.random.Generator,
    ) -> None:
        if not waypoints:
            raise ValueError("at least one waypoint is needed")
        self.persona = persona
        self.waypoints = waypoints
        self.params = master_params
        self.dt_s = dt_s
        self.rng = rng
        self.index = 0
        self.clutch_count = 0
        self._mode = _Mode.WAIT
        self._wait_s = self._reaction()
        self._noise = np.zeros(6)
        self._expected_force = np.zeros(3)
        self._tremor_phase = rng.uniform(0.0, 2.0 * math.pi, size=3)
        self._tremor_axis = rng.normal(size=3)
        self._tremor_axis /= norm(self._tremor_axis)
        self._time_s = 0.0
        self._reach: _Reach | None = None
        self._dwell_left_s = 0.0
        self._aim_off = True

    @classmethod
    def for_env(
        cls,
        env: GloveboxEnv,
        *,
        persona: Persona,
        rng: np.random.Generator,
        waypoints: list[Waypoint] | None = None,
    ) -> HumanOperator:
        """A person at ``env`` (the unwrapped Glovebox-v0, reset).

        It uses the env's device and step, and the current task's nominal plan from the scene
        unless ``waypoints`` are given.
        """
        return cls(
            persona=persona,
            waypoints=env.task.nominal_plan(env.physics) if waypoints is None else waypoints,
            master_params=env.master_params,
            dt_s=env.dt,
            rng=rng,
        )

    @property
    def done(self) -> bool:
        """All waypoints reached and held."""
        return self.index >= len(self.waypoints)

    def _reaction(self) -> float:
        delay = self.persona.reaction_delay_s * float(self.rng.uniform(0.8, 1.2))
        if self.rng.random() < self.persona.hesitation_probability:
            delay += self.persona.hesitation_s * float(self.rng.uniform(0.5, 1.5))
        return delay

    def _start_reach(self, observation: dict[str, np.ndarray], *, corrective: bool) -> None:
        waypoint = self.waypoints[self.index]
        start = observation["ee_pose"][:3].copy()
        goal = np.asarray(waypoint.position_world_m, float)
        if not corrective and self._aim_off and self.rng.random() < self.persona.mistake_probability:
            # Aiming errors are sideways: a person misjudges where, more than how low.
            direction = np.append(self.rng.normal(size=2), 0.0)
            goal = goal + self.persona.mistake_m * direction / norm(direction)
        distance = norm(goal - start)
        rotation = np.array(quat_error_world(waypoint.quat_world, observation["ee_pose"][3:]))
        angle = norm(rotation)
        bits = math.log2(2.0 * distance / max(waypoint.tolerance_m, 1e-3) + 1.0)
        duration = self.persona.fitts_a_s + self.persona.fitts_b_s * bits
        # A minimum-jerk reach peaks at 1.875 D / T: no faster than the person's peak speed.
        duration = max(duration, 1.875 * distance / self.persona.peak_speed_m_s, 1.875 * angle / PEAK_RATE_RAD_S, 0.2)
        self._reach = _Reach(
            start_m=start,
            goal_m=goal,
            start_quat=observation["ee_pose"][3:].copy(),
            rotation_rad=rotation,
            duration_s=duration,
        )
        self._mode = _Mode.REACH

    def act(self, observation: dict[str, np.ndarray], feedback_wrench_master: FloatArray | None = None) -> np.ndarray:
        """The action for this env step; ``feedback_wrench_master`` defaults to the observation's."""
        self._time_s += self.dt_s
        action = np.zeros(9)
        action[ACTION_DEADMAN] = 1.0
        action[ACTION_CLUTCH] = -1.0
        waypoint = self.waypoints[min(self.index, len(self.waypoints) - 1)]
        action[ACTION_GRIPPER] = 2.0 * waypoint.gripper_closure - 1.0
        if self.done:
            return action
        handle_position = observation["master_pose"][:3]
        handle_rotation = np.array(rotvec_from_quat(observation["master_pose"][3:]))
        persona = self.persona

        if self._mode is _Mode.CLUTCH:
            if recentred(
                handle_position_m=handle_position,
                handle_rotation_rad=handle_rotation,
                fraction=persona.recentre_fraction,
                params=self.params,
            ):
                self._mode = _Mode.WAIT
                self._wait_s = 0.5 * self._reaction()
                return action
            action[ACTION_CLUTCH] = 1.0
            velocity = -4.0 * handle_position
            rate = -4.0 * handle_rotation
            self._write_motion(action, velocity, rate)
            return action

        if self._mode is _Mode.WAIT:
            self._wait_s -= self.dt_s
            if self._wait_s > 0.0:
                return action
            self._start_reach(observation, corrective=False)

        if self._mode is _Mode.DWELL:
            self._dwell_left_s -= self.dt_s
            if self._dwell_left_s <= 0.0:
                self.index += 1
                self._aim_off = True
                self._mode = _Mode.WAIT
                self._wait_s = self._reaction()
            return action

        reach = self._reach
        assert reach is not None
        reach.elapsed_s += self.dt_s
        duration = reach.duration_s
        tau = reach.elapsed_s / duration
        fraction, rate_fraction = _minimum_jerk(tau)
        reference = reach.start_m + (reach.goal_m - reach.start_m) * fraction
        velocity = (reach.goal_m - reach.start_m) * rate_fraction / duration
        velocity = velocity + TRACKING_GAIN_PER_S * (reference - observation["ee_pose"][:3])
        rate = reach.rotation_rad * rate_fraction / duration
        # Rotation: follow the profile from the start orientation, corrected likewise.
        reference_quat = rotate_world(reach.start_quat, reach.rotation_rad * fraction)
        rate = rate + TRACKING_GAIN_PER_S * np.array(quat_error_world(reference_quat, observation["ee_pose"][3:]))

        if tau >= 1.0:
            error = norm(np.asarray(waypoint.position_world_m) - observation["ee_pose"][:3])
            rotation_error = math.sqrt(norm_sq(quat_error_world(waypoint.quat_world, observation["ee_pose"][3:])))
            if error < waypoint.tolerance_m and rotation_error < ROTATION_TOLERANCE_RAD:
                self._mode = _Mode.DWELL
                self._dwell_left_s = waypoint.dwell_s
                return action
            if tau >= 1.5:  # the reach is over and missed: a corrective sub-movement
                self._aim_off = False
                self._start_reach(observation, corrective=True)

        velocity, rate = self._humanise(velocity, rate)
        velocity = self._yield(
            velocity, observation["feedback_wrench"] if feedback_wrench_master is None else feedback_wrench_master
        )
        hand_velocity = velocity / self.params.motion_scale
        if heading_out(
            handle_position_m=handle_position,
            handle_rotation_rad=handle_rotation,
            velocity_m_s=hand_velocity,
            rate_rad_s=rate,
            threshold=persona.clutch_threshold,
            params=self.params,
        ):
            self._mode = _Mode.CLUTCH
            self.clutch_count += 1
            action[ACTION_CLUTCH] = 1.0
            # After re-indexing the person plans the rest of the reach afresh.
            self._aim_off = False
            return action
        self._write_motion(action, hand_velocity, rate)
        return action

    def _humanise(self, velocity: FloatArray, rate: FloatArray) -> tuple[FloatArray, FloatArray]:
        persona = self.persona
        speed = norm(velocity)
        angular = norm(rate)
        alpha = min(1.0, self.dt_s / NOISE_TIME_CONSTANT_S)
        draw = self.rng.normal(size=6)
        scale = np.array([speed] * 3 + [angular] * 3) * persona.noise_fraction / math.sqrt(alpha)
        self._noise += alpha * (draw * scale - self._noise)
        omega = 2.0 * math.pi * persona.tremor_frequency_hz
        tremor = persona.tremor_amplitude_m * omega * math.cos(omega * self._time_s + float(self._tremor_phase[0]))
        return velocity + self._noise[:3] + tremor * self._tremor_axis, rate + self._noise[3:]

    def _yield(self, velocity: FloatArray, feedback_wrench_master: FloatArray) -> FloatArray:
        # A steady load (a carried object's weight) is held, not yielded to: the person reacts to
        # the force beyond what it has got used to over the last half second.
        force_now = np.asarray(feedback_wrench_master[:3], float)
        alpha = min(1.0, self.dt_s / LOAD_ADAPTATION_S)
        self._expected_force += alpha * (force_now - self._expected_force)
        force = force_now - self._expected_force
        magnitude = norm(force)
        if magnitude <= self.persona.yield_force_n:
            return velocity
        direction = force / magnitude
        pushing = float(velocity @ direction)
        return velocity - pushing * direction if pushing < 0.0 else velocity

    def _write_motion(self, action: np.ndarray, velocity: FloatArray, rate: FloatArray) -> None:
        # np.minimum/np.maximum: np.clip's own checks cost more than the clipping of six values.
        action[0:3] = np.minimum(np.maximum(velocity / self.params.max_handle_speed_m_s, -1.0), 1.0)
        action[3:6] = np.minimum(np.maximum(rate / self.params.max_handle_rate_rad_s, -1.0), 1.0)
