"""GloveboxAssist-v0: API, checkers, the residual's zero action, continuity, rewards, bad input."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import glovebox_env  # noqa: F401  (registers the envs)
from agents.autocomplete.arbiter import load_arbiter_params
from agents.autocomplete.shipped import SHIPPED_ARBITER_PATH, SHIPPED_MODEL_PATH
from agents.episode.effort_episode import EpisodeMetrics, run_episode
from agents.episode.hooks import RecognizerSource
from agents.learned.assist_env import GloveboxAssistEnv
from agents.learned.observation import observation_size
from agents.learned.reward import REWARD_TERMS
from glovebox_env.errors import ConfigurationError, InvalidActionError
from glovebox_env.operators import NAMED_PERSONAS
from glovebox_env.tasks.registry import PAPER_TASKS
from intent.model import IntentModel
from intent.online import OnlineRecognizer


@pytest.fixture(scope="module")
def residual_env() -> GloveboxAssistEnv:
    return GloveboxAssistEnv(task="place_floor", mode="residual")


@pytest.fixture(scope="module")
def direct_env() -> GloveboxAssistEnv:
    return GloveboxAssistEnv(task="place_floor", mode="direct")


@pytest.mark.integration
@pytest.mark.parametrize("mode", ["residual", "direct"])
def test_passes_gymnasium_and_sb3_env_checkers(mode: str) -> None:
    env = gym.make("GloveboxAssist-v0", task="place_floor", mode=mode)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=False)
    assert env.action_space.shape == ((4,) if mode == "residual" else (5,))
    assert env.observation_space.shape == (observation_size(7),)
    env.close()


@pytest.mark.integration
def test_the_arbitration_env_over_all_tasks_passes_both_checkers() -> None:
    env = gym.make("GloveboxAssist-v0", mode="arbitration", tasks=list(PAPER_TASKS), variability="realistic")
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=False)
    assert env.action_space.shape == (1 + len(PAPER_TASKS),)
    assert env.observation_space.shape == (observation_size(7),)
    drawn = set()
    for seed in range(12):
        drawn.add(env.reset(seed=seed)[1]["task"])
    assert len(drawn) >= 4  # tasks are drawn per episode
    env.close()


def _arbitration_episode(action: np.ndarray, *, task: str, persona: str, seed: int, limit_s: float) -> EpisodeMetrics:
    env = GloveboxAssistEnv(mode="arbitration", tasks=list(PAPER_TASKS), variability="realistic", limit_s=limit_s)
    observation, info = env.reset(seed=seed, options={"persona": persona, "task": task})
    assert info["task"] == task
    blind = [observation[60:64]]
    done = False
    while not done:
        observation, _, terminated, truncated, _ = env.step(action)
        blind.append(observation[60:64])
        done = terminated or truncated
    # The operator's goal point and coverage are not the arbitration policy's to see.
    assert not np.any(blind)
    metrics = env.episode_metrics(condition="intent")
    env.close()
    return metrics


@pytest.mark.integration
def test_zero_arbitration_is_the_rule_based_assist_and_a_preference_commits_early() -> None:
    """The zero action is the study's intent episode at realistic; a task preference moves the takeover."""
    arbiter = load_arbiter_params(SHIPPED_ARBITER_PATH)
    intent = RecognizerSource(OnlineRecognizer(IntentModel.load(SHIPPED_MODEL_PATH)))
    persona, seed, task = "stretcher", 2, "post_in"
    expected = run_episode(
        task=task,
        persona=NAMED_PERSONAS[persona],
        condition="intent",
        seed=seed,
        intent=intent,
        arbiter_params=arbiter,
        variability="realistic",
        limit_s=40.0,
    )
    zero = np.zeros(1 + len(PAPER_TASKS))
    got = _arbitration_episode(zero, task=task, persona=persona, seed=seed, limit_s=40.0)
    assert expected.success and expected.engagements >= 1
    for name, value in expected.row().items():
        same = value == got.row()[name] or (isinstance(value, float) and np.isnan(value) and np.isnan(got.row()[name]))
        assert same, (name, value, got.row()[name])
    # Preferring the operator's task from the first decision commits before the recogniser is sure.
    right = zero.copy()
    right[1 + PAPER_TASKS.index(task)] = 1.0
    early = _arbitration_episode(right, task=task, persona=persona, seed=seed, limit_s=40.0)
    assert early.wrong_takeovers == 0 and early.success
    assert early.takeover_latency_s < expected.takeover_latency_s - 1.0
    assert early.master_path_m < expected.master_path_m
    # Preferring another task commits to it: a wrong takeover, counted as the rule counts one.
    wrong = zero.copy()
    wrong[1 + PAPER_TASKS.index("post_out")] = 1.0
    assert _arbitration_episode(wrong, task=task, persona=persona, seed=seed, limit_s=10.0).wrong_takeovers >= 1


