"""Dataset generation: simulated trials recorded as one CSV per trial plus a manifest.

Presets after the paper's data sets:

* ``data1``: autonomous pre-planned execution of tasks 1-6 with small randomisation (the task
  plans followed through the assist channel, no operator), recording the paper's data-1
  channels: end-effector pose, wrist force-torque, joint torques and finger positions;
* ``data2``: one operator (persona "steady"), tasks 1-6 in succession, 20 trials by default;
  each task's stretch of a trial becomes its own file;
* ``data3``: the grid survey by the six named operators, 4 trials each by default.

data2 and data3 record the 24 joint channels (position, velocity, effort of the 7 arm joints
and the gripper) at 100 Hz. Files are named ``task{label}_trial{NN}.csv`` (data3:
``task7_{persona}_trial{NN}.csv``) with a ``time_s`` column first. ``manifest.csv`` lists
label, task, persona, seed, duration, success, clutch count, the simulation's fidelity
(:data:`~glovebox_env.fidelity.FIDELITIES`) and the operators' variability level
(:mod:`~glovebox_env.operators.variability`) per file. Every file is written to a temporary name
and renamed into place, so an interrupted run leaves only complete files; a rerun skips trials
already in the manifest, and refuses to add trials of another fidelity to a folder.
"""

from __future__ import annotations

import csv
import io
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import cast

import gymnasium as gym
import numpy as np

from glovebox_env import MAX_EPISODE_STEPS
from glovebox_env.action_layout import resting_action
from glovebox_env.datasets.manifest import MANIFEST, read_manifest, write_atomic, write_manifest
from glovebox_env.env import GloveboxEnv
from glovebox_env.episode import Driver, Episode, EpisodeHook
from glovebox_env.errors import ConfigurationError
from glovebox_env.fidelity import fidelity_named
from glovebox_env.haptics.assist_channel import AssistCommand
from glovebox_env.operators import NAMED_PERSONAS, HumanOperator, Persona, sample_persona
from glovebox_env.operators.variability import DEFAULT_VARIABILITY, trial_habits, variability_name
from glovebox_env.sim.physics import JOINT_STATE_CHANNELS
from glovebox_env.tasks import TASK_CLASSES
from glovebox_env.tasks.plans import Waypoint
from glovebox_env.tasks.registry import SEQUENCE_TASKS
from scaleout import Backend, run_jobs

PRESETS = ("data1", "data2", "data3", "operators", "sampled")
DEFAULT_TRIALS = {"data1": 20, "data2": 20, "data3": 4, "operators": 3, "sampled": 12}
#: Persona ``sampledNN`` is drawn with seed SAMPLED_PERSONA_SEED + NN (the validation operators
#: of the arbiter's tuning use another seed, so the two never coincide).
SAMPLED_PERSONA_SEED = 5000
DATA1_CHANNELS: tuple[str, ...] = (
    *(f"ee_{name}" for name in ("x", "y", "z", "qw", "qx", "qy", "qz")),
    *(f"wrist_{name}" for name in ("fx", "fy", "fz", "tx", "ty", "tz")),
    *(f"joint_{index}_torque" for index in range(1, 8)),
    "finger_left_position",
    "finger_right_position",
)


@dataclass(frozen=True)
class TrialSpec:
    """One trial to simulate: a preset, a trial number, the seed it runs with, its fidelity and variability.

    ``variability`` is a level's name or number (:func:`~glovebox_env.operators.variability.variability_level`);
    the trial number counts the person's practice over the series.
    """

    preset: str
    trial: int
    seed: int
    persona: str
    task: str
    fidelity: str = "reference"
    variability: str = DEFAULT_VARIABILITY


@dataclass(frozen=True)
class RecordedFile:
    """A file a trial produced (a CSV) and its manifest row."""

    name: str
    channels: tuple[str, ...]
    rows: np.ndarray
    manifest: dict[str, object]


