"""A trained assist, loaded from ``glovebox train-assist``'s folder, and its study episodes.

The folder's ``settings.json`` gives the algorithm and the env settings the policy was trained
with, ``normalization.npz`` the observation statistics, ``policy.zip`` the SB3 model. The
policy acts deterministically (the mean action) on observations normalised as in training.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from agents.episode.effort_episode import EpisodeMetrics
from glovebox_env.errors import ConfigurationError
from scaleout import FileBundle

ALGORITHM_CLASSES = ("ppo", "sac")
#: The files of a ``train-assist`` folder that :meth:`LearnedAssistPolicy.load` reads.
ASSIST_FILES = ("settings.json", "normalization.npz", "policy.zip")
#: The env settings of a trained assist that name files it needs.
ASSIST_INPUT_SETTINGS = ("model_path", "arbiter_path")


@dataclass(frozen=True)
class ObservationNormalizer:
    """SB3 ``VecNormalize``'s observation transform with frozen statistics."""

    mean: NDArray[np.float64]
    var: NDArray[np.float64]
    clip_obs: float
    epsilon: float

    def __call__(self, observation: NDArray[np.floating]) -> NDArray[np.float32]:
        scaled = (np.asarray(observation, dtype=np.float64) - self.mean) / np.sqrt(self.var + self.epsilon)
        return np.clip(scaled, -self.clip_obs, self.clip_obs).astype(np.float32)


def _check_env_settings(env_kwargs: dict[str, Any], *, settings_path: Path) -> None:
    """The saved env settings name a task and a mode, and only ``GloveboxAssist-v0`` arguments.

    A bad key is refused here, not in the middle of a study.
    """
    import inspect

    from agents.learned.assist_env import GloveboxAssistEnv

    missing = [key for key in ("task", "mode") if key not in env_kwargs]
    if missing:
        raise ConfigurationError(f"{settings_path}: the env settings lack {missing}")
    accepted = set(inspect.signature(GloveboxAssistEnv.__init__).parameters) - {"self"}
    unknown = sorted(set(env_kwargs) - accepted)
    if unknown:
        raise ConfigurationError(f"{settings_path}: env settings {unknown} are not GloveboxAssist-v0 arguments")