@pytest.mark.integration
def test_zero_residual_is_the_rule_based_assist() -> None:
    """The residual's zero action reproduces the study's intent episode exactly (same seed and persona)."""
    persona = NAMED_PERSONAS["stretcher"]
    intent = RecognizerSource(OnlineRecognizer(IntentModel.load(SHIPPED_MODEL_PATH)))
    expected = run_episode(
        task="place_floor",
        persona=persona,
        condition="intent",
        seed=3,
        intent=intent,
        arbiter_params=load_arbiter_params(SHIPPED_ARBITER_PATH),
        limit_s=40.0,
    )
    env = GloveboxAssistEnv(task="place_floor", mode="residual", limit_s=40.0)
    env.reset(seed=3, options={"persona": "stretcher"})
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(np.zeros(4))
        done = terminated or truncated
    got = env.episode_metrics(condition="intent")
    assert expected.success and expected.engagements >= 1
    for name, value in expected.row().items():
        same = value == got.row()[name] or (isinstance(value, float) and np.isnan(value) and np.isnan(got.row()[name]))
        assert same, (name, value, got.row()[name])


@pytest.mark.integration
def test_reward_is_the_sum_of_its_terms_and_unassisted_costs_effort(direct_env: GloveboxAssistEnv) -> None:
    direct_env.reset(seed=0, options={"persona": "steady"})
    never = np.array([-1.0, 0.0, 0.0, 0.0, 0.0])  # asks for weight 0: the operator alone
    effort = deviation = 0.0
    for _ in range(30):
        _, reward, terminated, truncated, info = direct_env.step(never)
        terms = [info[f"reward_{name}"] for name in REWARD_TERMS]
        assert reward == pytest.approx(sum(terms))
        assert info["reward_time"] == pytest.approx(-0.1)  # 10 control steps of 10 ms at 1 per s
        assert info["assist_weight"] == 0.0 and info["assist_task"] is None
        effort += info["reward_effort"]
        deviation += info["reward_deviation"]
        if terminated or truncated:
            break
    assert effort < 0.0  # the operator moved the handle
    assert deviation == 0.0  # no assist share, nothing to deviate from


def _record_targets(env: GloveboxAssistEnv) -> list[np.ndarray]:
    """Patch the inner env's step to log the commanded TCP target after every control step."""
    targets: list[np.ndarray] = []
    inner = env.glovebox
    step = inner.step

    def logged(action: np.ndarray):  # type: ignore[no-untyped-def]
        result = step(action)
        targets.append(np.array(inner.teleop.controller.commanded_position_world_m))
        return result

    inner.step = logged  # type: ignore[method-assign]
    return targets


@pytest.mark.integration
@pytest.mark.parametrize("mode", ["direct", "residual", "arbitration"])
def test_random_policies_never_make_the_target_jump(mode: str) -> None:
    """Weight ramps, offset slew and re-anchoring keep the arm's target continuous under any action."""
    env = GloveboxAssistEnv(task="grid_survey", mode=mode, limit_s=15.0)
    targets = _record_targets(env)
    env.reset(seed=5, options={"persona": "brisk"})
    rng = np.random.default_rng(0)
    weights = []
    done = False
    while not done:
        action = rng.uniform(-1.0, 1.0, size=env.action_space.shape)
        _, _, terminated, truncated, info = env.step(action)
        weights.append(info["assist_weight"])
        done = terminated or truncated
    steps = np.linalg.norm(np.diff(np.array(targets), axis=0), axis=1)
    # The slave's rate limit allows 0.25 m/s x 10 ms = 2.5 mm; a jump would be far larger.
    assert steps.max() < 0.006
    assert max(weights) > 0.0  # the random policy did take a share of the arm


@pytest.mark.integration
def test_seeded_episodes_repeat_and_personas_are_drawn_from_the_list(residual_env: GloveboxAssistEnv) -> None:
    first, _ = residual_env.reset(seed=11)
    persona = residual_env.persona_name
    a = [residual_env.step(np.full(4, 0.3))[0] for _ in range(5)]
    second, _ = residual_env.reset(seed=11)
    b = [residual_env.step(np.full(4, 0.3))[0] for _ in range(5)]
    assert residual_env.persona_name == persona
    np.testing.assert_array_equal(first, second)
    np.testing.assert_array_equal(np.array(a), np.array(b))
    drawn = set()
    for seed in range(12):
        residual_env.reset(seed=seed)
        drawn.add(residual_env.persona_name)
    assert drawn <= {"steady", "brisk", "cautious", "clutch_happy"} and len(drawn) > 1


