"""Training learned assists on ``GloveboxAssist-v0`` with stable-baselines3 (PPO or SAC).

``train_assist`` writes into its output folder:

| path | content |
|---|---|
| policy.zip | the final SB3 model |
| normalization.npz | the observation normaliser's statistics (mean, var, clip, epsilon) |
| vecnormalize.pkl | the same as SB3's ``VecNormalize`` pickle, for SB3 users |
| settings.json | algorithm, env id and env settings, training settings, versions |
| best/best_model.zip | the model with the best mean return on the held-out evaluation |
| checkpoints/ | models (and normaliser pickles) every ``checkpoint_every_steps`` |
| eval/evaluations.npz | SB3's evaluation log: timesteps, returns, lengths, successes |
| monitor/ | per-episode training returns (SB3 Monitor CSVs) |
| tensorboard/ | TensorBoard event files (``tensorboard --logdir OUT/tensorboard``) |
| learning_curve.png, learning_curve.csv | training and held-out evaluation returns against env steps, with the unassisted and (residual, arbitration) rule-based returns on the same held-out episodes |

:func:`train_seeds` trains one such folder per seed, ``OUT/seed{seed}``, as jobs of the
package's runner (:mod:`scaleout`), and lists each seed's final held-out evaluation in
``OUT/seeds.csv``.

Observations are normalised by running statistics (SB3's ``VecNormalize``), rewards scaled by
the running return's spread during training; the evaluation env shares the observation
statistics and sees raw rewards, so its returns are the env's own.
"""

from __future__ import annotations

import csv
import json
import math
import platform
import shutil
import tempfile
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, cast

import numpy as np

from agents.learned.action import ASSIST_MODES, RULE_MODES, action_size
from agents.learned.assist_env import DEFAULT_DECISION_PERIOD_STEPS, DEFAULT_LIMIT_S, GloveboxAssistEnv
from glovebox_env.datasets.manifest import write_atomic
from glovebox_env.errors import ConfigurationError
from glovebox_env.fidelity import fidelity_named
from glovebox_env.operators import HELD_OUT_PERSONAS, TRAINING_PERSONAS
from glovebox_env.operators.variability import DEFAULT_VARIABILITY, variability_level
from glovebox_env.tasks.registry import PAPER_TASKS
from scaleout import Backend, FileBundle, run_jobs

ALGORITHMS = ("ppo", "sac")
ENV_ID = "GloveboxAssist-v0"
#: The id with its module, so spawned worker processes register the env before making it.
ENV_SPEC = f"agents.learned:{ENV_ID}"
#: Episodes of each held-out persona in one evaluation (fixed seeds, the same every time);
#: a run over several tasks evaluates the first seed on each task.
EVAL_SEEDS = (10_000, 10_001)
#: Classes of the shipped recogniser (the arbitration mode's action is 1 + this long).
SHIPPED_CLASSES = len(PAPER_TASKS)