def recorded_trial(
    *,
    name: str,
    task: str,
    channels: tuple[str, ...],
    rows: np.ndarray,
    persona: str,
    seed: int,
    success: bool,
    clutch_count: int,
    fidelity: str,
    variability: str,
    recoveries: int,
    partial: bool = False,
) -> RecordedFile:
    """One recorded task as a file and its manifest row (:mod:`~glovebox_env.datasets.manifest`).

    ``rows`` (N, 1 + C): ``time_s`` [s], then the ``channels``; the label comes from the task, the
    duration from the first and last times.
    """
    return RecordedFile(
        name=name,
        channels=("time_s", *channels),
        rows=rows,
        manifest={
            "label": TASK_CLASSES[task].label,
            "task": task,
            "persona": persona,
            "seed": seed,
            "duration_s": round(float(rows[-1, 0] - rows[0, 0]), 3),
            "success": success,
            "clutch_count": clutch_count,
            "fidelity": fidelity,
            "variability": variability,
            "recoveries": recoveries,
            "partial": partial,
        },
    )


def persona_named(name: str) -> Persona:
    """A named persona, or ``sampledNN``: the NN-th persona drawn from the persona distribution."""
    if name in NAMED_PERSONAS:
        return NAMED_PERSONAS[name]
    if name.startswith("sampled") and name[len("sampled") :].isdigit():
        index = int(name[len("sampled") :])
        return sample_persona(np.random.default_rng(SAMPLED_PERSONA_SEED + index), name=name)
    raise ConfigurationError(f"unknown persona {name!r}; named personas: {sorted(NAMED_PERSONAS)}, or sampledNN")


def trial_specs(
    preset: str, *, trials: int, seed: int, fidelity: str = "reference", variability: str = DEFAULT_VARIABILITY
) -> list[TrialSpec]:
    """The trials a preset asks for, in a fixed order (seeds ``seed``, ``seed + 1``, ...)."""
    fidelity_named(fidelity)  # names an unknown fidelity before anything runs
    variability = variability_name(variability)  # and an unknown or out-of-range level
    if preset not in PRESETS:
        raise ConfigurationError(f"unknown preset {preset!r}; valid presets: {list(PRESETS)}")
    if trials < 1:
        raise ConfigurationError(f"trials must be at least 1, got {trials}")
    specs = []
    if preset == "data3":
        for persona_index, persona in enumerate(sorted(NAMED_PERSONAS)):
            for trial in range(1, trials + 1):
                specs.append(TrialSpec(preset, trial, seed + 1000 * persona_index + trial, persona, "grid_survey"))
    elif preset == "operators":
        # Every task by every named operator, each from its own sampled start state: the set for
        # leave-one-operator-out evaluation and held-out operators.
        for persona_index, persona in enumerate(sorted(NAMED_PERSONAS)):
            for task, task_class in TASK_CLASSES.items():
                if task_class.label < 1:  # sequence, free teleoperation
                    continue
                for trial in range(1, trials + 1):
                    seed_offset = 1000 * persona_index + 100 * task_class.label + trial
                    specs.append(TrialSpec(preset, trial, seed + seed_offset, persona, task))
    elif preset == "sampled":
        # ``trials`` operators drawn from the persona distribution, each doing every task once:
        # operator variety for training, beyond the named personas.
        for index in range(1, trials + 1):
            for task, task_class in TASK_CLASSES.items():
                if task_class.label >= 1:
                    specs.append(
                        TrialSpec(preset, 1, seed + 100 * index + task_class.label, f"sampled{index:02d}", task)
                    )
    elif preset == "data2":
        specs = [TrialSpec(preset, trial, seed + trial, "steady", "sequence") for trial in range(1, trials + 1)]
    else:
        for task in SEQUENCE_TASKS:
            label = TASK_CLASSES[task].label
            specs.extend(
                TrialSpec(preset, trial, seed + 100 * label + trial, "none", task) for trial in range(1, trials + 1)
            )
    # Data 1 has no operator: nothing in it varies, whatever the level asked for.
    variability = "low" if preset == "data1" else variability
    return [replace(spec, fidelity=fidelity, variability=variability) for spec in specs]


