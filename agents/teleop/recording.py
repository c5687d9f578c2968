"""A person's trials kept: the generated layout (CSV per trial + ``manifest.csv``) and Minari.

:class:`TrialRecorder` writes each trial as the dataset generator does
(:mod:`glovebox_env.datasets.generation`): ``task{label}_{operator}_trial{NN}.csv`` with a
``time_s`` column and the 24 joint channels at 100 Hz (the start state's frame, then every
step's), and a row in ``manifest.csv`` with the operator as its persona, variability
``person`` and ``partial`` True for a trial cut off before its end. So ``glovebox intent train
--data DIR`` trains on a lab's own trials with nothing in between. The device stream of each
trial goes beside it, ``streams/<file stem>.stream.csv``
(:mod:`glovebox_env.devices.stream`), for replaying it through ``glovebox teleop --device
replay`` or the UDP client. Trial numbers continue from those already in the folder; every
file is written atomically and the manifest rewritten with the rows already there, so nothing
written before is lost.

:class:`MinariRecorder` keeps the same trials as a Minari dataset (Farama's format for offline
RL and imitation data) through ``minari.DataCollector``: observations, actions and rewards of
every step; a partial trial's episode ends truncated.
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from agents.teleop.session import TeleopSession, TrialResult, TrialSink
from glovebox_env.datasets.generation import recorded_trial, write_recording
from glovebox_env.datasets.manifest import MANIFEST, read_manifest, write_manifest
from glovebox_env.devices.protocol import DeviceUnavailableError
from glovebox_env.devices.stream import write_stream
from glovebox_env.errors import ConfigurationError
from glovebox_env.sim.physics import JOINT_STATE_CHANNELS
from glovebox_env.tasks import TASK_CLASSES

#: The manifest's variability for a person's own trials (the simulated operators' levels are
#: low, realistic, high or a number).
PERSON_VARIABILITY = "person"
#: An operator's name becomes part of file names.
_OPERATOR_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,39}$")


def check_operator_name(name: str) -> str:
    """``name`` if it can name files (letters, digits, - and _, up to 40), else a ConfigurationError."""
    if not _OPERATOR_NAME.match(name):
        raise ConfigurationError(
            f"operator name {name!r} must be 1-40 letters, digits, '-' or '_', starting with a letter or digit"
        )
    return name


class TrialRecorder(TrialSink):
    """Writes each finished trial into ``directory`` in the generated layout (module docstring).

    Args:
        directory: the recording folder (created; an existing one is added to).
        operator: the person's name (the manifest's persona; files are named after it).
    """

    def __init__(self, directory: Path, *, operator: str) -> None:
        self.directory = Path(directory)
        self.operator = check_operator_name(operator)
        if self.directory.exists() and not self.directory.is_dir():
            raise ConfigurationError(f"{self.directory} is a file, not a recording folder")
        # A folder whose manifest is broken, or one of CSV files without a manifest (which a new
        # manifest would hide from the loaders), is refused now, before a trial is spent on it.
        if self.directory.is_dir() and not (self.directory / MANIFEST).exists() and any(self.directory.glob("*.csv")):
            raise ConfigurationError(
                f"{self.directory} holds CSV files but no {MANIFEST}: a manifest written there would hide them "
                "from `glovebox intent train`; record into another folder"
            )
        read_manifest(self.directory)
        self._frames: list[np.ndarray] = []

    def start(self, session: TeleopSession) -> None:
        episode = session.episode
        assert episode is not None
        self._frames = [self._frame(episode.observation, 0.0)]

    def after_step(self, session: TeleopSession) -> None:
        episode = session.episode
        assert episode is not None
        self._frames.append(self._frame(episode.observation, session.trial_time_s))

    @staticmethod
    def _frame(observation: dict[str, np.ndarray], time_s: float) -> np.ndarray:
        return np.concatenate(([time_s], observation["joint_state"]))

    def next_file(self, task: str, rows: list[dict[str, str]] | None = None) -> str:
        """The file name the next trial of ``task`` gets: one past the highest trial number in the folder."""
        label = TASK_CLASSES[task].label
        rows = read_manifest(self.directory) if rows is None else rows
        used = {row["file"] for row in rows} | {path.name for path in self.directory.glob("*.csv")}
        pattern = re.compile(rf"^task{label}_{re.escape(self.operator)}_trial(\d+)\.csv$")
        numbers = [int(found.group(1)) for name in used if (found := pattern.match(name))]
        return f"task{label}_{self.operator}_trial{max(numbers, default=0) + 1:02d}.csv"

    def finish(self, session: TeleopSession, result: TrialResult) -> str | None:
        task = session.config.task
        # The manifest as it is now: another session or `glovebox generate` may have added rows.
        existing = read_manifest(self.directory)
        name = self.next_file(task, existing)
        rows: list[dict[str, object]] = [dict(row) for row in existing]
        self.directory.mkdir(parents=True, exist_ok=True)
        recorded = recorded_trial(
            name=name,
            task=task,
            channels=JOINT_STATE_CHANNELS,
            rows=np.asarray(self._frames),
            persona=self.operator,
            seed=result.seed,
            success=result.success,
            clutch_count=result.clutch_count,
            fidelity=session.config.fidelity,
            variability=PERSON_VARIABILITY,
            recoveries=0,  # a person's errors are theirs to note; nothing counts them here
            partial=result.partial,
        )
        if session.samples:
            streams = self.directory / "streams"
            streams.mkdir(exist_ok=True)
            times = [index * session.dt_s for index in range(len(session.samples))]
            write_stream(streams / f"{Path(name).stem}.stream.csv", times, session.samples)
        write_recording(self.directory, recorded)
        rows.append({"file": name, **recorded.manifest})
        write_manifest(self.directory, rows)
        return str(self.directory / name)

    @property
    def manifest_path(self) -> Path:
        return self.directory / MANIFEST


def _minari() -> Any:
    # minari.DataCollector keeps its episodes in jax's trees and writes them with h5py; without
    # them the first step would fail, after the person started the trial.
    missing = [name for name in ("minari", "jax", "h5py") if importlib.util.find_spec(name) is None]
    if missing:
        raise DeviceUnavailableError(
            f"recording a Minari dataset needs the minari extra (missing {', '.join(missing)}): "
            "pip install 'glovebox[minari]'"
        )
    import minari  # type: ignore[import-untyped]

    return minari


class MinariRecorder(TrialSink):
    """Keeps every trial as an episode of the Minari dataset ``dataset_id`` (written on close).

    ``dataset_id`` follows Minari's ``namespace/name-vN`` (e.g. ``glovebox/post_in-alice-v0``);
    the dataset goes to Minari's folder (``MINARI_DATASETS_PATH``, default ``~/.minari``). An
    existing dataset of that id is refused now, before any trial.
    """

    def __init__(self, dataset_id: str, *, operator: str) -> None:
        minari = _minari()
        if not re.match(r"^[A-Za-z0-9_.-]+(/[A-Za-z0-9_.-]+)*-v\d+$", dataset_id):
            raise ConfigurationError(
                f"Minari dataset id {dataset_id!r} must look like 'namespace/name-v0' (letters, digits, _ . -)"
            )
        if dataset_id in minari.list_local_datasets():
            raise ConfigurationError(
                f"the Minari dataset {dataset_id!r} exists already; choose another name or version"
            )
        self.dataset_id = dataset_id
        self.operator = check_operator_name(operator)
        self.collector: Any = None
        self.episodes = 0

    def wrap(self, env: gym.Env) -> gym.Env:
        minari = _minari()

        class _Float32Actions(minari.StepDataCallback):  # type: ignore[name-defined]
            """Stores the action in the action space's dtype (the env is stepped with float64)."""

            def __call__(self, env: gym.Env, **step: Any) -> Any:
                data = super().__call__(env, **step)
                if data.get("action") is not None:
                    data["action"] = np.asarray(data["action"], dtype=np.float32)
                return data

        self.collector = minari.DataCollector(env, step_data_callback=_Float32Actions)
        return self.collector

    def finish(self, session: TeleopSession, result: TrialResult) -> str | None:
        self.episodes += 1
        return None

    def close(self) -> None:
        """Write the dataset (a trial still open ends truncated); nothing is written for no trial."""
        if self.collector is None or self.episodes == 0:
            return
        import warnings

        with warnings.catch_warnings():
            # Minari asks for a code link, an e-mail and an evaluation env: a person's
            # recording has none of them to give.
            warnings.simplefilter("ignore", UserWarning)
            self.collector.create_dataset(
                dataset_id=self.dataset_id,
                algorithm_name="person at the master (glovebox teleop)",
                author=self.operator,
                description=f"{self.episodes} teleoperated trials by {self.operator} in Glovebox-v0",
            )
