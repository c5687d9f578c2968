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
  more than its ``yield_force_n``, it stops pushing against it;
* watches what it carries: when a carrying waypoint is done and the gripper holds nothing (the
  object slipped out), it plans the task afresh from the scene as it now is and grasps again,
  up to :data:`MAX_REGRASPS` times (given a :class:`SceneView`; :meth:`HumanOperator.for_env`
  gives it the env's).

Given :class:`~glovebox_env.operators.variability.TrialHabits` (a variability level above 0) it
also varies as people do (docs/operators.md): its tempo, looks before a move, its own way through
the plan (:mod:`~glovebox_env.operators.strategy`), overshoots and corrections, set-downs that
bump the surface and back off, descents onto a grasp that land a finger on the object's rim and
back off (:data:`RIM_FORCE_N`), grips too light to hold, and three more clutch habits: re-indexing
at rest before a long move, several small re-indexes, translation and rotation separately.
:attr:`HumanOperator.events` counts each. Without habits it is the regular operator, draw for
draw.
"""

from __future__ import annotations

import enum
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from glovebox_env.action_layout import ACTION_CLUTCH, ACTION_GRIPPER, ACTION_MOTION, gripper_command, resting_action
from glovebox_env.haptics.master_params import MasterParams
from glovebox_env.operators.motion_kernel import Motion6, MotionConstants, motion_action, reach_motion
from glovebox_env.operators.persona import Persona
from glovebox_env.operators.reindexing import recentred
from glovebox_env.operators.strategy import grasp_index, plan_style, set_down_index, vary_plan
from glovebox_env.operators.variability import TrialHabits, trial_habits
from glovebox_env.sim.compiled import bind
from glovebox_env.sim.spatial import (
    ZERO3,
    FloatArray,
    Quat,
    Vec3,
    norm_sq,
    quat,
    quat_error_world,
    rotvec_from_quat,
    vec3,
)
from glovebox_env.tasks.plans import Waypoint

if TYPE_CHECKING:
    from glovebox_env.env import GloveboxEnv

#: Proportional correction of the reach towards its reference [1/s].
TRACKING_GAIN_PER_S = 3.0
#: Peak angular speed a person asks for [rad/s].
PEAK_RATE_RAD_S = 0.9
ROTATION_TOLERANCE_RAD = 0.05
#: Low-pass time constant of the motor noise [s].
NOISE_TIME_CONSTANT_S = 0.08
#: How quickly a person gets used to a steady force on the handle [s].
LOAD_ADAPTATION_S = 0.5
#: Fresh attempts after dropping what it carried; then the person gives up.
MAX_REGRASPS = 2
#: A varied operator: moves shorter than this horizontally never overshoot [m], and an overshoot
#: is at most this long [m]; turns smaller than this never overshoot [rad].
OVERSHOOT_MIN_LENGTH_M = 0.1
OVERSHOOT_MAX_M = 0.03
OVERSHOOT_MIN_TURN_RAD = 0.5
#: Only moves to keyframes this loose overshoot: points in free space (a via, where the tool
#: turns down), not an approach above an object or the port [m].
OVERSHOOT_MIN_TOLERANCE_M = 0.02
#: A set-down that bumps comes down this much too far [m].
BUMP_DEPTH_M = (0.005, 0.015)
#: A grip too light lets go this far into the lift after the grasp [s].
SLIP_START_S = (0.05, 0.15)
#: A varied operator gives up a keyframe it has not reached in this long (the object it went for
#: lies out of reach), and with it the task [s].
GIVE_UP_S = 45.0
#: A re-index that stops halfway lets go at this fraction of the clutch threshold [-].
SMALL_REINDEX_RELEASE = (0.4, 0.6)
#: A varied operator coming down onto a grasp point who feels the handle pushed up by more than
#: this has landed a finger on the object's rim: it backs off this far up, re-aims over the
#: grasp point and comes down again, at most this many times per descent [N, m, -]. The force is
#: well above the rendering's level in free motion (about 0.1 N) and above what the hand notices
#: on a held handle (a fraction of a newton); without the back-off the hand, getting used to the
#: load, pushes on and slides the fingers across the rim, tipping the object.
RIM_FORCE_N = 1.5
RIM_BACK_OFF_M = 0.03
RIM_MAX_BACK_OFFS = 3
#: The back-off's rise counts as done within this [m].
RIM_BACK_OFF_TOLERANCE_M = 0.01
#: The events :attr:`HumanOperator.events` counts.
EVENTS = (
    "look",
    "overshoot",
    "bump",
    "early_closure",
    "slip",
    "regrasp",
    "anticipatory_reindex",
    "small_reindex",
    "split_reindex",
    "gave_up",
    "rim_back_off",
)


@dataclass(frozen=True)
class SceneView:
    """What the person sees through the window besides the arm.

    Attributes:
        held_object: the payload between the fingers now (None: nothing).
        plan: the task's plan from the scene as it is now (objects where they lie).
    """

    held_object: Callable[[], str | None]
    plan: Callable[[], list[Waypoint]]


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
        scene: what the person sees of the objects, to notice a drop and grasp again; None:
            it follows ``waypoints`` whatever happens.
        habits: how this trial varies (None: not at all, the regular operator).
        habit_rng: the habits' own randomness (required with ``habits``; never ``rng``).
        start_pause_s: a pause before the first move, besides the reaction [s] (the recording's
            onset, or the thought before the next task of a sequence).
        park_from_m: the plan starts a later task of a sequence with the TCP here, world frame
            [m]: with habits, the person may park first (None: it does not).
    """

    def __init__(
        self,
        *,
        persona: Persona,
        waypoints: list[Waypoint],
        master_params: MasterParams,
        dt_s: float,
        rng: np.random.Generator,
        scene: SceneView | None = None,
        habits: TrialHabits | None = None,
        habit_rng: np.random.Generator | None = None,
        start_pause_s: float = 0.0,
        park_from_m: Vec3 | None = None,
    ) -> None:
        if not waypoints:
            raise ValueError("at least one waypoint is needed")
        if habits is not None and habit_rng is None:
            raise ValueError("habits need their own habit_rng")
        self.habits = habits
        self.habit_rng = habit_rng if habit_rng is not None else rng
        #: Times each of :data:`EVENTS` happened.
        self.events = dict.fromkeys(EVENTS, 0)
        if habits is not None:
            waypoints, self.events["early_closure"] = vary_plan(
                waypoints, habits, self.habit_rng, park_from_m=park_from_m
            )
        self.scene = scene
        #: Fresh attempts made after a drop.
        self.regrasps = 0
        self.persona = persona
        self.waypoints = waypoints
        self.params = master_params
        self.dt_s = dt_s
        self.rng = rng
        self.index = 0
        self.clutch_count = 0
        self._mode = _Mode.WAIT
        self._wait_s = self._reaction() + start_pause_s
        # The reach's per-step state, as floats for the compiled motion (motion_kernel).
        self._noise: Motion6 = (0.0,) * 6
        self._expected_force_n: Vec3 = ZERO3
        # Three phases drawn, one used: seeded operators keep the random stream they had.
        tremor_phase_rad = float(rng.uniform(0.0, 2.0 * math.pi, size=3)[0])
        ax, ay, az = rng.normal(size=3).tolist()
        length = math.sqrt(ax * ax + ay * ay + az * az)
        threshold = persona.clutch_threshold
        self._constants = MotionConstants(
            tracking_gain_per_s=TRACKING_GAIN_PER_S,
            noise_alpha=min(1.0, dt_s / NOISE_TIME_CONSTANT_S),
            noise_fraction=persona.noise_fraction,
            tremor_amplitude_m=persona.tremor_amplitude_m,
            tremor_frequency_hz=persona.tremor_frequency_hz,
            tremor_phase_rad=tremor_phase_rad,
            tremor_axis=(ax / length, ay / length, az / length),
            load_alpha=min(1.0, dt_s / LOAD_ADAPTATION_S),
            yield_force_n=persona.yield_force_n,
            motion_scale=master_params.motion_scale,
            max_handle_speed_m_s=master_params.max_handle_speed_m_s,
            max_handle_rate_rad_s=master_params.max_handle_rate_rad_s,
            clutch_edge_m=threshold * master_params.workspace_half_extent_m,
            clutch_turn_rad=threshold * master_params.rotation_range_rad,
        )
        # Bound on the first reach step, once the argument types are known (see compiled.bind).
        self._reach_motion: Callable[..., tuple[Motion6, bool, Motion6, Vec3]] | None = None
        self._time_s = 0.0
        self._reach: _Reach | None = None
        self._dwell_left_s = 0.0
        self._aim_off = True
        # A varied operator's clutch: where it lets go, what it re-indexes now ("both", "trans",
        # "rot"), whether a press for the rotation comes next; the waypoint it last re-indexed at
        # rest before.
        self._release_fraction = persona.recentre_fraction
        self._clutch_phase = "both"
        self._rotation_next = False
        self._anticipated_index = -1
        self._erred_index = -1
        # The descent onto a grasp point last backed off from an object's rim, and how often.
        self._rim_descent: Waypoint | None = None
        self._rim_back_offs = 0
        # A grip too light: when into the current reach the gripper opens (and stays open) [s].
        self._slip_opens_s: float | None = None
        # The waypoint being worked on, and since when [s] (a varied operator gives up on it).
        self._working_index = 0
        self._working_since_s = 0.0

    @classmethod
    def for_env(
        cls,
        env: GloveboxEnv,
        *,
        persona: Persona,
        rng: np.random.Generator,
        waypoints: list[Waypoint] | None = None,
        habits: TrialHabits | None = None,
        habit_rng: np.random.Generator | None = None,
        start_pause_s: float = 0.0,
        park: bool = False,
    ) -> HumanOperator:
        """A person at ``env`` (the unwrapped Glovebox-v0, reset).

        It uses the env's device and step, and the current task's nominal plan from the scene
        (in the person's own style, given ``habits``) unless ``waypoints`` are given; it sees the
        env's scene (what the gripper holds, the task's plan from here) and so grasps again after
        a drop. ``habits``, ``habit_rng``, ``start_pause_s``: as for the constructor; ``park``: the
        task follows another of a sequence, so with habits the person may park first.
        """
        style = plan_style(habits)
        return cls(
            persona=persona,
            waypoints=env.task.nominal_plan(env.physics, style) if waypoints is None else waypoints,
            master_params=env.master_params,
            dt_s=env.dt,
            rng=rng,
            scene=SceneView(held_object=lambda: env.grasp.held, plan=lambda: env.task.nominal_plan(env.physics, style)),
            habits=habits,
            habit_rng=habit_rng,
            start_pause_s=start_pause_s,
            park_from_m=vec3(env.physics.tcp_position_view) if park else None,
        )

    @classmethod
    def first_trial(cls, env: GloveboxEnv, *, persona: Persona, seed: int, variability: str | float) -> HumanOperator:
        """``persona``'s first trial of the env's task at ``variability``, as the effort study meets it.

        The operator's own draws come from ``default_rng(seed)``, its habits from
        :func:`~glovebox_env.operators.variability.trial_habits`, and it starts moving after the
        habits' onset delay.
        """
        habits, habit_rng = trial_habits(variability, persona=persona.name, seed=seed, trial=1)
        return cls.for_env(
            env,
            persona=persona,
            rng=np.random.default_rng(seed),
            habits=habits,
            habit_rng=habit_rng,
            start_pause_s=0.0 if habits is None else habits.onset_s,
        )

    @property
    def done(self) -> bool:
        """All waypoints reached and held."""
        return self.index >= len(self.waypoints)

    def _reaction(self) -> float:
        delay = self.persona.reaction_delay_s * float(self.rng.uniform(0.8, 1.2))
        if self.rng.random() < self.persona.hesitation_probability:
            delay += self.persona.hesitation_s * float(self.rng.uniform(0.5, 1.5))
        habits = self.habits
        if habits is not None and self.habit_rng.random() < habits.look_probability:
            # A look before the move: about one mental preparation (KLM's M).
            delay += habits.think_s * float(self.habit_rng.uniform(0.5, 1.5))
            self.events["look"] += 1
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
        self._slip_opens_s = None
        turn_scale = 1.0
        if self.habits is not None and not corrective and self._erred_index != self.index:
            self._erred_index = self.index
            (gx, gy, gz), turn_scale = self._human_error((gx, gy, gz), start, waypoint, start_quat)
        goal = (gx, gy, gz)
        distance = math.dist(goal, start)
        rx, ry, rz = quat_error_world(waypoint.quat_world, start_quat)
        rotation = (rx * turn_scale, ry * turn_scale, rz * turn_scale)
        angle = math.sqrt(norm_sq(rotation))
        bits = math.log2(2.0 * distance / max(waypoint.tolerance_m, 1e-3) + 1.0)
        duration = self.persona.fitts_a_s + self.persona.fitts_b_s * bits
        # A minimum-jerk reach peaks at 1.875 D / T: no faster than the person's peak speed.
        speed_limited = max(1.875 * distance / self.persona.peak_speed_m_s, 1.875 * angle / PEAK_RATE_RAD_S, 0.2)
        if self.habits is None:
            duration = max(duration, speed_limited)
        else:  # a slower tempo slows every move; a faster one never beyond the peak speed
            tempo = self.habits.tempo
            duration = max(duration * tempo, speed_limited * max(1.0, tempo))
        self._reach = _Reach(
            start_m=start, goal_m=goal, start_quat=start_quat, rotation_rad=rotation, duration_s=duration
        )
        self._mode = _Mode.REACH

    def _human_error(self, goal_m: Vec3, start_m: Vec3, waypoint: Waypoint, start_quat: Quat) -> tuple[Vec3, float]:
        """A varied operator's aim for a new reach: an overshoot, a bump or a grip too light.

        Returns the goal [m] and the factor on the turn (above 1: the turn overshoots).
        """
        habits, rng = self.habits, self.habit_rng
        assert habits is not None
        gx, gy, gz = goal_m
        turn_scale = 1.0
        turn = math.sqrt(norm_sq(quat_error_world(waypoint.quat_world, start_quat)))
        if turn >= OVERSHOOT_MIN_TURN_RAD and rng.random() < habits.overshoot_probability:
            # Turning the tool down, past it; the corrective sub-movement turns back.
            turn_scale += habits.overshoot_fraction
            self.events["overshoot"] += 1
        dx, dy = gx - start_m[0], gy - start_m[1]
        length = math.hypot(dx, dy)
        if set_down_index(self.waypoints, self.index):
            if rng.random() < habits.bump_probability:
                # Down too far onto the surface: the force stops the hand, a correction backs off.
                gz -= float(rng.uniform(*BUMP_DEPTH_M))
                self.events["bump"] += 1
        elif (
            length >= OVERSHOOT_MIN_LENGTH_M
            and waypoint.tolerance_m >= OVERSHOOT_MIN_TOLERANCE_M
            and rng.random() < habits.overshoot_probability
        ):
            # The primary sub-movement lands beyond the goal; the corrective one comes back.
            overshoot = min(OVERSHOOT_MAX_M, habits.overshoot_fraction * length)
            gx, gy = gx + overshoot * dx / length, gy + overshoot * dy / length
            self.events["overshoot"] += 1
        if grasp_index(self.waypoints, self.index - 1) and rng.random() < habits.slip_probability:
            # The lift after a grasp: a grip too light lets the object slip back out as it comes
            # up; the hand opens and goes on up empty, then grasps again (``_plan_afresh``).
            self._slip_opens_s = float(rng.uniform(*SLIP_START_S))
            self.events["slip"] += 1
        return (gx, gy, gz), turn_scale

    def _reindex_habit(self) -> None:
        """How a varied operator does the re-index it starts now: where it lets go, in what order."""
        self._release_fraction = self.persona.recentre_fraction
        self._clutch_phase = "both"
        habits, rng = self.habits, self.habit_rng
        if habits is None:
            return
        if rng.random() < habits.small_reindex_probability:
            release = float(rng.uniform(*SMALL_REINDEX_RELEASE)) * self.persona.clutch_threshold
            self._release_fraction = max(self._release_fraction, release)
            self.events["small_reindex"] += 1
        if rng.random() < habits.split_reindex_probability:
            self._clutch_phase = "trans"
            self.events["split_reindex"] += 1

    def _anticipates(self, observation: dict[str, np.ndarray]) -> bool:
        """A varied operator about to reach: re-index at rest first, since the move would run out of range."""
        habits = self.habits
        if habits is None or self._anticipated_index == self.index:
            return False
        self._anticipated_index = self.index
        goal = self.waypoints[self.index].position_world_m
        tcp = observation["ee_pose"][:3].tolist()
        handle = observation["master_pose"][:3].tolist()
        edge = self.persona.clutch_threshold * self.params.workspace_half_extent_m
        scale = self.params.motion_scale
        off_centre = max(abs(h) for h in handle) > self.persona.recentre_fraction * self.params.workspace_half_extent_m
        runs_out = any(abs(h + (g - t) / scale) > edge for h, g, t in zip(handle, goal, tcp, strict=True))
        if not (off_centre and runs_out and self.habit_rng.random() < habits.anticipatory_probability):
            return False
        self.events["anticipatory_reindex"] += 1
        return True

    def _start_clutch(self) -> None:
        self._mode = _Mode.CLUTCH
        self.clutch_count += 1
        self._reindex_habit()

    def _dropped_what_it_carried(self) -> bool:
        """The waypoint just done carried something (the gripper closed since the one before), and nothing is held."""
        if self.scene is None or self.regrasps >= MAX_REGRASPS or self.index == 0:
            return False
        carrying = min(self.waypoints[self.index].gripper_closure, self.waypoints[self.index - 1].gripper_closure)
        return carrying >= 0.5 and self.scene.held_object() is None

    def _plan_afresh(self) -> None:
        """After a drop: the task's plan from where the objects now lie, if it grasps again."""
        assert self.scene is not None
        plan = self.scene.plan()
        grasps = any(
            before.gripper_closure < 0.5 <= after.gripper_closure for before, after in itertools.pairwise(plan)
        )
        if not grasps:  # the plan from here would not pick anything up: carry on as planned
            self.index += 1
            return
        self.regrasps += 1
        self.events["regrasp"] += 1
        if self.habits is not None:
            plan, early_closures = vary_plan(plan, self.habits, self.habit_rng)
            self.events["early_closure"] += early_closures
        self.waypoints = plan
        self.index = 0
        self._anticipated_index = self._erred_index = -1
        self._working_since_s = self._time_s

    def act(self, observation: dict[str, np.ndarray], feedback_wrench_master: FloatArray | None = None) -> np.ndarray:
        """The action for this env step; ``feedback_wrench_master`` defaults to the observation's."""
        self._time_s += self.dt_s
        waypoint = self.waypoints[min(self.index, len(self.waypoints) - 1)]
        action = resting_action(gripper_entry=gripper_command(waypoint.gripper_closure))
        if self.done:
            return action
        master_pose = tuple(observation["master_pose"].tolist())
        if self.habits is not None and self._gives_up():
            return action

        if self._mode is _Mode.CLUTCH:
            return self._reindex(action, master_pose)

        if self._mode is _Mode.WAIT:
            self._wait_s -= self.dt_s
            if self._wait_s > 0.0:
                return action
            if self._rotation_next:  # the second press of a split re-index: the rotation
                self._mode = _Mode.CLUTCH
                self.clutch_count += 1
                self._clutch_phase = "rot"
                self._rotation_next = False
                action[ACTION_CLUTCH] = 1.0
                return action
            if self._anticipates(observation):  # re-index at rest before a long move
                self._start_clutch()
                action[ACTION_CLUTCH] = 1.0
                return action
            self._start_reach(observation, corrective=False)

        if self._mode is _Mode.DWELL:
            self._dwell_left_s -= self.dt_s
            if self._dwell_left_s <= 0.0:
                if self._dropped_what_it_carried():
                    self._plan_afresh()
                else:
                    self.index += 1
                self._aim_off = True
                self._mode = _Mode.WAIT
                self._wait_s = self._reaction()
            return action

        reach = self._reach
        assert reach is not None
        reach.elapsed_s += self.dt_s
        tau = reach.elapsed_s / reach.duration_s
        fraction, rate_fraction = _minimum_jerk(tau)
        pose = tuple(observation["ee_pose"].tolist())
        if tau >= 1.0:
            tcp, tcp_quat = pose[:3], pose[3:]
            error = math.dist(waypoint.position_world_m, tcp)
            rotation_error = math.sqrt(norm_sq(quat_error_world(waypoint.quat_world, tcp_quat)))
            if error < waypoint.tolerance_m and rotation_error < ROTATION_TOLERANCE_RAD:
                self._mode = _Mode.DWELL
                self._dwell_left_s = waypoint.dwell_s
                return action
            if tau >= 1.5:  # the reach is over and missed: a corrective sub-movement from the next step
                self._aim_off = False
                self._start_reach(observation, corrective=True)

        # This step still follows the reach it started with (``reach``).
        feedback = observation["feedback_wrench"] if feedback_wrench_master is None else feedback_wrench_master
        if self.habits is not None and self._lands_on_rim(pose[:3], float(feedback[2])):
            self._back_off(pose[:3])
            return action
        draw = tuple(self.rng.normal(size=6).tolist())
        arguments = (
            reach.start_m,
            reach.goal_m,
            reach.start_quat,
            reach.rotation_rad,
            reach.duration_s,
            fraction,
            rate_fraction,
            pose,
            master_pose,
            vec3(feedback[:3]),
            self._noise,
            self._expected_force_n,
            draw,
            self._time_s,
            self._constants,
        )
        if self._reach_motion is None:
            self._reach_motion = bind(reach_motion, *arguments)
        motion, clutch, self._noise, self._expected_force_n = self._reach_motion(*arguments)
        if clutch:
            self._start_clutch()
            action[ACTION_CLUTCH] = 1.0
            # After re-indexing the person plans the rest of the reach afresh.
            self._aim_off = False
            return action
        action[ACTION_MOTION] = motion
        opens = self._slip_opens_s
        if opens is not None and reach.elapsed_s >= opens:
            action[ACTION_GRIPPER] = gripper_command(0.0)
        return action

    def _lands_on_rim(self, tcp_world_m: tuple[float, ...], upward_force_n: float) -> bool:
        """Coming down onto a grasp point, still above it, the handle pushed up past :data:`RIM_FORCE_N`."""
        if upward_force_n <= RIM_FORCE_N or self.index + 1 >= len(self.waypoints):
            return False
        if not grasp_index(self.waypoints, self.index + 1):
            return False
        descent = self.waypoints[self.index]
        if descent is self._rim_descent and self._rim_back_offs >= RIM_MAX_BACK_OFFS:
            return False
        return tcp_world_m[2] > descent.position_world_m[2] + descent.tolerance_m

    def _back_off(self, tcp_world_m: tuple[float, ...]) -> None:
        """Up :data:`RIM_BACK_OFF_M` from the rim, over the grasp point, then the descent again, after a reaction."""
        descent = self.waypoints[self.index]
        x, y, z = tcp_world_m
        gx, gy, _ = descent.position_world_m
        up = (x, y, z + RIM_BACK_OFF_M)
        self.waypoints[self.index : self.index] = [
            replace(descent, position_world_m=up, dwell_s=0.0, tolerance_m=RIM_BACK_OFF_TOLERANCE_M),
            replace(descent, position_world_m=(gx, gy, up[2]), dwell_s=0.0),
        ]
        if descent is not self._rim_descent:
            self._rim_descent, self._rim_back_offs = descent, 0
        self._rim_back_offs += 1
        self.events["rim_back_off"] += 1
        self._erred_index = self.index  # the back-off is itself the correction: no error on it
        self._mode = _Mode.WAIT
        self._wait_s = self._reaction()

    def _gives_up(self) -> bool:
        """Whether a varied operator gives the task up now: one keyframe unreached for :data:`GIVE_UP_S`."""
        if self.index != self._working_index:
            self._working_index, self._working_since_s = self.index, self._time_s
            return False
        if self._time_s - self._working_since_s < GIVE_UP_S:
            return False
        self.index = len(self.waypoints)
        self.events["gave_up"] += 1
        return True

    def _reindex(self, action: np.ndarray, master_pose: tuple[float, ...]) -> np.ndarray:
        """One step of a re-index: the hand back towards the centre with the clutch held, until recentred.

        A varied operator may let go early (a small re-index) or do translation, then rotation
        (``_clutch_phase``); the regular one recentres both to its persona's fraction.
        """
        handle_position = vec3(master_pose[:3])
        handle_rotation = rotvec_from_quat(master_pose[3:])
        phase = self._clutch_phase
        if recentred(
            handle_position_m=ZERO3 if phase == "rot" else handle_position,
            handle_rotation_rad=ZERO3 if phase == "trans" else handle_rotation,
            fraction=self._release_fraction,
            params=self.params,
        ):
            self._mode = _Mode.WAIT
            # After the translation of a split re-index, a second press for the rotation where it
            # is off-centre too, after a let-go as long as half a reaction.
            self._rotation_next = phase == "trans" and not recentred(
                handle_position_m=ZERO3,
                handle_rotation_rad=handle_rotation,
                fraction=self._release_fraction,
                params=self.params,
            )
            self._wait_s = 0.5 * self._reaction()
            return action
        action[ACTION_CLUTCH] = 1.0
        hx, hy, hz = (0.0, 0.0, 0.0) if phase == "rot" else handle_position
        rx, ry, rz = (0.0, 0.0, 0.0) if phase == "trans" else handle_rotation
        velocity, rate = (-4.0 * hx, -4.0 * hy, -4.0 * hz), (-4.0 * rx, -4.0 * ry, -4.0 * rz)
        action[ACTION_MOTION] = motion_action(velocity, rate, self._constants)
        return action
