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
from glovebox_env.spatial import (
    ZERO3,
    FloatArray,
    Quat,
    Vec3,
    norm_sq,
    quat,
    quat_error_world,
    rotate_world,
    rotvec_from_quat,
    vec3,
)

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

    start_m: Vec3
    goal_m: Vec3
    start_quat: Quat
    rotation_rad: Vec3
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
        # Per-step state as plain floats: numpy's per-call cost on 3-vectors is most of the
        # operator's time otherwise.
        self._noise: list[float] = [0.0] * 6
        self._expected_force_n: Vec3 = ZERO3
        # Three phases drawn, one used: seeded operators keep the random stream they had.
        self._tremor_phase_rad = float(rng.uniform(0.0, 2.0 * math.pi, size=3)[0])
        ax, ay, az = rng.normal(size=3).tolist()
        length = math.sqrt(ax * ax + ay * ay + az * az)
        self._tremor_axis: Vec3 = (ax / length, ay / length, az / length)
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
        pose = observation["ee_pose"].tolist()
        start, start_quat = vec3(pose[:3]), quat(pose[3:])
        gx, gy, gz = vec3(waypoint.position_world_m)
        if not corrective and self._aim_off and self.rng.random() < self.persona.mistake_probability:
            # Aiming errors are sideways: a person misjudges where, more than how low.
            dx, dy = self.rng.normal(size=2).tolist()
            length = math.sqrt(dx * dx + dy * dy)
            mistake = self.persona.mistake_m
            gx, gy = gx + mistake * dx / length, gy + mistake * dy / length
        goal = (gx, gy, gz)
        distance = math.dist(goal, start)
        rotation = quat_error_world(waypoint.quat_world, start_quat)
        angle = math.sqrt(norm_sq(rotation))
        bits = math.log2(2.0 * distance / max(waypoint.tolerance_m, 1e-3) + 1.0)
        duration = self.persona.fitts_a_s + self.persona.fitts_b_s * bits
        # A minimum-jerk reach peaks at 1.875 D / T: no faster than the person's peak speed.
        duration = max(duration, 1.875 * distance / self.persona.peak_speed_m_s, 1.875 * angle / PEAK_RATE_RAD_S, 0.2)
        self._reach = _Reach(
            start_m=start, goal_m=goal, start_quat=start_quat, rotation_rad=rotation, duration_s=duration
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
        master_pose = observation["master_pose"].tolist()
        handle_position = vec3(master_pose[:3])
        handle_rotation = rotvec_from_quat(master_pose[3:])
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
            hx, hy, hz = handle_position
            rx, ry, rz = handle_rotation
            self._write_motion(action, (-4.0 * hx, -4.0 * hy, -4.0 * hz), (-4.0 * rx, -4.0 * ry, -4.0 * rz))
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
        pose = observation["ee_pose"].tolist()
        tcp, tcp_quat = vec3(pose[:3]), quat(pose[3:])
        # Follow the profile from the start, with a proportional correction towards it.
        velocity = _tracking(reach.start_m, reach.goal_m, tcp, fraction, rate_fraction, duration)
        rx, ry, rz = reach.rotation_rad
        reference_quat = rotate_world(reach.start_quat, (rx * fraction, ry * fraction, rz * fraction))
        ex, ey, ez = quat_error_world(reference_quat, tcp_quat)
        rate = (
            rx * rate_fraction / duration + TRACKING_GAIN_PER_S * ex,
            ry * rate_fraction / duration + TRACKING_GAIN_PER_S * ey,
            rz * rate_fraction / duration + TRACKING_GAIN_PER_S * ez,
        )

        if tau >= 1.0:
            error = math.dist(waypoint.position_world_m, tcp)
            rotation_error = math.sqrt(norm_sq(quat_error_world(waypoint.quat_world, tcp_quat)))
            if error < waypoint.tolerance_m and rotation_error < ROTATION_TOLERANCE_RAD:
                self._mode = _Mode.DWELL
                self._dwell_left_s = waypoint.dwell_s
                return action
            if tau >= 1.5:  # the reach is over and missed: a corrective sub-movement
                self._aim_off = False
                self._start_reach(observation, corrective=True)

        velocity, rate = self._humanise(velocity, rate)
        feedback = observation["feedback_wrench"] if feedback_wrench_master is None else feedback_wrench_master
        velocity = self._yield(velocity, vec3(feedback[:3]))
        scale = self.params.motion_scale
        hand_velocity = (velocity[0] / scale, velocity[1] / scale, velocity[2] / scale)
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

    def _humanise(self, velocity: Vec3, rate: Vec3) -> tuple[Vec3, Vec3]:
        persona = self.persona
        speed = math.sqrt(norm_sq(velocity))
        angular = math.sqrt(norm_sq(rate))
        alpha = min(1.0, self.dt_s / NOISE_TIME_CONSTANT_S)
        draw = self.rng.normal(size=6).tolist()
        # Low-passed noise with a standard deviation proportional to the speed asked for.
        root_alpha = math.sqrt(alpha)
        scales = (speed * persona.noise_fraction / root_alpha, angular * persona.noise_fraction / root_alpha)
        noise = self._noise
        for axis in range(6):
            noise[axis] += alpha * (draw[axis] * scales[axis // 3] - noise[axis])
        omega = 2.0 * math.pi * persona.tremor_frequency_hz
        tremor = persona.tremor_amplitude_m * omega * math.cos(omega * self._time_s + self._tremor_phase_rad)
        tx, ty, tz = self._tremor_axis
        vx, vy, vz = velocity
        wx, wy, wz = rate
        return (
            (vx + noise[0] + tremor * tx, vy + noise[1] + tremor * ty, vz + noise[2] + tremor * tz),
            (wx + noise[3], wy + noise[4], wz + noise[5]),
        )

    def _yield(self, velocity: Vec3, feedback_force_master_n: Vec3) -> Vec3:
        # A steady load (a carried object's weight) is held, not yielded to: the person reacts to
        # the force beyond what it has got used to over the last half second.
        alpha = min(1.0, self.dt_s / LOAD_ADAPTATION_S)
        ex, ey, ez = self._expected_force_n
        fx, fy, fz = feedback_force_master_n
        ex, ey, ez = ex + alpha * (fx - ex), ey + alpha * (fy - ey), ez + alpha * (fz - ez)
        self._expected_force_n = (ex, ey, ez)
        dx, dy, dz = fx - ex, fy - ey, fz - ez
        magnitude = math.sqrt(dx * dx + dy * dy + dz * dz)
        if magnitude <= self.persona.yield_force_n:
            return velocity
        dx, dy, dz = dx / magnitude, dy / magnitude, dz / magnitude
        vx, vy, vz = velocity
        pushing = vx * dx + vy * dy + vz * dz
        if pushing >= 0.0:
            return velocity
        return (vx - pushing * dx, vy - pushing * dy, vz - pushing * dz)

    def _write_motion(self, action: np.ndarray, velocity: Vec3, rate: Vec3) -> None:
        speed = self.params.max_handle_speed_m_s
        turn = self.params.max_handle_rate_rad_s
        action[0:6] = [_unit_clip(value / speed) for value in velocity] + [_unit_clip(value / turn) for value in rate]


def _unit_clip(value: float) -> float:
    return -1.0 if value < -1.0 else 1.0 if value > 1.0 else value


def _tracking(start: Vec3, goal: Vec3, tcp: Vec3, fraction: float, rate_fraction: float, duration_s: float) -> Vec3:
    """Velocity [m/s] along the minimum-jerk profile plus the correction towards its reference."""
    out = []
    for s, g, p in zip(start, goal, tcp, strict=True):
        reference = s + (g - s) * fraction
        out.append((g - s) * rate_fraction / duration_s + TRACKING_GAIN_PER_S * (reference - p))
    return (out[0], out[1], out[2])
