"""Learned assists: tiny-budget PPO and SAC training end to end, save/load, bad folders, the study condition."""

from __future__ import annotations

import csv
import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from agents.cli.main import main
from agents.learned.assist_env import GloveboxAssistEnv
from agents.learned.policy import LearnedAssistPolicy
from agents.learned.training import AssistTrainingConfig, save_policy, train_assist
from glovebox_env.errors import ConfigurationError

#: Short episodes keep the tiny runs (and their held-out evaluations) to seconds.
TINY_LIMIT_S = 3.0


def _tiny_config(algo: str) -> AssistTrainingConfig:
    # PPO trains at the fast fidelity on two env processes, SAC at the reference on one: both
    # fidelities and both kinds of vector env are covered end to end.
    return AssistTrainingConfig(
        algo=algo,
        task="grid_survey",
        steps=64,
        n_envs=2 if algo == "ppo" else 1,
        eval_every_steps=32,
        checkpoint_every_steps=32,
        limit_s=TINY_LIMIT_S,
        fidelity="fast" if algo == "ppo" else "reference",
        variability="low",
    )


#: The tiny arbitration run's tasks: two whose starts look alike.
ARBITRATION_TASKS = ("post_in", "post_out")


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("assists")
    runs = {algo: train_assist(_tiny_config(algo), root / algo, progress=False) for algo in ("ppo", "sac")}
    arbitration = dataclasses.replace(
        _tiny_config("ppo"), mode="arbitration", tasks=ARBITRATION_TASKS, variability="realistic", n_envs=1
    )
    runs["arbitration"] = train_assist(arbitration, root / "arbitration", progress=False)
    return runs


@pytest.mark.integration
@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_tiny_training_writes_a_complete_folder(trained: dict[str, Path], algo: str) -> None:
    out = trained[algo]
    for name in ("policy.zip", "normalization.npz", "vecnormalize.pkl", "settings.json", "best/best_model.zip"):
        assert (out / name).is_file(), name
    assert sorted(path.name for path in (out / "checkpoints").glob(f"{algo}_*_steps.zip"))
    assert list((out / "tensorboard").rglob("events.out.tfevents.*"))
    settings = json.loads((out / "settings.json").read_text())
    assert settings["algo"] == algo and settings["trained_steps"] >= 64
    assert settings["learn_wall_s"] > 0.0
    assert settings["env"]["task"] == "grid_survey" and settings["env"]["mode"] == "residual"
    assert settings["env"]["tasks"] is None and settings["env"]["variability"] == "low"
    assert settings["env"]["fidelity"] == ("fast" if algo == "ppo" else "reference")
    assert set(settings["env"]["personas"]) == {"steady", "brisk", "cautious", "clutch_happy"}
    assert set(settings["reference_returns"]) == {"unassisted", "rule-based"}
    evaluations = np.load(out / "eval" / "evaluations.npz")
    assert evaluations["results"].shape == (2, 4)  # at 32 and 64 steps, 2 held-out personas x 2 seeds
    with (out / "learning_curve.csv").open() as stream:
        sources = [row["source"] for row in csv.DictReader(stream)]
    assert sources.count("eval") == 2 and "reference:rule-based" in sources
    assert (out / "learning_curve.png").stat().st_size > 0


@pytest.mark.integration
@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_save_then_load_gives_identical_deterministic_actions(tmp_path: Path, algo: str) -> None:
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    kwargs = {"task": "grid_survey", "mode": "residual", "limit_s": TINY_LIMIT_S}
    venv = VecNormalize(DummyVecEnv([lambda: GloveboxAssistEnv(**kwargs)]))
    if algo == "ppo":
        model = PPO("MlpPolicy", venv, n_steps=16, batch_size=16, seed=0, device="cpu")
    else:
        model = SAC("MlpPolicy", venv, learning_starts=8, batch_size=8, buffer_size=100, seed=0, device="cpu")
    model.learn(total_timesteps=32)
    env = GloveboxAssistEnv(**kwargs)
    observations = []
    for seed in range(3):
        observation, _ = env.reset(seed=seed)
        observations.append(observation)
        observations.append(env.step(np.full(4, 0.2))[0])
    before = [model.predict(venv.normalize_obs(obs), deterministic=True)[0] for obs in observations]
    save_policy(model=model, venv=venv, out=tmp_path, settings={"algo": algo, "env": kwargs})
    loaded = LearnedAssistPolicy.load(tmp_path)
    after = [loaded.act(obs) for obs in observations]
    np.testing.assert_array_equal(np.array(before), np.array(after))
    assert np.ptp(np.array(after), axis=0).max() > 0.0  # the actions depend on the observation
    assert loaded.make_env().limit_s == TINY_LIMIT_S  # the env settings travel with the policy


