"""One episode of the operator-effort study: a simulated operator, optionally an assist, metrics.

Conditions: ``unassisted`` (teleoperation alone), ``intent`` (the online recogniser drives the
arbiter, which engages the completer) and ``oracle`` (the arbiter is fed the true task with
certainty: the upper bound of autocompletion). The same arbiter, completer and operator model
serve both assisted conditions, so they differ only in what the arbiter is told.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Protocol

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

import glovebox_env  # noqa: F401  (registers Glovebox-v0)
from agents.arbiter import Arbiter, ArbiterEvent, ArbiterParams, hand_velocity_world
from agents.assisted_operator import AssistedOperator
from agents.completer import TaskCompleter
from agents.kinematics import ArmKinematics
from agents.trajectory import UnreachablePlanError
from glovebox_env.env import GloveboxEnv
from glovebox_env.errors import ConfigurationError
from glovebox_env.operators.persona import Persona
from intent.online import OnlineRecognizer

CONDITIONS = ("unassisted", "intent", "oracle")
#: Longest study episode [s]: unassisted tasks take 5-40 s.
EPISODE_LIMIT_S = 90.0


class IntentSource(Protocol):
    """Class probabilities, one update per env step."""

    task_names: tuple[str, ...]

    def reset(self) -> None: ...

    def update(self, joint_state: NDArray[np.floating]) -> NDArray[np.floating]: ...


class RecognizerSource:
    """The online recogniser on the arm's 24 joint signals."""

    def __init__(self, recognizer: OnlineRecognizer) -> None:
        self.recognizer = recognizer
        self.task_names = tuple(recognizer.model.label_map.names)

    def reset(self) -> None:
        self.recognizer.reset()

    def update(self, joint_state: NDArray[np.floating]) -> NDArray[np.floating]:
        return self.recognizer.update(joint_state).probabilities


class OracleSource:
    """Certainty about the true task from the first step."""

    def __init__(self, *, task_names: tuple[str, ...], task: str) -> None:
        if task not in task_names:
            raise ConfigurationError(f"task {task!r} is not one of {task_names}")
        self.task_names = task_names
        self._probabilities = np.array([1.0 if name == task else 0.0 for name in task_names])

    def reset(self) -> None:
        pass

    def update(self, joint_state: NDArray[np.floating]) -> NDArray[np.floating]:
        return self._probabilities


@dataclass(frozen=True)
class EpisodeMetrics:
    """What one study episode measured (units in the names; times in seconds).

    ``takeover_latency_s`` is the time to the first engagement on the right task (NaN: none);
    ``contact_events`` counts onsets of contact with the glovebox (walls, panel, glove ports);
    ``work_against_feedback_j`` is the work the hand did against the rendered force.
    """

    task: str
    persona: str
    condition: str
    seed: int
    success: bool
    completion_time_s: float
    master_path_m: float
    master_rotation_rad: float
    clutch_count: int
    clutched_time_s: float
    active_time_s: float
    work_against_feedback_j: float
    takeover_latency_s: float
    engagements: int
    wrong_takeovers: int
    overrides: int
    peak_contact_force_n: float
    contact_events: int
    survey_coverage: float
    hotspot_error_m: float

    def row(self) -> dict[str, object]:
        return asdict(self)


def _angle(quat_a: NDArray[np.floating], quat_b: NDArray[np.floating]) -> float:
    return 2.0 * math.acos(min(1.0, abs(float(quat_a @ quat_b))))