class LearnedAssistPolicy:
    """A trained assist policy with its normalisation and env settings.

    Attributes:
        path: the folder it came from.
        algo: "ppo" or "sac".
        env_kwargs: ``GloveboxAssist-v0`` settings it was trained with.
    """

    def __init__(
        self, *, path: Path, algo: str, env_kwargs: dict[str, Any], model: Any, normalizer: ObservationNormalizer
    ):
        self.path = path
        self.algo = algo
        self.env_kwargs = env_kwargs
        self.model = model
        self.normalizer = normalizer

    @property
    def task(self) -> str:
        return str(self.env_kwargs["task"])

    @property
    def mode(self) -> str:
        return str(self.env_kwargs["mode"])

    @property
    def tasks(self) -> tuple[str, ...]:
        """The tasks it was trained on."""
        tasks = self.env_kwargs.get("tasks")
        return (self.task,) if tasks is None else tuple(tasks)

    @property
    def variability(self) -> str:
        """The operators' level it was trained against."""
        return str(self.env_kwargs.get("variability", "low"))

    @classmethod
    def load(cls, path: Path | str, *, model_file: str = "policy.zip") -> LearnedAssistPolicy:
        """Load ``path`` (a ``train-assist`` folder); ``model_file`` may pick a checkpoint in it."""
        from stable_baselines3 import PPO, SAC

        folder = Path(path)
        settings_path = folder / "settings.json"
        for needed in (settings_path, folder / "normalization.npz", folder / model_file):
            if not needed.exists():
                raise ConfigurationError(f"{folder} is not a trained assist: {needed.name} is missing")
        try:
            settings = json.loads(settings_path.read_text())
            algo = str(settings["algo"])
            env_kwargs = dict(settings["env"])
        except (json.JSONDecodeError, KeyError, TypeError) as error:
            raise ConfigurationError(f"{settings_path} is not a train-assist settings file: {error}") from error
        if algo not in ALGORITHM_CLASSES:
            raise ConfigurationError(f"{settings_path}: unknown algorithm {algo!r}")
        _check_env_settings(env_kwargs, settings_path=settings_path)
        try:
            stats = np.load(folder / "normalization.npz")
            normalizer = ObservationNormalizer(
                mean=np.asarray(stats["mean"], dtype=np.float64),
                var=np.asarray(stats["var"], dtype=np.float64),
                clip_obs=float(stats["clip_obs"]),
                epsilon=float(stats["epsilon"]),
            )
        except (OSError, KeyError, ValueError) as error:
            # numpy's own message for an object array suggests loading it unsafely: not for a junk file.
            reason = "it holds pickled objects, not statistics" if "pickle" in str(error) else str(error)
            raise ConfigurationError(f"{folder / 'normalization.npz'} is unreadable: {reason}") from None
        algorithm = PPO if algo == "ppo" else SAC
        try:
            model = algorithm.load(folder / model_file, device="cpu")
        except Exception as error:  # SB3 raises several kinds on a corrupt zip
            raise ConfigurationError(
                f"{folder / model_file} is not a readable {algo.upper()} model: {error}"
            ) from error
        size = int(np.prod(model.observation_space.shape or ()))
        if normalizer.mean.shape != (size,):
            raise ConfigurationError(
                f"{folder}: normalization.npz has {normalizer.mean.shape} statistics for a ({size},) observation"
            )
        return cls(path=folder, algo=algo, env_kwargs=env_kwargs, model=model, normalizer=normalizer)

    def act(self, observation: NDArray[np.floating]) -> NDArray[np.float32]:
        """The deterministic action for one ``GloveboxAssist-v0`` observation."""
        action, _ = self.model.predict(self.normalizer(observation), deterministic=True)
        return np.asarray(action, dtype=np.float32)

    def make_env(self, *, task: str | None = None, personas: tuple[str, ...] | None = None, **overrides: Any) -> Any:
        """A ``GloveboxAssist-v0`` with the trained settings (task and personas may be changed)."""
        from agents.learned.assist_env import GloveboxAssistEnv

        kwargs = {**self.env_kwargs, **overrides}
        if task is not None:
            kwargs["task"] = task
            kwargs["tasks"] = None  # this task alone
        if personas is not None:
            kwargs["personas"] = list(personas)
        return GloveboxAssistEnv(**kwargs)


@dataclass(frozen=True)
class AssistBundle:
    """A trained assist carried to a worker by value: its folder's files and the files its env names.

    ``inputs`` maps each env setting that names a file (:data:`ASSIST_INPUT_SETTINGS`: the
    recogniser's model, the arbiter's thresholds) to that file, so a worker with no shared
    filesystem rebuilds the same env.
    """

    folder: FileBundle
    inputs: tuple[tuple[str, FileBundle], ...]

    @classmethod
    def of(cls, path: Path | str) -> AssistBundle:
        policy = LearnedAssistPolicy.load(path)
        inputs = tuple(
            (name, FileBundle.of(policy.env_kwargs[name]))
            for name in ASSIST_INPUT_SETTINGS
            if policy.env_kwargs.get(name)
        )
        return cls(FileBundle.of(path, only=ASSIST_FILES), inputs)

    def load(self) -> LearnedAssistPolicy:
        """The policy from this process's copies, its env settings pointing at them."""
        policy = LearnedAssistPolicy.load(self.folder.materialise())
        for name, bundle in self.inputs:
            policy.env_kwargs[name] = str(bundle.materialise())
        return policy


def run_learned_episode(
    *, policy: LearnedAssistPolicy, task: str, persona: str, seed: int, limit_s: float, fidelity: str = "reference"
) -> EpisodeMetrics:
    """One effort-study episode with the learned assist (condition ``learned``), ``limit_s`` long at most.

    With the same task, persona and seed the operator and the start state are those of the
    study's other conditions, and so is the simulation's fidelity (``reference``, whatever
    fidelity the policy was trained at; another one only to measure a policy's transfer).
    """
    env = policy.make_env(task=task, personas=(persona,), limit_s=limit_s, fidelity=fidelity)
    observation, _ = env.reset(seed=seed, options={"persona": persona})
    done = False
    while not done:
        observation, _, terminated, truncated, _ = env.step(policy.act(observation))
        done = terminated or truncated
    metrics: EpisodeMetrics = env.episode_metrics(condition="learned")
    env.close()
    return metrics