@pytest.mark.integration
def test_bad_folders_are_named_and_nothing_is_overwritten(trained: dict[str, Path], tmp_path: Path) -> None:
    source = trained["ppo"]
    with pytest.raises(ConfigurationError, match=r"settings\.json is missing"):
        LearnedAssistPolicy.load(tmp_path)
    broken = tmp_path / "broken"
    broken.mkdir()
    for name in ("settings.json", "normalization.npz"):
        (broken / name).write_bytes((source / name).read_bytes())
    (broken / "policy.zip").write_bytes((source / "policy.zip").read_bytes()[:200])
    with pytest.raises(ConfigurationError, match=r"policy\.zip is not a readable PPO model"):
        LearnedAssistPolicy.load(broken)
    (broken / "policy.zip").write_bytes((source / "policy.zip").read_bytes())
    np.savez(broken / "normalization.npz", mean=np.zeros(5), var=np.ones(5), clip_obs=10.0, epsilon=1e-8)
    with pytest.raises(ConfigurationError, match="statistics for a"):
        LearnedAssistPolicy.load(broken)
    (broken / "settings.json").write_text("{not json")
    with pytest.raises(ConfigurationError, match="not a train-assist settings file"):
        LearnedAssistPolicy.load(broken)
    with pytest.raises(ConfigurationError, match=r"unknown tasks \['nonsense'\]"):
        AssistTrainingConfig(task="nonsense")
    with pytest.raises(ConfigurationError, match=r"unknown tasks \['free'\]"):
        AssistTrainingConfig(mode="arbitration", tasks=("post_in", "free"))
    with pytest.raises(ConfigurationError, match="tasks must name at least one task"):
        AssistTrainingConfig(tasks=())
    with pytest.raises(ConfigurationError, match="the direct mode drives one task"):
        AssistTrainingConfig(mode="direct", tasks=("post_in", "post_out"))
    with pytest.raises(ConfigurationError, match="unknown variability"):
        AssistTrainingConfig(variability="wild")
    with pytest.raises(ConfigurationError, match="unknown fidelity 'coarse'"):
        AssistTrainingConfig(fidelity="coarse")
    for damage, message in (
        (lambda env: env.update(bogus_kw=1), r"env settings \['bogus_kw'\] are not GloveboxAssist-v0 arguments"),
        (lambda env: env.pop("task"), r"the env settings lack \['task'\]"),
    ):
        settings = json.loads((source / "settings.json").read_text())
        damage(settings["env"])
        (broken / "settings.json").write_text(json.dumps(settings))
        with pytest.raises(ConfigurationError, match=message):
            LearnedAssistPolicy.load(broken)
    kept = (source / "policy.zip").read_bytes()
    with pytest.raises(ConfigurationError, match="already holds a trained policy"):
        train_assist(_tiny_config("ppo"), source, progress=False)
    assert (source / "policy.zip").read_bytes() == kept


@pytest.mark.integration
def test_overwrite_moves_the_earlier_run_aside_and_touches_nothing_else(tmp_path: Path) -> None:
    from agents.learned.training import REPLACED_RUN, RUN_OUTPUTS, _check_out

    # A project folder with folders of the same names but no train-assist run: left alone.
    (tmp_path / "eval").mkdir()
    (tmp_path / "eval" / "mine.txt").write_text("the user's")
    assert _check_out(tmp_path, overwrite=True) is None
    assert (tmp_path / "eval" / "mine.txt").exists()
    for name in RUN_OUTPUTS:
        if "." in name:
            (tmp_path / name).write_text("old")
        elif name != "eval":
            (tmp_path / name).mkdir()
            (tmp_path / name / "old.zip").write_text("old")
    (tmp_path / "notes.txt").write_text("the user's")
    with pytest.raises(ConfigurationError, match="already holds a trained policy"):
        _check_out(tmp_path, overwrite=False)
    replaced = _check_out(tmp_path, overwrite=True)
    assert replaced == tmp_path / REPLACED_RUN
    assert sorted(path.name for path in tmp_path.iterdir()) == [REPLACED_RUN, "notes.txt"]
    assert sorted(path.name for path in replaced.iterdir()) == sorted(RUN_OUTPUTS)  # kept until the new run saves
    (tmp_path / "policy.zip").write_text("new")
    with pytest.raises(ConfigurationError, match="an earlier --overwrite replaced and did not finish"):
        _check_out(tmp_path, overwrite=True)
    interrupted = tmp_path / "interrupted"
    (interrupted / "eval").mkdir(parents=True)
    (interrupted / "eval" / "evaluations.npz").write_text("")
    with pytest.raises(ConfigurationError, match=r"an interrupted run's outputs \['eval'\]"):
        _check_out(interrupted, overwrite=False)
    (tmp_path / "file").write_text("")
    with pytest.raises(ConfigurationError, match="is a file, not a folder"):
        _check_out(tmp_path / "file", overwrite=True)


