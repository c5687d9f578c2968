"""The one episode loop: hook order, stopping, limits, and the same rollout as a hand-written loop."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import glovebox_env
from glovebox_env.action_layout import ACTION_CLUTCH, ACTION_DEADMAN, ACTION_GRIPPER, ACTION_SIZE, resting_action
from glovebox_env.episode import DEFAULT_MAX_STEPS, Episode, EpisodeHook
from glovebox_env.operators import NAMED_PERSONAS, HumanOperator


class CountingEnv(gym.Env):
    """Terminates after ``length`` steps; logs every step into ``log``."""

    observation_space = gym.spaces.Box(-np.inf, np.inf, (1,))
    action_space = gym.spaces.Box(-1.0, 1.0, (ACTION_SIZE,))

    def __init__(self, log: list[str], length: int = 5) -> None:
        self.log = log
        self.length = length
        self.count = 0

    def step(self, action: Any) -> tuple[dict, float, bool, bool, dict]:
        self.count += 1
        self.log.append(f"env.step {self.count}")
        return {"count": np.array([self.count])}, 0.0, self.count >= self.length, False, {"count": self.count}


class LoggingHook(EpisodeHook):
    def __init__(self, name: str, log: list[str], *, stop_before: int | None = None) -> None:
        self.name, self.log, self.stop_before = name, log, stop_before

    def on_start(self, episode: Episode) -> None:
        self.log.append(f"{self.name}.on_start")

    def before_step(self, episode: Episode) -> None:
        self.log.append(f"{self.name}.before {episode.steps}")
        if self.stop_before is not None and episode.steps == self.stop_before:
            episode.stop("enough")

    def after_step(self, episode: Episode) -> None:
        self.log.append(f"{self.name}.after {episode.info['count']}")


def episode_with(log: list[str], *, length: int = 5, **hook_args: Any) -> Episode:
    def driver(observation: dict) -> np.ndarray:
        log.append("driver")
        return np.full(ACTION_SIZE, float(observation["count"][0]))

    env = CountingEnv(log, length)
    hooks = [LoggingHook("a", log, **hook_args), LoggingHook("b", log)]
    return Episode(env, observation={"count": np.array([0])}, info={"count": 0}, driver=driver, hooks=hooks)


def test_hooks_run_in_order_around_the_driver_and_the_step():
    log: list[str] = []
    episode = episode_with(log)
    assert np.all(episode.action == 0.0)  # no action before the first step
    episode.step()
    assert log == [
        "a.on_start",
        "b.on_start",
        "a.before 0",
        "b.before 0",
        "driver",
        "env.step 1",
        "a.after 1",
        "b.after 1",
    ]
    episode.step()
    assert episode.steps == 2 and np.all(episode.action == 1.0)  # the action came from the last observation


def test_run_ends_on_termination_and_a_finished_episode_refuses_to_step():
    log: list[str] = []
    episode = episode_with(log, length=3).run()
    assert episode.steps == 3 and episode.terminated and episode.done
    with pytest.raises(RuntimeError, match="terminated"):
        episode.step()


def test_a_hook_stopping_before_the_step_leaves_the_env_unstepped():
    log: list[str] = []
    episode = episode_with(log, stop_before=2).run()
    assert episode.steps == 2 and episode.stop_reason == "enough" and not episode.terminated
    assert log.count("driver") == 2 and "env.step 3" not in log


def test_run_honours_max_steps_and_the_registered_limit():
    log: list[str] = []
    episode = episode_with(log, length=100).run(4)
    assert episode.steps == 4 and not episode.done
    assert Episode.max_steps(gym.make("Glovebox-v0")) == glovebox_env.MAX_EPISODE_STEPS
    assert Episode.max_steps(CountingEnv([])) == DEFAULT_MAX_STEPS


def test_the_loop_is_the_rollout_of_a_hand_written_loop():
    """An operator driving Glovebox-v0 through Episode sees exactly what a plain loop gives."""

    def rollout(use_episode: bool) -> list[np.ndarray]:
        env = gym.make("Glovebox-v0", task="place_floor")
        observation, info = env.reset(seed=3)
        operator = HumanOperator.for_env(env.unwrapped, persona=NAMED_PERSONAS["brisk"], rng=np.random.default_rng(3))
        states = [observation["joint_state"]]
        if use_episode:

            class Keep(EpisodeHook):
                def after_step(self, episode: Episode) -> None:
                    states.append(episode.observation["joint_state"])

            Episode(env, observation=observation, info=info, driver=operator.act, hooks=[Keep()]).run(150)
        else:
            for _ in range(150):
                observation, *_ = env.step(operator.act(observation))
                states.append(observation["joint_state"])
        env.close()
        return states

    assert all(np.array_equal(a, b) for a, b in zip(rollout(True), rollout(False), strict=True))


def test_the_resting_action_holds_the_handle_still():
    action = resting_action(gripper_entry=0.5)
    assert action.shape == (ACTION_SIZE,)
    assert action[ACTION_CLUTCH] < 0.0 and action[ACTION_DEADMAN] >= 0.0 and action[ACTION_GRIPPER] == 0.5
    assert not np.any(action[:6])
