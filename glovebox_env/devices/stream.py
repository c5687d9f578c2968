"""Device streams: a person's (or a script's) samples over time, written to and replayed from CSV.

A stream file is a CSV with a ``time_s`` column [s, from the trial's start], then either the
six motion columns (:data:`MOTION_COLUMNS`, fractions of top speed and rate: a deflection
device) or the seven pose columns (:data:`POSE_COLUMNS`, m and quaternion: a haptic master),
then ``clutch``, ``gripper_closure`` and ``deadman`` (0/1, 0..1, 0/1). ``glovebox teleop
--record`` keeps the stream of every trial beside its recording, ``--device replay --stream
FILE`` drives the teleop loop from one, and ``examples/udp_replay_client.py`` sends one over
the UDP bridge.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

import gymnasium as gym
import numpy as np

from glovebox_env.datasets.manifest import write_atomic
from glovebox_env.devices.protocol import MasterSample, motion_sample
from glovebox_env.episode import Episode, EpisodeHook
from glovebox_env.errors import ConfigurationError
from glovebox_env.operators import NAMED_PERSONAS, HumanOperator

MOTION_COLUMNS = ("vx", "vy", "vz", "wx", "wy", "wz")
POSE_COLUMNS = ("x_m", "y_m", "z_m", "qw", "qx", "qy", "qz")
BUTTON_COLUMNS = ("clutch", "gripper_closure", "deadman")


def write_stream(path: Path, times_s: Sequence[float], samples: Sequence[MasterSample]) -> None:
    """Write a stream atomically; every sample must carry the same kind (motion or pose)."""
    if len(times_s) != len(samples):
        raise ConfigurationError(f"{len(times_s)} times for {len(samples)} samples")
    if not samples:
        raise ConfigurationError(f"{path}: an empty stream")
    pose = samples[0].pose_master is not None
    if any((sample.pose_master is not None) != pose for sample in samples):
        raise ConfigurationError(f"{path}: a stream holds either motion or pose samples, not both")
    columns = ("time_s", *(POSE_COLUMNS if pose else MOTION_COLUMNS), *BUTTON_COLUMNS)

    def write(handle: object) -> None:
        writer = csv.writer(handle)  # type: ignore[arg-type]
        writer.writerow(columns)
        for time_s, sample in zip(times_s, samples, strict=True):
            values = sample.pose_master if pose else sample.motion
            assert values is not None
            # Every digit of a float64: a replayed stream gives the same actions, bit for bit.
            writer.writerow(
                [
                    repr(float(time_s)),
                    *(repr(float(value)) for value in values),
                    int(sample.clutch),
                    repr(sample.gripper_closure),
                    int(sample.deadman),
                ]
            )

    write_atomic(path, write)


def read_stream(path: Path) -> tuple[np.ndarray, list[MasterSample]]:
    """The times (N,) [s] and samples of a stream file; a ConfigurationError naming the file and line otherwise."""
    path = Path(path)
    if not path.is_file():
        raise ConfigurationError(f"{path}: no such stream file")
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            rows = list(csv.reader(handle))
    except UnicodeDecodeError as error:
        raise ConfigurationError(f"{path} is not UTF-8 text: {error}") from None
    if not rows:
        raise ConfigurationError(f"{path}: an empty file, not a device stream")
    header = tuple(rows[0])
    if header == ("time_s", *MOTION_COLUMNS, *BUTTON_COLUMNS):
        pose = False
    elif header == ("time_s", *POSE_COLUMNS, *BUTTON_COLUMNS):
        pose = True
    else:
        raise ConfigurationError(f"{path} is not a device stream (columns {list(header)})")
    times: list[float] = []
    samples: list[MasterSample] = []
    width = 7 if pose else 6
    for line, row in enumerate(rows[1:], start=2):
        try:
            if len(row) != len(header):
                raise ValueError(f"{len(row)} fields for {len(header)} columns")
            values = [float(value) for value in row]
            body = np.array(values[1 : 1 + width])
            clutch, closure, deadman = values[1 + width :]
            sample = MasterSample(
                clutch=clutch > 0.5,
                gripper_closure=closure,
                deadman=deadman > 0.5,
                motion=None if pose else body,
                pose_master=body if pose else None,
            )
        except ValueError as error:  # a ConfigurationError is one
            raise ConfigurationError(f"{path}, line {line}: {error}") from None
        if times and values[0] < times[-1]:
            raise ConfigurationError(f"{path}, line {line}: time {values[0]} s runs backwards")
        times.append(values[0])
        samples.append(sample)
    if not samples:
        raise ConfigurationError(f"{path}: a stream with no samples")
    return np.asarray(times), samples


class StreamDevice:
    """Replays a stream in-process: each poll gets the latest sample at or before its time.

    Before the stream's first sample the first one holds; after its last, the last one with the
    hand still (motion zero, the pose kept): the person has stopped, and :attr:`finished` is
    True. Times are the trial's, so each trial of a session replays the stream from its start.
    """

    name = "replay"

    def __init__(self, times_s: np.ndarray, samples: Sequence[MasterSample]) -> None:
        self.times_s = np.asarray(times_s, dtype=float)
        self.samples = list(samples)
        if len(self.samples) == 0 or len(self.samples) != len(self.times_s):
            raise ConfigurationError("a StreamDevice needs one time per sample, and at least one sample")
        self.end_s = float(self.times_s[-1])
        self._finished = False
        last = self.samples[-1]
        self._stopped = (
            last
            if last.motion is None
            else MasterSample.resting(gripper_closure=last.gripper_closure, deadman=last.deadman)
        )

    @classmethod
    def from_file(cls, path: Path) -> StreamDevice:
        return cls(*read_stream(path))

    @property
    def finished(self) -> bool:
        """Polled past the stream's end (see :meth:`poll`)."""
        return self._finished

    def poll(self, time_s: float) -> MasterSample:
        # A small tolerance: the env's clock sums steps of dt and drifts by ulps from the stream's times.
        index = int(np.searchsorted(self.times_s, time_s + 1e-9, side="right")) - 1
        # Per poll: a new trial polls from 0 again and replays the stream from its start.
        self._finished = time_s > self.end_s + 1e-9
        if self._finished:
            return self._stopped
        return self.samples[max(index, 0)]

    def feedback(self, wrench_master: np.ndarray) -> None:
        """A replayed stream has no hand to push against."""

    def close(self) -> None:
        """Nothing to release."""