@pytest.mark.integration
def test_evaluate_runs_the_learned_assist_as_a_study_condition(
    trained: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The PPO policy trained at the fast fidelity; the study judges it at the reference clocks.
    timesteps: list[float] = []
    make_env = LearnedAssistPolicy.make_env

    def recording_make_env(self: LearnedAssistPolicy, **kwargs: object) -> GloveboxAssistEnv:
        env: GloveboxAssistEnv = make_env(self, **kwargs)  # type: ignore[arg-type]
        timesteps.append(float(env.glovebox.physics.model.opt.timestep))
        return env

    monkeypatch.setattr(LearnedAssistPolicy, "make_env", recording_make_env)
    out = tmp_path / "study"
    code = main(
        [
            "evaluate",
            "--assist",
            str(trained["ppo"]),
            "--tasks",
            "place_floor",
            "--personas",
            "stretcher",
            "--conditions",
            "unassisted,learned",
            "--seeds",
            "1",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert code == 0
    with (out / "episodes.csv").open() as stream:
        rows = {row["condition"]: row for row in csv.DictReader(stream)}
    assert set(rows) == {"unassisted", "learned"}
    assert rows["learned"]["task"] == "place_floor" and rows["learned"]["persona"] == "stretcher"
    assert float(rows["learned"]["completion_time_s"]) > 0.0
    assert timesteps == [0.0005]
    goal = json.loads((out / "goal_learned.json").read_text())
    assert 0.0 <= goal["success_rate"] <= 1.0


@pytest.mark.integration
def test_a_tiny_arbitration_run_is_a_policy_that_evaluate_runs_on_its_tasks(
    trained: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = trained["arbitration"]
    settings = json.loads((out / "settings.json").read_text())
    assert settings["env"]["mode"] == "arbitration" and settings["env"]["tasks"] == list(ARBITRATION_TASKS)
    assert settings["env"]["variability"] == "realistic"
    evaluations = np.load(out / "eval" / "evaluations.npz")
    assert evaluations["results"].shape == (2, 4)  # 2 tasks x 2 held-out personas, one seed each
    policy = LearnedAssistPolicy.load(out)
    assert policy.tasks == ARBITRATION_TASKS and policy.variability == "realistic"
    assert policy.act(np.zeros(policy.model.observation_space.shape, dtype=np.float32)).shape == (8,)
    # The study runs it on the tasks and at the operators' level it was trained on.
    study = tmp_path / "study"
    argv = ["evaluate", "--assist", str(out), "--personas", "shaky", "--conditions", "unassisted,learned"]
    assert main([*argv, "--seeds", "1", "--out", str(study), "--quiet"]) == 0
    assert "on post_in,post_out (operators at realistic)" in capsys.readouterr().out
    with (study / "episodes.csv").open() as stream:
        rows = list(csv.DictReader(stream))
    assert {(row["task"], row["condition"]) for row in rows} == {
        (task, condition) for task in ARBITRATION_TASKS for condition in ("unassisted", "learned")
    }
    # Operators at another level than the training's are refused, naming both.
    with pytest.raises(SystemExit) as exit_info:
        main([*argv, "--variability", "low", "--out", str(tmp_path / "other"), "--quiet"])
    assert exit_info.value.code == 2
    assert "trained against operators at 'realistic'; the study's are at 'low'" in capsys.readouterr().err


def test_learned_condition_without_a_policy_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["evaluate", "--conditions", "learned", "--tasks", "place_floor", "--out", str(tmp_path), "--quiet"])
    assert exit_info.value.code == 2
    assert "needs --assist" in capsys.readouterr().err


def test_train_assist_takes_a_fidelity_by_name(capsys: pytest.CaptureFixture[str]) -> None:
    from agents.cli.main import build_parser

    args = build_parser().parse_args(["train-assist", "--out", "runs/x", "--fidelity", "fast"])
    assert args.fidelity == "fast"
    assert build_parser().parse_args(["train-assist", "--out", "runs/x"]).fidelity == "reference"
    with pytest.raises(SystemExit):
        build_parser().parse_args(["train-assist", "--out", "runs/x", "--fidelity", "coarse"])
    assert "invalid choice: 'coarse'" in capsys.readouterr().err


@pytest.mark.integration
def test_a_finished_overwrite_keeps_only_the_new_run(trained: dict[str, Path], tmp_path: Path) -> None:
    import shutil

    from agents.learned.training import REPLACED_RUN

    out = tmp_path / "again"
    shutil.copytree(trained["ppo"], out)
    (out / "checkpoints" / "ppo_999999_steps.zip").write_text("a checkpoint the new run does not write")
    old_settings = json.loads((out / "settings.json").read_text())
    config = dataclasses.replace(_tiny_config("ppo"), seed=7, eval_every_steps=10_000)
    train_assist(config, out, progress=False, overwrite=True)
    assert not (out / REPLACED_RUN).exists()
    assert not (out / "checkpoints" / "ppo_999999_steps.zip").exists()
    assert not (out / "eval" / "evaluations.npz").exists()  # no evaluation in 64 steps, and none left from before
    settings = json.loads((out / "settings.json").read_text())
    assert settings["training"]["seed"] == 7 != old_settings["training"]["seed"]


@pytest.mark.integration
def test_seeds_train_on_two_workers_into_their_folders_and_a_rerun_keeps_them(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from agents.autocomplete.shipped import SHIPPED_ARBITER_PATH, SHIPPED_MODEL_PATH
    from agents.learned import training
    from agents.learned.training import SEEDS_TABLE, train_seeds

    out = tmp_path / "seeds"
    # Each local worker starts env processes of its own (n_envs 2); files given by path travel as bundles.
    files = {"model_path": str(SHIPPED_MODEL_PATH), "arbiter_path": str(SHIPPED_ARBITER_PATH)}
    config = dataclasses.replace(_tiny_config("ppo"), n_envs=2, **files)
    runs = train_seeds(config, [1, 0], out, workers=2, progress=False)
    assert [(run.seed, run.trained, run.steps) for run in runs] == [(1, True, 64), (0, True, 64)]
    for seed in (0, 1):
        folder = out / f"seed{seed}"
        assert (folder / "policy.zip").is_file() and (folder / "eval" / "evaluations.npz").is_file()
        settings = json.loads((folder / "settings.json").read_text())
        assert settings["training"]["seed"] == seed
        # settings.json names the files the driver gave, not the workers' copies.
        assert {name: settings["env"][name] for name in files} == files
    assert sorted(path.name for path in out.iterdir()) == ["seed0", "seed1", SEEDS_TABLE]  # no staging left
    with (out / SEEDS_TABLE).open() as stream:
        rows = list(csv.DictReader(stream))
    assert [row["seed"] for row in rows] == ["1", "0"] and all(row["steps"] == "64" for row in rows)
    # The command into the same folder trains neither seed again.
    monkeypatch.setattr(training, "_train_seed", lambda job: pytest.fail(f"seed {job.seed} trained again"))
    (out / SEEDS_TABLE).unlink()
    assert (
        main(["train-assist", "--seeds", "0,1", "--workers", "2", "--steps", "64", "--out", str(out), "--quiet"]) == 0
    )
    printed = capsys.readouterr().out
    assert "seed 0: held-out evaluation at 64 steps" in printed and printed.count("(already trained, kept)") == 2
    with (out / SEEDS_TABLE).open() as stream:
        assert [row["seed"] for row in csv.DictReader(stream)] == ["0", "1"]
    # --seed and --seeds together are refused.
    with pytest.raises(SystemExit) as exit_info:
        main(["train-assist", "--seed", "0", "--seeds", "0,1", "--out", str(out)])
    assert exit_info.value.code == 2
    assert "not allowed with argument --seed" in capsys.readouterr().err


@pytest.mark.integration
def test_an_assist_bundle_carries_the_files_its_env_names(trained: dict[str, Path], tmp_path: Path) -> None:
    """A worker with no shared filesystem rebuilds the trained env from copies sent by value."""
    from agents.autocomplete.shipped import SHIPPED_MODEL_PATH
    from agents.learned.policy import AssistBundle, LearnedAssistPolicy

    folder = tmp_path / "assist"
    shutil.copytree(trained["ppo"], folder)
    model = tmp_path / "own_model.pt"
    shutil.copyfile(SHIPPED_MODEL_PATH, model)
    settings = json.loads((folder / "settings.json").read_text())
    settings["env"]["model_path"] = str(model)
    (folder / "settings.json").write_text(json.dumps(settings))
    bundle = AssistBundle.of(folder)
    shutil.rmtree(folder)
    model.unlink()  # gone on "this machine": the worker has only the bundle
    policy = bundle.load()
    copied = Path(policy.env_kwargs["model_path"])
    assert copied.read_bytes() == SHIPPED_MODEL_PATH.read_bytes() and copied.parent != tmp_path
    original = LearnedAssistPolicy.load(trained["ppo"])
    observation = np.zeros(original.normalizer.mean.shape)
    assert np.array_equal(policy.act(observation), original.act(observation))
    policy.make_env().close()  # the env builds from the copies