def _file_name(spec: TrialSpec, task: str) -> str:
    label = TASK_CLASSES[task].label
    if spec.preset in ("data3", "operators", "sampled"):
        return f"task{label}_{spec.persona}_trial{spec.trial:02d}.csv"
    return f"task{label}_trial{spec.trial:02d}.csv"


#: Seconds between rewrites of the manifest while trials come in (and once at the end); a run
#: killed outright re-simulates at most the trials of the last interval, whose files it overwrites.
MANIFEST_INTERVAL_S = 1.0
#: Env steps a data-1 waypoint may take before the next is commanded (10 s at 100 Hz).
WAYPOINT_TIMEOUT_STEPS = 1000


class _PlanFollower(EpisodeHook):
    """Drives the arm through a plan on the assist channel alone (data 1's autonomous runs).

    Each waypoint is commanded once; the next follows once the TCP has been within the
    waypoint's tolerance for more steps than its dwell lasts (counted, not necessarily in a
    row), or after :data:`WAYPOINT_TIMEOUT_STEPS`. The episode stops after the last waypoint.
    """

    def __init__(self, plan: list[Waypoint]) -> None:
        self.plan = plan
        self.index = -1
        self.command: AssistCommand | None = None
        self._steps = self._settled = 0

    def on_start(self, episode: Episode) -> None:
        self._advance(episode)

    def after_step(self, episode: Episode) -> None:
        assert self.command is not None
        waypoint = self.plan[self.index]
        self._steps += 1
        tcp_m = episode.observation["ee_pose"][:3]
        if np.linalg.norm(tcp_m - self.command.target_position_world_m) < waypoint.tolerance_m:
            self._settled += 1
            if self._settled > round(waypoint.dwell_s / episode.core.dt):
                self._advance(episode)
                return
        if self._steps >= WAYPOINT_TIMEOUT_STEPS:
            self._advance(episode)

    def _advance(self, episode: Episode) -> None:
        self.index += 1
        self._steps = self._settled = 0
        if self.index >= len(self.plan):
            episode.stop("plan done")
            return
        waypoint = self.plan[self.index]
        self.command = AssistCommand(
            blend_weight=1.0,
            target_position_world_m=np.asarray(waypoint.position_world_m),
            target_quat_world=np.asarray(waypoint.quat_world),
            gripper_closure=waypoint.gripper_closure,
        )
        episode.core.set_assist(self.command)


class _GivenUp(EpisodeHook):
    """A varied operator who has done all it planned without the task done stops the recording.

    It stops ``delay_s`` later (the reach for the record button); the regular operator (level
    ``low``) waits out the episode's time limit instead, as the regression recordings have it.
    """

    def __init__(self, operators: list[HumanOperator], delay_s: float) -> None:
        self.operators = operators
        self.delay_s = delay_s
        self._idle_steps = 0

    def before_step(self, episode: Episode) -> None:
        if not self.operators[-1].done:
            self._idle_steps = 0
            return
        self._idle_steps += 1
        if self._idle_steps * episode.core.dt >= self.delay_s:
            episode.stop("the operator gave up")


