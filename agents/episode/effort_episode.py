"""One episode of the operator-effort study: a simulated operator, optionally an assist, metrics.

Conditions: ``unassisted`` (teleoperation alone), ``intent`` (the online recogniser drives the
arbiter, which engages the completer), ``belief`` (the same, with the motion the probable tasks
share driven before one task wins, :mod:`agents.autocomplete.belief_assist`) and ``oracle`` (the
arbiter is fed the true task with certainty: the upper bound of autocompletion). The same
arbiter, completer and operator model serve every assisted condition, so they differ only in
what the arbiter is told and in the belief's shared motion.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Protocol

import gymnasium as gym
import numpy as np

import glovebox_env  # noqa: F401  (registers Glovebox-v0)
from agents.autocomplete.arbiter import ArbiterParams
from agents.autocomplete.belief_assist import BeliefAssist, BeliefParams
from agents.autocomplete.kinematics import ArmKinematics
from agents.autocomplete.rule_assist import RuleAssist
from agents.episode.assisted_operator import AssistedOperator
from agents.episode.effort_meter import EffortMeter
from agents.episode.hooks import AssistHook, FrameHook, IntentSource, MeterHook, OracleSource, RecognizerHook
from glovebox_env.env import GloveboxEnv
from glovebox_env.episode import Episode, EpisodeHook
from glovebox_env.errors import ConfigurationError
from glovebox_env.fidelity import fidelity_named
from glovebox_env.haptics.force_rendering import FeedbackGains
from glovebox_env.operators.persona import Persona
from glovebox_env.operators.variability import trial_habits

#: The rule-based study's conditions; ``learned`` (a trained assist, :mod:`agents.learned.policy`)
#: joins them where a policy is given.
STUDY_CONDITIONS = ("unassisted", "intent", "belief", "oracle")
CONDITIONS = (*STUDY_CONDITIONS, "learned")
#: Longest study episode [s]: unassisted tasks take 5-40 s.
EPISODE_LIMIT_S = 90.0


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
    variability: str = "low",
    belief_params: BeliefParams | None = None,
    feedback_gains: FeedbackGains | None = None,
    fidelity: str = "reference",
    watchers: Sequence[EpisodeHook] = (),
) -> EpisodeMetrics:
    """Run one episode.

    ``intent`` is required for the ``intent`` condition (and gives the class names for
    ``oracle``); ``kinematics`` is built from the env when not given. With ``frames_out`` the
    front camera's frames (every ``frame_every`` steps, 320 x 240 RGB) are appended to it.
    ``variability``: the operator's level (:mod:`glovebox_env.operators.variability`); the
    episode is the person's first trial of the task, and its habits depend on ``seed`` alone,
    so every condition meets the same person. ``belief_params``: the belief condition's
    shared-motion thresholds (default :class:`~agents.autocomplete.belief_assist.BeliefParams`);
    ``feedback_gains``: the master's force rendering (default: the env's; an ablation sets the
    assist's guidance spring to zero); ``fidelity``: the simulation's (a key of
    :data:`~glovebox_env.fidelity.FIDELITIES`; the study runs at ``reference``, another only to
    measure what a fidelity changes); ``watchers``: hooks that also read the episode, after the
    meter (a device-stream recorder).
    """
    if condition not in STUDY_CONDITIONS:
        raise ConfigurationError(
            f"run_episode runs {STUDY_CONDITIONS}, got {condition!r} (learned: agents.learned.policy.run_learned_episode)"
        )
    simulation = fidelity_named(fidelity).env_kwargs()
    if frames_out is None:
        env = gym.make("Glovebox-v0", task=task, feedback_gains=feedback_gains, **simulation)
    else:
        env = gym.make(
            "Glovebox-v0",
            task=task,
            feedback_gains=feedback_gains,
            render_mode="rgb_array",
            width=320,
            height=240,
            **simulation,
        )
    core = env.unwrapped
    assert isinstance(core, GloveboxEnv)
    observation, info = env.reset(seed=seed)
    habits, habit_rng = trial_habits(variability, persona=persona.name, seed=seed, trial=1)
    operator = AssistedOperator(
        persona=persona,
        env=core,
        task=task,
        rng=np.random.default_rng(seed),
        habits=habits,
        habit_rng=habit_rng,
        start_pause_s=0.0 if habits is None else habits.onset_s,
    )
    source: IntentSource | None = None
    if condition in ("intent", "belief"):
        if intent is None:
            raise ConfigurationError(f"the {condition} condition needs an intent model")
        source = intent
    elif condition == "oracle":
        names = intent.task_names if intent is not None else (task,)
        source = OracleSource(task_names=names, task=task)
    hooks: list[EpisodeHook] = [] if frames_out is None else [FrameHook(frames_out, every=frame_every)]
    assist: RuleAssist | BeliefAssist | None = None
    if source is not None:
        arm = kinematics or ArmKinematics(core.physics)
        rule = arbiter_params or ArbiterParams()
        if condition == "belief":
            assist = BeliefAssist(
                task_names=source.task_names,
                kinematics=arm,
                arbiter_params=rule,
                dt_s=core.dt,
                belief_params=belief_params,
            )
        else:
            assist = RuleAssist(task_names=source.task_names, kinematics=arm, arbiter_params=rule, dt_s=core.dt)
        assist.reset(true_task=task)
        recognizer = RecognizerHook(source)
        hooks += [recognizer, AssistHook(assist, recognizer)]
    meter = MeterHook()
    hooks += [meter, *watchers]

    def act(observation: dict[str, np.ndarray]) -> np.ndarray:
        if assist is None:
            return operator.act(observation, assist_task=None)
        return operator.act(observation, assist_task=assist.assist_task, shared_tasks=assist.shared_tasks)

    episode = Episode(env, observation=observation, info=info, driver=act, hooks=hooks)
    episode.run(round(limit_s / core.dt))
    info = episode.info
    assert meter.meter is not None
    env.close()
    return episode_metrics(
        task=task, persona=persona.name, condition=condition, seed=seed, info=info, meter=meter.meter, assist=assist
    )


class AssistCounters(Protocol):
    """What an assist counted over an episode (see :class:`~agents.autocomplete.rule_assist.RuleAssist`)."""

    @property
    def engagements(self) -> int: ...

    @property
    def wrong_takeovers(self) -> int: ...

    @property
    def overrides(self) -> int: ...

    @property
    def takeover_latency_s(self) -> float: ...


def episode_metrics(
    *,
    task: str,
    persona: str,
    condition: str,
    seed: int,
    info: dict,
    meter: EffortMeter,
    assist: AssistCounters | None,
) -> EpisodeMetrics:
    """The metrics of a finished episode from its last ``info``, its meter and its assist."""
    return EpisodeMetrics(
        task=task,
        persona=persona,
        condition=condition,
        seed=seed,
        success=bool(info["success"]),
        completion_time_s=float(info["time_s"]),
        master_path_m=meter.path_m,
        master_rotation_rad=meter.rotation_rad,
        clutch_count=int(info["clutch_count"]),
        clutched_time_s=meter.clutched_s,
        active_time_s=meter.active_s,
        work_against_feedback_j=meter.work_j,
        takeover_latency_s=math.nan if assist is None else assist.takeover_latency_s,
        engagements=0 if assist is None else assist.engagements,
        wrong_takeovers=0 if assist is None else assist.wrong_takeovers,
        overrides=0 if assist is None else assist.overrides,
        peak_contact_force_n=meter.peak_contact_force_n,
        contact_events=meter.contact_events,
        survey_coverage=float(info.get("survey_coverage", math.nan)),
        hotspot_error_m=float(info.get("hotspot_error_m", math.nan)),
    )