@pytest.mark.integration
def test_episode_cycle_repeats_the_same_episodes() -> None:
    env = GloveboxAssistEnv(task="place_floor", episode_cycle=[["shaky", 7], ["stretcher", 8]])
    seen = []
    for _ in range(3):
        observation, _ = env.reset()
        seen.append((env.persona_name, observation.copy()))
    env.restart_cycle()
    again, _ = env.reset()
    assert [name for name, _ in seen] == ["shaky", "stretcher", "shaky"]
    np.testing.assert_array_equal(again, seen[0][1])


@pytest.mark.integration
def test_vectorised_with_gymnasium_and_sb3_subprocesses() -> None:
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    vector = gym.make_vec("GloveboxAssist-v0", num_envs=2, vectorization_mode="sync", task="place_floor")
    observations, _ = vector.reset(seed=0)
    assert observations.shape == (2, observation_size(7))
    observations, rewards, _, _, _ = vector.step(np.zeros((2, 4), dtype=np.float32))
    assert rewards.shape == (2,) and np.all(np.isfinite(observations))
    vector.close()
    subprocesses = make_vec_env(
        "agents.learned:GloveboxAssist-v0",  # the module prefix registers the env in each worker
        n_envs=2,
        seed=0,
        env_kwargs={"task": "place_floor"},
        vec_env_cls=SubprocVecEnv,
        vec_env_kwargs={"start_method": "spawn"},
    )
    observations = subprocesses.reset()
    observations, rewards, _, _ = subprocesses.step(np.zeros((2, 4), dtype=np.float32))
    assert observations.shape == (2, observation_size(7)) and np.all(np.isfinite(rewards))
    subprocesses.close()


def test_bad_actions_and_settings_are_named(residual_env: GloveboxAssistEnv) -> None:
    residual_env.reset(seed=0)
    with pytest.raises(InvalidActionError, match="NaN"):
        residual_env.step(np.array([0.0, np.nan, 0.0, 0.0]))
    with pytest.raises(InvalidActionError, match="shape"):
        residual_env.step(np.zeros(5))
    with pytest.raises(ConfigurationError, match="mode"):
        GloveboxAssistEnv(mode="autopilot")
    with pytest.raises(ConfigurationError, match="personas"):
        GloveboxAssistEnv(personas=("nobody",))
    with pytest.raises(ConfigurationError, match="seven tasks"):
        GloveboxAssistEnv(task="free")
    with pytest.raises(ConfigurationError, match="reward weights"):
        GloveboxAssistEnv(reward_weights={"succes": 1.0})
    with pytest.raises(ConfigurationError, match="unknown fidelity 'coarse'"):
        GloveboxAssistEnv(fidelity="coarse")
    with pytest.raises(ConfigurationError, match="persona"):
        residual_env.reset(seed=0, options={"persona": "nobody"})
    with pytest.raises(InvalidActionError, match="action must be numbers"):
        residual_env.step("abc")
    with pytest.raises(ConfigurationError, match="a list of persona names, got the string 'steady'"):
        GloveboxAssistEnv(personas="steady")
    with pytest.raises(ConfigurationError, match="limit_s must be a positive number of seconds, got '60'"):
        GloveboxAssistEnv(limit_s="60")
    with pytest.raises(ConfigurationError, match="decision_period_steps must be a positive int, got True"):
        GloveboxAssistEnv(decision_period_steps=True)
    assert GloveboxAssistEnv(decision_period_steps=np.int64(5)).decision_period_steps == 5
    with pytest.raises(ConfigurationError, match="a list of task names, got the string 'post_in'"):
        GloveboxAssistEnv(tasks="post_in")
    with pytest.raises(ConfigurationError, match=r"the direct mode drives one task"):
        GloveboxAssistEnv(mode="direct", tasks=["post_in", "post_out"])
    with pytest.raises(ConfigurationError, match="unknown variability"):
        GloveboxAssistEnv(variability="wild")
    with pytest.raises(ConfigurationError, match=r"entries are \[persona, seed\] or \[persona, seed, task\]"):
        GloveboxAssistEnv(episode_cycle=[["steady"]])
    with pytest.raises(ConfigurationError, match="task 'post_in' is not one of this env's tasks"):
        residual_env.reset(seed=0, options={"task": "post_in"})


@pytest.mark.integration
def test_the_residual_pays_for_its_correction_and_the_zero_action_does_not(residual_env: GloveboxAssistEnv) -> None:
    residual_env.reset(seed=1)
    info = residual_env.step(np.full(4, 0.55))[4]
    assert info["reward_correction"] == pytest.approx(-4 * 0.5**2)  # (0.55 - 0.1) / 0.9 = 0.5 after the dead band
    info = residual_env.step(np.full(4, -0.09))[4]  # inside the dead band: the rule as it is
    assert info["reward_correction"] == 0.0 and residual_env.assist.gate == 1.0