class _Recorder(EpisodeHook):
    """One row per frame (the start state's, then each step's), cut into one segment per task.

    With ``next_operator`` a sequence is cut where a task succeeds, and the operator for the
    next task is planned afresh from the scene there; without it the trial is one segment.
    """

    def __init__(
        self,
        row: Callable[[dict[str, np.ndarray], float], np.ndarray],
        next_operator: Callable[[], Driver] | None = None,
    ) -> None:
        #: Recovery events (see :data:`~glovebox_env.operators.human_operator.EVENTS`) per segment.
        self.events: list[dict[str, int]] = []
        self.row = row
        self.next_operator = next_operator
        self.segments: list[tuple[str, list[np.ndarray], dict]] = []
        self.current = ""
        self.rows: list[np.ndarray] = []
        self.start_clutch = 0

    def on_start(self, episode: Episode) -> None:
        self.current = episode.info["task"]
        self.rows = [self.row(episode.observation, episode.info["time_s"])]
        self.start_clutch = 0

    def after_step(self, episode: Episode) -> None:
        info = episode.info
        self.rows.append(self.row(episode.observation, info["time_s"]))
        if self.next_operator is not None and info.get("task_success") and not episode.terminated:
            # One task of the sequence is done: close its file, plan the next from here.
            self.segments.append((self.current, self.rows, {**info, "clutch_since": self.start_clutch}))
            self.current, self.rows, self.start_clutch = episode.core.task.active_name, [], info["clutch_count"]
            episode.driver = self.next_operator()

    def hold_on(self, episode: Episode, duration_s: float) -> None:
        """Record ``duration_s`` more with the driver at rest: the person reaching to stop the recording.

        The episode is over (the task done); its final ``info`` stays the one the manifest reads.
        """
        observation = episode.observation
        for _ in range(round(duration_s / episode.core.dt)):
            observation, _, _, _, info = episode.env.step(episode.driver(observation))
            self.rows.append(self.row(observation, info["time_s"]))

    def finish(self, info: dict) -> list[tuple[str, list[np.ndarray], dict]]:
        """The segments, the last one closed with the episode's final ``info``."""
        return [*self.segments, (self.current, self.rows, {**info, "clutch_since": self.start_clutch})]


#: The events that a person's error and its recovery leave in a trial (the manifest's ``recoveries``).
RECOVERY_EVENTS = ("overshoot", "bump", "early_closure", "slip", "regrasp", "rim_back_off")


def recoveries(events: dict[str, int]) -> int:
    """Errors recovered from in one recorded task: overshoots, bumps, early closures, slips, re-grasps, back-offs from a rim."""
    return sum(events.get(name, 0) for name in RECOVERY_EVENTS)


def run_trial(spec: TrialSpec, hooks: Sequence[EpisodeHook] = ()) -> list[RecordedFile]:
    """Simulate one trial; the files it yields (several for a data-2 sequence).

    ``hooks`` also watch the episode, after the recorder (the realism report's meter).
    """
    # The env is this package's own, checked by its tests: no passive checker layer on every step.
    # A sequence gets the time limit of each of its tasks (a varied operator takes longer than one
    # task's limit over all six).
    steps = MAX_EPISODE_STEPS * len(SEQUENCE_TASKS) if spec.task == "sequence" else MAX_EPISODE_STEPS
    env = gym.make(
        "Glovebox-v0",
        task=spec.task,
        disable_env_checker=True,
        max_episode_steps=steps,
        **fidelity_named(spec.fidelity).env_kwargs(),
    )
    core = cast(GloveboxEnv, env.unwrapped)
    observation, info = env.reset(seed=spec.seed)
    rng = np.random.default_rng(spec.seed)
    channels = DATA1_CHANNELS if spec.preset == "data1" else JOINT_STATE_CHANNELS

    def row(obs: dict[str, np.ndarray], time_s: float) -> np.ndarray:
        if spec.preset == "data1":
            fingers = core.physics.data.qpos[[core.physics.gripper_qpos_index, core.physics.gripper_qpos_index + 1]]
            values = np.concatenate((obs["ee_pose"], obs["wrist_wrench"], obs["joint_state"][16:23], fingers))
        else:
            values = obs["joint_state"]
        return np.concatenate(([time_s], values))

    if spec.preset == "data1":
        idle = resting_action()
        recorder = _Recorder(row)
        data1_hooks = [recorder, _PlanFollower(core.task.nominal_plan(core.physics)), *hooks]
        episode = Episode(env, observation=observation, info=info, driver=lambda _: idle, hooks=data1_hooks)
    else:
        persona = persona_named(spec.persona)
        habits, habit_rng = trial_habits(spec.variability, persona=spec.persona, seed=spec.seed, trial=spec.trial)
        operators: list[HumanOperator] = []

        def operator() -> Driver:
            later = bool(operators)
            if habits is None:
                pause_s = 0.0
            else:  # the recording's onset before the first task, a thought before each later one
                pause_s = habits.think_s * float(habit_rng.uniform(0.5, 1.5)) if later else habits.onset_s
            person = HumanOperator.for_env(
                core, persona=persona, rng=rng, habits=habits, habit_rng=habit_rng, start_pause_s=pause_s, park=later
            )
            if operators:
                recorder.events.append(operators[-1].events)
            operators.append(person)
            return person.act

        recorder = _Recorder(row, operator)
        stop = [] if habits is None else [_GivenUp(operators, habits.end_s)]
        episode = Episode(env, observation=observation, info=info, driver=operator(), hooks=[recorder, *stop, *hooks])
    episode.run()
    if spec.preset != "data1" and habits is not None and episode.terminated:
        recorder.hold_on(episode, habits.end_s)
    env.close()
    segments = recorder.finish(episode.info)
    if spec.preset != "data1":
        recorder.events.append(operators[-1].events)

    files = []
    for index, (task, task_rows, end_info) in enumerate(segments):
        if not task_rows:
            continue
        events = recorder.events[index] if index < len(recorder.events) else {}
        files.append(
            recorded_trial(
                name=_file_name(spec, task),
                task=task,
                channels=channels,
                rows=np.asarray(task_rows),
                persona=spec.persona,
                seed=spec.seed,
                success=bool(end_info.get("task_success", end_info.get("success", False))),
                clutch_count=int(end_info["clutch_count"]) - int(end_info.get("clutch_since", 0)),
                fidelity=spec.fidelity,
                variability=spec.variability,
                recoveries=recoveries(events),
            )
        )
    return files