@dataclass(frozen=True)
class AssistTrainingConfig:
    """What ``glovebox train-assist`` trains.

    Attributes:
        algo: "ppo" or "sac".
        task: the operator's task (ignored when ``tasks`` is given).
        mode: "residual" (a correction of the rule-based assist), "direct", or "arbitration"
            (the policy sets the arbiter's weight and task, the completers move).
        tasks: tasks drawn per episode (None: ``task`` alone); the arbitration mode trains on
            all seven when None.
        variability: the operators' level while training and in the held-out evaluations.
        steps: env steps (assist decisions) to train for, over all envs.
        n_envs: parallel envs (SubprocVecEnv above 1).
        seed: seed of the envs and the algorithm.
        eval_every_steps: env steps between evaluations on the held-out personas.
        checkpoint_every_steps: env steps between checkpoints.
        decision_period_steps: control steps per decision (10 ms each).
        limit_s: episode limit [s].
        fidelity: the simulation's fidelity while training (:data:`~glovebox_env.fidelity.FIDELITIES`);
            the effort study judges the policy at the reference fidelity either way.
        model_path: intent model for the recogniser (None: the shipped one).
        arbiter_path: arbiter parameters (None: the shipped ones).
        threads: torch threads.
    """

    algo: str = "ppo"
    task: str = "grid_survey"
    mode: str = "residual"
    tasks: tuple[str, ...] | None = None
    variability: str = DEFAULT_VARIABILITY
    steps: int = 100_000
    n_envs: int = 1
    seed: int = 0
    eval_every_steps: int = 5_000
    checkpoint_every_steps: int = 20_000
    decision_period_steps: int = DEFAULT_DECISION_PERIOD_STEPS
    limit_s: float = DEFAULT_LIMIT_S
    fidelity: str = "reference"
    model_path: str | None = None
    arbiter_path: str | None = None
    threads: int = 1

    def __post_init__(self) -> None:
        if self.algo not in ALGORITHMS:
            raise ConfigurationError(f"unknown algorithm {self.algo!r}; algorithms: {ALGORITHMS}")
        if self.mode not in ASSIST_MODES:
            raise ConfigurationError(f"unknown assist mode {self.mode!r}; modes: {ASSIST_MODES}")
        unknown = [name for name in (self.task, *(self.tasks or ())) if name not in PAPER_TASKS]
        if unknown:
            raise ConfigurationError(f"unknown tasks {unknown}; an assist is trained for tasks among {PAPER_TASKS}")
        if self.tasks is not None and not self.tasks:
            raise ConfigurationError("tasks must name at least one task")
        if self.mode == "direct" and len(self.trained_tasks) > 1:
            raise ConfigurationError(f"the direct mode drives one task, got {list(self.trained_tasks)}")
        variability_level(self.variability)
        fidelity_named(self.fidelity)  # names an unknown fidelity before anything is written
        for name in ("steps", "n_envs", "eval_every_steps", "checkpoint_every_steps", "threads"):
            if int(getattr(self, name)) < 1:
                raise ConfigurationError(f"{name} must be >= 1, got {getattr(self, name)}")

    @property
    def trained_tasks(self) -> tuple[str, ...]:
        """The tasks episodes are drawn from."""
        if self.tasks is not None:
            return tuple(self.tasks)
        return PAPER_TASKS if self.mode == "arbitration" else (self.task,)

    def eval_cycle(self) -> list[list[Any]]:
        """The held-out evaluation's episodes: [persona, seed] (one task) or [persona, seed, task]."""
        tasks = self.trained_tasks
        if len(tasks) == 1:
            return [[persona, seed] for persona in HELD_OUT_PERSONAS for seed in EVAL_SEEDS]
        return [[persona, EVAL_SEEDS[0], task] for task in tasks for persona in HELD_OUT_PERSONAS]

    def env_kwargs(self, *, personas: tuple[str, ...]) -> dict[str, Any]:
        """Settings of ``GloveboxAssist-v0`` for these personas (what the saved policy carries)."""
        tasks = self.trained_tasks
        return {
            "task": tasks[0],
            "tasks": list(tasks) if len(tasks) > 1 else None,
            "variability": self.variability,
            "mode": self.mode,
            "personas": list(personas),
            "model_path": self.model_path,
            "arbiter_path": self.arbiter_path,
            "decision_period_steps": self.decision_period_steps,
            "limit_s": self.limit_s,
            "fidelity": self.fidelity,
        }