def run_episode(
    *,
    task: str,
    persona: Persona,
    condition: str,
    seed: int,
    kinematics: ArmKinematics | None = None,
    intent: IntentSource | None = None,
    arbiter_params: ArbiterParams | None = None,
    limit_s: float = EPISODE_LIMIT_S,
    frames_out: list[np.ndarray] | None = None,
    frame_every: int = 10,
) -> EpisodeMetrics:
    """Run one episode.

    ``intent`` is required for the ``intent`` condition (and gives the class names for
    ``oracle``); ``kinematics`` is built from the env when not given. With ``frames_out`` the
    front camera's frames (every ``frame_every`` steps, 320 x 240 RGB) are appended to it.
    """
    if condition not in CONDITIONS:
        raise ConfigurationError(f"unknown condition {condition!r}; conditions: {CONDITIONS}")
    if frames_out is None:
        env = gym.make("Glovebox-v0", task=task)
    else:
        env = gym.make("Glovebox-v0", task=task, render_mode="rgb_array", width=320, height=240)
    core = env.unwrapped
    assert isinstance(core, GloveboxEnv)
    observation, info = env.reset(seed=seed)
    operator = AssistedOperator(persona=persona, env=core, task=task, rng=np.random.default_rng(seed))
    source: IntentSource | None = None
    if condition == "intent":
        if intent is None:
            raise ConfigurationError("the intent condition needs an intent model")
        source = intent
    elif condition == "oracle":
        names = intent.task_names if intent is not None else (task,)
        source = OracleSource(task_names=names, task=task)
    arbiter = completer = None
    if source is not None:
        source.reset()
        arbiter = Arbiter(task_names=source.task_names, params=arbiter_params or ArbiterParams(), dt_s=core.dt)
        completer = TaskCompleter(kinematics or ArmKinematics(core.physics))
    params = core.master_params
    dt = core.dt
    handle_previous = observation["master_pose"].copy()
    path = rotation = clutched = active = work = 0.0
    latency = math.nan
    engagements = wrong = overrides = contact_events = 0
    peak_contact = 0.0
    in_contact = False
    action = np.zeros(9)
    probabilities = None if source is None else source.update(observation["joint_state"])
    assist_task: str | None = None
    for step in range(round(limit_s / dt)):
        if frames_out is not None and step % frame_every == 0:
            frames_out.append(np.asarray(env.render()))
        if arbiter is not None and completer is not None and probabilities is not None:
            decision = arbiter.update(
                probabilities,
                operator_velocity_world_m_s=hand_velocity_world(
                    action, max_handle_speed_m_s=params.max_handle_speed_m_s, motion_scale=params.motion_scale
                ),
                assist_heading_world_m=completer.heading_world_m(core),
                assist_done=completer.finished or completer.failure is not None,
            )
            if decision.event is ArbiterEvent.ENGAGE:
                engagements += 1
                if decision.task != task:
                    wrong += 1
                elif math.isnan(latency):
                    latency = float(info["time_s"])
                try:
                    completer.start(core, str(decision.task))
                except UnreachablePlanError:
                    completer.failure = "unreachable plan"
            elif decision.event is ArbiterEvent.OVERRIDE:
                overrides += 1
            elif decision.event is ArbiterEvent.RELEASE:
                core.reanchor_operator()
            if decision.blend_weight > 0.0 and completer.legs:
                core.set_assist(
                    completer.command(
                        core,
                        blend_weight=decision.blend_weight,
                        contact_force_n=float(info["max_unsafe_contact_force_n"]),
                    )
                )
            else:
                core.set_assist(None)
            assist_task = decision.task if arbiter.engaged else None
        action = operator.act(observation, assist_task=assist_task)
        observation, _, terminated, truncated, info = env.step(action)
        if source is not None:
            probabilities = source.update(observation["joint_state"])
        handle = observation["master_pose"]
        path += float(np.linalg.norm(handle[:3] - handle_previous[:3]))
        rotation += _angle(handle[3:], handle_previous[3:])
        handle_previous = handle.copy()
        if info["clutch_engaged"]:
            clutched += dt
        moving = bool(np.any(action[:6] != 0.0)) or action[6] > 0.0
        if moving:
            active += dt
            # Work against the rendered force: hand velocity opposite the force on the handle.
            hand_velocity = np.clip(action[:3], -1.0, 1.0) * params.max_handle_speed_m_s
            work += max(0.0, -float(observation["feedback_wrench"][:3] @ hand_velocity)) * dt
        force = float(info["max_unsafe_contact_force_n"])
        peak_contact = max(peak_contact, force)
        touching = int(info["unsafe_contact_count"]) > 0
        contact_events += int(touching and not in_contact)
        in_contact = touching
        if terminated or truncated:
            break
    env.close()
    return EpisodeMetrics(
        task=task,
        persona=persona.name,
        condition=condition,
        seed=seed,
        success=bool(info["success"]),
        completion_time_s=float(info["time_s"]),
        master_path_m=path,
        master_rotation_rad=rotation,
        clutch_count=int(info["clutch_count"]),
        clutched_time_s=clutched,
        active_time_s=active,
        work_against_feedback_j=work,
        takeover_latency_s=latency,
        engagements=engagements,
        wrong_takeovers=wrong,
        overrides=overrides,
        peak_contact_force_n=peak_contact,
        contact_events=contact_events,
        survey_coverage=float(info.get("survey_coverage", math.nan)),
        hotspot_error_m=float(info.get("hotspot_error_m", math.nan)),
    )