def recording_text(recorded: RecordedFile) -> str:
    """A trial file's CSV text: the channels' header, then the rows rounded to 6 decimals."""
    stream = io.StringIO(newline="")
    writer = csv.writer(stream)
    writer.writerow(recorded.channels)
    writer.writerows(np.round(recorded.rows, 6).tolist())
    return stream.getvalue()


def write_recording(directory: Path, recorded: RecordedFile) -> Path:
    """Write one trial file atomically; returns its path."""
    path = directory / recorded.name
    text = recording_text(recorded)
    write_atomic(path, lambda stream: stream.write(text))
    return path


@dataclass(frozen=True)
class FormattedFile:
    """A trial's file as a worker hands it back: its name, CSV text and manifest row."""

    name: str
    text: str
    manifest: dict[str, object]


def generate_trial(spec: TrialSpec) -> list[FormattedFile]:
    """One job of :func:`generate`: the trial's files, formatted in the worker, not by the driver."""
    return [FormattedFile(file.name, recording_text(file), file.manifest) for file in run_trial(spec)]


def _check_same_trials(existing: list[dict[str, str]], specs: list[TrialSpec], *, path: Path) -> None:
    """Refuse to resume into a folder whose trials are not the ones ``specs`` would write.

    File names alone do not tell the presets apart (data 1 and data 2 both write
    ``task1_trial01.csv``), nor runs with another ``--seed``: every recorded trial this run would
    keep must have the task, operator and seed its spec asks for.
    """
    expected: dict[str, tuple[str, str, str]] = {}
    for spec in specs:
        for task in SEQUENCE_TASKS if spec.task == "sequence" else (spec.task,):
            expected[_file_name(spec, task)] = (task, spec.persona, str(spec.seed))
    for row in existing:
        wanted = expected.get(row["file"])
        found = (row["task"], row["persona"], row["seed"])
        if wanted is not None and found != wanted:
            raise ConfigurationError(
                f"{path} records {row['file']} as task {found[0]}, persona {found[1]}, seed {found[2]}, but this "
                f"{specs[0].preset} run would write it as task {wanted[0]}, persona {wanted[1]}, seed {wanted[2]} "
                "(another preset or --seed?); generate into another folder"
            )