def algorithm_kwargs(config: AssistTrainingConfig) -> dict[str, Any]:
    """Hyperparameters: SB3's defaults, with rollouts and buffers sized to the budget.

    PPO: 512-step rollouts per env (about two grid-survey episodes at 10 Hz), minibatch 64,
    gamma 0.99 (a 10 s horizon at 10 Hz decisions), an initial action spread of e^-2.3 = 0.1
    for the residual (it starts near the rule-based assist, its zero action: a jittering offset
    drags the resting operator's handle through the guidance force, which the effort terms
    charge), e^-1 = 0.37 for the arbitration (a task preference must clear the dead band to be
    tried at all, and a tried one moves no handle) and e^-0.5 = 0.61 for the direct mode;
    learning rate 1e-4 for the residual (its mean then drifts less from the zero action while it
    learns) and 3e-4 (SB3's) otherwise.

    SAC: a buffer of the whole budget, learning from 1000 steps (or half a tiny budget); for the
    residual an entropy target of -1.5 per action entry (about PPO's final spread) and an
    entropy coefficient starting at 0.01.
    """
    if config.algo == "ppo":
        n_steps = max(16, min(512, config.steps // config.n_envs))
        batch = min(64, n_steps * config.n_envs)
        return {
            "n_steps": n_steps,
            "batch_size": batch,
            "gamma": 0.99,
            "gae_lambda": 0.95,
            "ent_coef": 0.0,
            "learning_rate": 1e-4 if config.mode == "residual" else 3e-4,
            "policy_kwargs": {"log_std_init": {"residual": -2.3, "arbitration": -1.0, "direct": -0.5}[config.mode]},
        }
    kwargs: dict[str, Any] = {
        "buffer_size": max(1_000, config.steps),
        "learning_starts": min(1_000, config.steps // 2),
        "batch_size": 256,
        "gamma": 0.99,
    }
    if config.mode in RULE_MODES:
        # SB3's entropy target (-1 per action entry) and starting coefficient (1) pay for
        # corrections far outside the dead band: the policy then drifts away from the rule.
        size = action_size(config.mode, SHIPPED_CLASSES)
        kwargs.update(target_entropy=-1.5 * size, ent_coef="auto_0.01")
    return kwargs


#: What a training run writes into its folder (the module docstring's table).
RUN_OUTPUTS = (
    "policy.zip",
    "normalization.npz",
    "vecnormalize.pkl",
    "settings.json",
    "best",
    "checkpoints",
    "eval",
    "monitor",
    "tensorboard",
    "learning_curve.png",
    "learning_curve.csv",
)


#: Files only a train-assist run writes: any of them marks a folder as holding one.
_RUN_MARKS = ("policy.zip", "settings.json", "eval/evaluations.npz", "best/best_model.zip")
#: Where ``--overwrite`` keeps the earlier run until the new one has saved its policy.
REPLACED_RUN = ".replaced_run"


def _check_out(out: Path, *, overwrite: bool) -> Path | None:
    """Make ``out`` ready for a run; returns where an earlier run was moved (None: there was none).

    A folder with an earlier run's outputs (a policy, or the evaluations and checkpoints of an
    interrupted run) is refused unless ``overwrite``: the new run's evaluations, checkpoints
    and best model would sit beside the old ones, and its learning curve could be drawn from
    them. With ``overwrite`` the earlier run's outputs move to ``out/.replaced_run``, which
    :func:`train_assist` deletes once the new policy is saved: a failed run loses nothing.
    """
    if out.exists() and not out.is_dir():
        raise ConfigurationError(f"{out} is a file, not a folder")
    out.mkdir(parents=True, exist_ok=True)
    earlier = [name for name in RUN_OUTPUTS if (out / name).exists() or (out / name).is_symlink()]
    holds_run = any((out / mark).exists() for mark in _RUN_MARKS) or any((out / "checkpoints").glob("*.zip"))
    if not holds_run:
        return None
    if not overwrite:
        what = "a trained policy" if (out / "policy.zip").exists() else f"an interrupted run's outputs {earlier}"
        raise ConfigurationError(f"{out} already holds {what}; choose another --out or pass --overwrite")
    replaced = out / REPLACED_RUN
    if replaced.exists():
        raise ConfigurationError(
            f"{replaced} holds a run an earlier --overwrite replaced and did not finish; move or delete it first"
        )
    replaced.mkdir()
    for name in earlier:
        (out / name).rename(replaced / name)
    return replaced


def _versions() -> dict[str, str]:
    import gymnasium
    import stable_baselines3
    import torch

    return {
        "python": platform.python_version(),
        "stable_baselines3": stable_baselines3.__version__,
        "gymnasium": gymnasium.__version__,
        "torch": torch.__version__,
    }


def training_settings(
    config: AssistTrainingConfig, *, trained_steps: int, learn_wall_s: float | None = None
) -> dict[str, Any]:
    """What settings.json records: the algorithm, the env settings, the training, the versions.

    ``learn_wall_s``: wall time [s] of the training itself (rollouts, updates, evaluations).
    """
    return {
        "algo": config.algo,
        "env_id": ENV_ID,
        "env": config.env_kwargs(personas=TRAINING_PERSONAS),
        "eval_personas": list(HELD_OUT_PERSONAS),
        "eval_seeds": list(EVAL_SEEDS),
        "training": asdict(config),
        "algorithm_kwargs": algorithm_kwargs(config),
        "trained_steps": int(trained_steps),
        "learn_wall_s": None if learn_wall_s is None else round(learn_wall_s, 1),
        "finished": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "versions": _versions(),
    }


def save_policy(*, model: Any, venv: Any, out: Path, settings: dict[str, Any]) -> None:
    """Write policy.zip, vecnormalize.pkl, normalization.npz and settings.json into ``out``.

    ``venv`` is the training ``VecNormalize``; its observation statistics travel with the policy.
    """
    from stable_baselines3.common.running_mean_std import RunningMeanStd

    model.save(out / "policy.zip")
    venv.save(str(out / "vecnormalize.pkl"))
    stats = cast(RunningMeanStd, venv.obs_rms)  # a Box observation: one set of statistics
    np.savez(
        out / "normalization.npz",
        mean=stats.mean,
        var=stats.var,
        clip_obs=np.float64(venv.clip_obs),
        epsilon=np.float64(venv.epsilon),
    )
    (out / "settings.json").write_text(json.dumps(settings, indent=2) + "\n")


def env_process_env(**env_kwargs: Any) -> GloveboxAssistEnv:
    """``GloveboxAssist-v0`` in a SubprocVecEnv worker, its recogniser on one torch thread.

    torch would otherwise start as many threads per worker as the machine has cores, and the
    workers' recognisers would contend with each other and with PPO's updates for them.
    """
    import torch

    torch.set_num_threads(1)
    return GloveboxAssistEnv(**env_kwargs)


def train_assist(
    config: AssistTrainingConfig,
    out: Path,
    *,
    progress: bool = True,
    overwrite: bool = False,
    model_file: Path | None = None,
    arbiter_file: Path | None = None,
) -> Path:
    """Train a learned assist; returns ``out`` (see the module docstring for its contents).

    ``model_file``, ``arbiter_file``: local copies of ``config.model_path`` and
    ``config.arbiter_path`` to read instead (a worker's materialised bundles); settings.json
    records the config's own paths, so the folder names the files the driver gave.
    """
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback, EvalCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

    import agents.learned  # noqa: F401  (registers GloveboxAssist-v0)
    from agents.learned.curves import reference_returns, write_learning_curve
    from agents.learned.progress import CycleRestart, ProgressBar

    local = replace(
        config,
        model_path=config.model_path if model_file is None else str(model_file),
        arbiter_path=config.arbiter_path if arbiter_file is None else str(arbiter_file),
    )
    train_kwargs = local.env_kwargs(personas=TRAINING_PERSONAS)
    GloveboxAssistEnv(
        **train_kwargs
    ).close()  # bad settings (model file, arbiter file) fail here, before OUT is touched
    replaced = _check_out(out, overwrite=overwrite)
    torch.set_num_threads(config.threads)
    venv = make_vec_env(
        env_process_env if config.n_envs > 1 else ENV_SPEC,
        n_envs=config.n_envs,
        seed=config.seed,
        env_kwargs=train_kwargs,
        monitor_dir=str(out / "monitor"),
        vec_env_cls=SubprocVecEnv if config.n_envs > 1 else DummyVecEnv,
        vec_env_kwargs={"start_method": "spawn"} if config.n_envs > 1 else None,
        monitor_kwargs={"info_keywords": ("is_success",)},
    )
    venv = VecNormalize(venv, norm_obs=True, norm_reward=True, clip_obs=10.0, gamma=0.99)
    cycle = config.eval_cycle()
    eval_env = make_vec_env(
        ENV_SPEC,
        n_envs=1,
        seed=config.seed + 1,
        env_kwargs={**local.env_kwargs(personas=HELD_OUT_PERSONAS), "episode_cycle": cycle},
    )
    eval_env = VecNormalize(eval_env, training=False, norm_obs=True, norm_reward=False, clip_obs=10.0)
    algorithm = PPO if config.algo == "ppo" else SAC
    model = algorithm(
        "MlpPolicy",
        venv,
        seed=config.seed,
        device="cpu",
        verbose=0,
        tensorboard_log=str(out / "tensorboard"),
        **algorithm_kwargs(config),
    )
    every = max(1, config.eval_every_steps // config.n_envs)
    evaluation = EvalCallback(
        eval_env,
        n_eval_episodes=len(cycle),
        eval_freq=every,
        log_path=str(out / "eval"),
        best_model_save_path=str(out / "best"),
        deterministic=True,
        verbose=0,
        callback_after_eval=CycleRestart(eval_env),
    )
    checkpoints = CheckpointCallback(
        save_freq=max(1, config.checkpoint_every_steps // config.n_envs),
        save_path=str(out / "checkpoints"),
        name_prefix=config.algo,
        save_vecnormalize=True,
    )
    callbacks = CallbackList([evaluation, checkpoints, ProgressBar(config.steps, disable=not progress)])
    start = time.perf_counter()
    model.learn(total_timesteps=config.steps, callback=callbacks, tb_log_name=config.algo)
    settings = training_settings(config, trained_steps=model.num_timesteps, learn_wall_s=time.perf_counter() - start)
    settings["reference_returns"] = reference_returns(local.env_kwargs(personas=HELD_OUT_PERSONAS), cycle)
    save_policy(model=model, venv=venv, out=out, settings=settings)
    write_learning_curve(out, references=settings["reference_returns"])
    venv.close()
    eval_env.close()
    if replaced is not None:
        shutil.rmtree(replaced)
    return out


#: The table :func:`train_seeds` writes beside the seeds' folders.
SEEDS_TABLE = "seeds.csv"


@dataclass(frozen=True)
class SeedRun:
    """One seed of :func:`train_seeds`: where it is and its final held-out evaluation.

    Attributes:
        seed: the seed.
        folder: its run folder (``OUT/seed{seed}``, as :func:`train_assist` writes one).
        trained: False when a finished run was already there and was kept.
        steps: env steps at the final held-out evaluation (None: the run had none).
        final_return: that evaluation's mean return (NaN without one).
        final_success: its success rate (NaN without one).
    """

    seed: int
    folder: Path
    trained: bool
    steps: int | None
    final_return: float
    final_success: float


def seed_folder(out: Path, seed: int) -> Path:
    """Where :func:`train_seeds` puts ``seed``'s run: ``out/seed{seed}``."""
    return out / f"seed{seed}"


def _finished(folder: Path) -> bool:
    return (folder / "policy.zip").is_file() and (folder / "settings.json").is_file()


#: The local copies of the model and arbiter files a seed worker process materialised.
_SEED_WORKER: dict[str, Path | None] = {}


def _init_seed_worker(model: FileBundle | None, arbiter: FileBundle | None) -> None:
    """A worker's copies of the intent model and arbiter files sent by value (None: the shipped ones)."""
    _SEED_WORKER["model"] = None if model is None else model.materialise()
    _SEED_WORKER["arbiter"] = None if arbiter is None else arbiter.materialise()


def _train_seed(config: AssistTrainingConfig) -> tuple[int, FileBundle]:
    """One seed's run in a worker, in a temporary folder: (seed, everything the run wrote)."""
    with tempfile.TemporaryDirectory(prefix=f"glovebox_seed{config.seed}_") as scratch:
        run = train_assist(
            config,
            Path(scratch) / "run",
            progress=False,
            model_file=_SEED_WORKER.get("model"),
            arbiter_file=_SEED_WORKER.get("arbiter"),
        )
        return config.seed, FileBundle.of(run)


def _seed_run(folder: Path, seed: int, *, trained: bool) -> SeedRun:
    from agents.learned.curves import evaluations

    steps, returns, success = evaluations(folder)
    if not len(steps):
        return SeedRun(seed, folder, trained, None, math.nan, math.nan)
    return SeedRun(seed, folder, trained, int(steps[-1]), float(returns[-1]), float(success[-1]))


def _write_seeds_table(path: Path, runs: Sequence[SeedRun]) -> None:
    """``path`` (CSV: seed, steps, final_return, final_success; blanks without an evaluation), atomically."""

    def write(stream: Any) -> None:
        writer = csv.writer(stream)
        writer.writerow(["seed", "steps", "final_return", "final_success"])
        for run in runs:
            if run.steps is None:
                writer.writerow([run.seed, "", "", ""])
            else:
                writer.writerow([run.seed, run.steps, run.final_return, run.final_success])

    write_atomic(path, write)


def train_seeds(
    config: AssistTrainingConfig,
    seeds: Sequence[int],
    out: Path,
    *,
    overwrite: bool = False,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    progress: bool = True,
) -> list[SeedRun]:
    """Train ``config`` once per seed, each into ``out/seed{seed}``; the runs in ``seeds``' order.

    Each seed is a job on ``backend`` (:data:`scaleout.BACKENDS`) with ``workers`` processes or
    Ray CPUs (``ray_address``: a cluster to join); each job runs its own ``config.n_envs`` env
    processes. The model and arbiter files travel to the workers by value; a worker trains into
    a temporary folder and sends everything back, and this process installs it as
    ``out/seed{seed}`` atomically (a complete run or none). A seed whose folder already holds a
    finished run (policy.zip and settings.json) is kept unless ``overwrite``, which trains it
    again and replaces the folder whole. Then ``out/seeds.csv`` (:data:`SEEDS_TABLE`) lists
    every seed's final held-out evaluation. Seeds that raise are listed in
    :class:`scaleout.JobsFailedError` once the others are installed (no table then; a rerun
    trains only the missing seeds).
    """
    seeds = [int(seed) for seed in seeds]
    if not seeds:
        raise ConfigurationError("--seeds must name at least one seed")
    repeated = sorted({seed for seed in seeds if seeds.count(seed) > 1})
    if repeated:
        raise ConfigurationError(f"seeds {repeated} are given more than once")
    if out.exists() and not out.is_dir():
        raise ConfigurationError(f"{out} is a file, not a folder")
    todo = []
    for seed in seeds:
        folder = seed_folder(out, seed)
        if _finished(folder) and not overwrite:
            continue
        if folder.exists() and any(folder.iterdir()) and not overwrite:
            raise ConfigurationError(
                f"{folder} holds something other than a finished run; move it or pass --overwrite (which replaces it)"
            )
        todo.append(replace(config, seed=seed))
    # On Ray a seed holds a CPU for each of its env processes.
    runner = Backend(backend, workers=workers, address=ray_address, cpus_per_job=config.n_envs)
    if todo:
        runner.check_available()
        # Bad settings (the model file, the arbiter file) fail here, once, before any job runs.
        GloveboxAssistEnv(**config.env_kwargs(personas=TRAINING_PERSONAS)).close()
    out.mkdir(parents=True, exist_ok=True)

    def install(index: int, result: tuple[int, FileBundle]) -> None:
        seed, bundle = result
        bundle.install(seed_folder(out, seed))

    run_jobs(
        _train_seed,
        todo,
        install,
        backend=runner,
        setup=_init_seed_worker,
        setup_args=(
            None if config.model_path is None else FileBundle.of(config.model_path),
            None if config.arbiter_path is None else FileBundle.of(config.arbiter_path),
        ),
        desc="assist seeds",
        unit="seed",
        progress=progress,
        done_before=len(seeds) - len(todo),
        describe=lambda job: f"seed {job.seed}",
    )
    trained = {job.seed for job in todo}
    runs = [_seed_run(seed_folder(out, seed), seed, trained=seed in trained) for seed in seeds]
    _write_seeds_table(out / SEEDS_TABLE, runs)
    return runs