class StreamRecorder(EpisodeHook):
    """Keeps each step's time (its start, from the episode's) and the sample a device would have sent for it.

    ``kind`` "motion": the deflections that give the driver's action back; "pose": the handle
    pose the step reached, as a haptic master reports it.
    """

    def __init__(self, kind: str = "motion") -> None:
        if kind not in ("motion", "pose"):
            raise ConfigurationError(f"a stream is of kind 'motion' or 'pose', got {kind!r}")
        self.kind = kind
        self.times_s: list[float] = []
        self.samples: list[MasterSample] = []

    def after_step(self, episode: Episode) -> None:
        step_start_s = (episode.steps - 1) * episode.core.dt
        sample = motion_sample(episode.action)
        if self.kind == "pose":  # where the handle went over the step: what a haptic master reports
            sample = MasterSample(
                pose_master=episode.observation["master_pose"],
                clutch=sample.clutch,
                gripper_closure=sample.gripper_closure,
                deadman=sample.deadman,
            )
        self.times_s.append(step_start_s)
        self.samples.append(sample)


def simulated_stream(
    *, task: str, seed: int, persona: str = "steady", kind: str = "motion", max_steps: int = 12000, **env_kwargs: object
) -> tuple[np.ndarray, list[MasterSample]]:
    """A simulated person's device stream for one unassisted trial of ``task`` (env seed ``seed``).

    ``kind`` "motion": the deflections a SpaceMouse or keyboard would give (replayed, they give
    the same actions); "pose": the handle poses a haptic master would report. The trial ends
    when the task does, or after ``max_steps``; ``env_kwargs`` go to ``gym.make`` (a fidelity).
    """
    if persona not in NAMED_PERSONAS:
        raise ConfigurationError(f"unknown persona {persona!r}; named personas: {sorted(NAMED_PERSONAS)}")
    env = gym.make("Glovebox-v0", task=task, disable_env_checker=True, **env_kwargs)  # type: ignore[arg-type]
    observation, info = env.reset(seed=seed)
    operator = HumanOperator.for_env(env.unwrapped, persona=NAMED_PERSONAS[persona], rng=np.random.default_rng(seed))  # type: ignore[arg-type]
    recorder = StreamRecorder(kind)
    Episode(env, observation=observation, info=info, driver=operator.act, hooks=[recorder]).run(max_steps)
    env.close()
    return np.asarray(recorder.times_s), recorder.samples