def _trial_files(spec: TrialSpec) -> set[str]:
    tasks = SEQUENCE_TASKS if spec.task == "sequence" else (spec.task,)
    return {_file_name(spec, task) for task in tasks}


def generate(
    *,
    preset: str,
    out: Path,
    trials: int | None = None,
    seed: int = 0,
    workers: int = 1,
    fidelity: str = "reference",
    variability: str = DEFAULT_VARIABILITY,
    progress: bool = True,
    backend: str = "local",
    ray_address: str | None = None,
) -> list[dict[str, str]]:
    """Simulate a preset into ``out`` (resuming what is there); returns the manifest rows.

    The trials run on ``backend`` (:data:`scaleout.BACKENDS`) with ``workers`` processes or Ray
    CPUs (``ray_address``: a cluster to join); each trial's files come back to this process,
    which writes them atomically as each trial ends, and the manifest at most every
    :data:`MANIFEST_INTERVAL_S` and once at the end (Ctrl-C and failures included). Trials that
    raise are listed in :class:`scaleout.JobsFailedError` once the others are written.

    ``fidelity`` names the simulation's fidelity (:data:`~glovebox_env.fidelity.FIDELITIES`),
    ``variability`` the operators' level (``low``, ``realistic``, ``high`` or a number, see
    :mod:`~glovebox_env.operators.variability`); a folder holds one of each, so resuming with
    another is refused before anything is written.
    """
    specs = trial_specs(
        preset,
        trials=DEFAULT_TRIALS[preset] if trials is None else trials,
        seed=seed,
        fidelity=fidelity,
        variability=variability,
    )
    level = specs[0].variability
    if workers < 1:
        raise ConfigurationError(f"workers must be at least 1, got {workers}")
    runner = Backend(backend, workers=workers, address=ray_address)
    runner.check_available()
    existing = read_manifest(out) if out.is_dir() else []
    other = sorted({row["fidelity"] for row in existing} - {fidelity})
    if other:
        raise ConfigurationError(
            f"{out / MANIFEST} holds trials simulated at fidelity {other}; "
            f"generate fidelity {fidelity!r} into another folder"
        )
    _check_same_trials(existing, specs, path=out / MANIFEST)
    other = sorted({row["variability"] for row in existing} - {level})
    if other:
        raise ConfigurationError(
            f"{out / MANIFEST} holds trials of operators at variability {other}; "
            f"generate variability {level!r} into another folder"
        )
    out.mkdir(parents=True, exist_ok=True)
    for stale in out.glob(".*.tmp"):  # left by an interrupted run
        stale.unlink()
    manifest: list[dict[str, object]] = [dict(row) for row in existing]
    done = {str(row["file"]) for row in manifest if (out / str(row["file"])).exists()}
    manifest = [row for row in manifest if str(row["file"]) in done]
    todo = [spec for spec in specs if not _trial_files(spec) <= done]

    rows = {str(row["file"]): row for row in manifest}
    last_written = -math.inf

    def keep(_: int, files: list[FormattedFile]) -> None:
        nonlocal last_written
        for formatted in files:
            write_atomic(out / formatted.name, lambda stream, text=formatted.text: stream.write(text))
            rows[formatted.name] = {"file": formatted.name, **formatted.manifest}
        # Rewriting a 10,000-row manifest per trial would cost more than the trials on a cluster.
        if time.monotonic() - last_written >= MANIFEST_INTERVAL_S:
            write_manifest(out, list(rows.values()))
            last_written = time.monotonic()

    try:
        run_jobs(
            generate_trial,
            todo,
            keep,
            backend=runner,
            desc=f"generate {preset}",
            unit="trial",
            progress=progress,
            done_before=len(specs) - len(todo),
            describe=lambda spec: f"trial {spec.task} {spec.persona} seed {spec.seed}",
        )
    finally:  # Ctrl-C and failed trials too: the manifest names every file written
        write_manifest(out, list(rows.values()))
    return read_manifest(out)
