"""Glovebox-v0 against the Gymnasium and stable-baselines3 contracts, and its documented spec."""

import inspect
import re
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.utils.passive_env_checker import env_render_passive_checker
from gymnasium.wrappers import FlattenObservation
from helpers import gl_unavailable_reason
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import glovebox_env
from glovebox_env import GloveboxError, InvalidActionError
from glovebox_env.env import GloveboxEnv
from glovebox_env.errors import ConfigurationError

# Warnings the checkers may raise and why they are acceptable.
ALLOWED_WARNINGS = (
    # Continuous joints, velocities and contact wrenches have no physical bound.
    "observation space minimum value is -infinity",
    "observation space maximum value is infinity",
)


def _unexpected(caught):
    return [str(w.message) for w in caught if not any(allowed in str(w.message) for allowed in ALLOWED_WARNINGS)]


def test_registered_under_both_ids():
    for env_id in ("Glovebox-v0", "glovebox_env:Glovebox-v0"):
        env = gym.make(env_id)
        assert isinstance(env.unwrapped, GloveboxEnv)
        assert env.spec.max_episode_steps == glovebox_env.MAX_EPISODE_STEPS
        env.close()


@pytest.mark.integration
def test_gymnasium_check_env_has_no_unexpected_warnings():
    env = gym.make("Glovebox-v0")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # check_env's render check opens every declared mode, and "human" needs a display;
        # rgb_array is checked below with the same passive checker where a GL backend exists.
        check_env(env.unwrapped, skip_render_check=True)
        if gl_unavailable_reason() is None:
            rendering = gym.make("Glovebox-v0", render_mode="rgb_array", width=64, height=48)
            rendering.reset(seed=0)
            env_render_passive_checker(rendering.unwrapped)
            rendering.close()
    assert _unexpected(caught) == []
    env.close()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the display check is for Linux")
def test_human_mode_without_a_display_fails_with_a_clear_error(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = GloveboxEnv(render_mode="human")
    with pytest.raises(GloveboxError, match="needs a display"):
        env.reset(seed=0)
    env.close()


@pytest.mark.integration
def test_stable_baselines3_checker_on_flattened_view_has_no_warnings():
    env = FlattenObservation(gym.make("Glovebox-v0"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_check_env(env, warn=True)
    assert [str(w.message) for w in caught] == []
    env.close()


def _rollout(seed: int, steps: int):
    env = gym.make("Glovebox-v0")
    env.action_space.seed(seed)
    observation, _ = env.reset(seed=seed)
    trace = [np.concatenate([observation[key].ravel().astype(float) for key in sorted(observation)])]
    rewards = []
    for _ in range(steps):
        observation, reward, _, _, _ = env.step(env.action_space.sample())
        trace.append(np.concatenate([observation[key].ravel().astype(float) for key in sorted(observation)]))
        rewards.append(reward)
    env.close()
    return np.array(trace), np.array(rewards)


@pytest.mark.integration
def test_same_seed_gives_identical_1000_step_rollout():
    first, first_rewards = _rollout(seed=7, steps=1000)
    second, second_rewards = _rollout(seed=7, steps=1000)
    np.testing.assert_array_equal(first, second)
    np.testing.assert_array_equal(first_rewards, second_rewards)
    other, _ = _rollout(seed=8, steps=5)
    assert not np.array_equal(first[:6], other)


def test_reset_seed_randomises_the_start_pose():
    env = gym.make("Glovebox-v0")
    start_a = env.reset(seed=1)[0]["joint_state"][:7]
    start_b = env.reset(seed=2)[0]["joint_state"][:7]
    assert np.max(np.abs(start_a - start_b)) > 1e-3
    np.testing.assert_array_equal(env.reset(seed=1)[0]["joint_state"][:7], start_a)
    env.close()


@pytest.mark.parametrize(
    ("action", "message"),
    [
        (np.full(9, np.nan), r"NaN or inf at indices \[0, 1, 2, 3, 4, 5, 6, 7, 8\]"),
        (np.array([0, 0, np.inf, 0, 0, 0, 0, 0, 0.0]), r"NaN or inf at indices \[2\]"),
        (np.array([np.inf, -np.inf, 0, 0, 0, 0, 0, 0, 0.0]), r"NaN or inf at indices \[0, 1\]"),
        (np.zeros(8), r"shape \(9,\), got \(8,\)"),
        (np.zeros((1, 9)), r"shape \(9,\), got \(1, 9\)"),
        ("abc", r"action must be numbers of shape \(9,\), got 'abc'"),
        ([0.0] * 8 + [None], r"NaN or inf at indices \[8\]"),  # None converts to NaN
    ],
)
def test_bad_actions_are_rejected_with_a_clear_error(env, action, message):
    env.reset(seed=0)
    before = env.unwrapped.physics.data.qpos.copy()
    with pytest.raises(InvalidActionError, match=message):
        env.step(action)
    np.testing.assert_array_equal(env.unwrapped.physics.data.qpos, before)


def test_huge_finite_actions_are_clipped_not_rejected(env):
    env.reset(seed=0)
    observation, *_ = env.step(np.full(9, 1e308))
    assert np.all(np.isfinite(observation["joint_state"]))


@pytest.mark.integration
def test_reset_after_a_busy_episode_reproduces_a_fresh_rollout():
    fresh, _ = _rollout(seed=11, steps=200)
    env = gym.make("Glovebox-v0")
    env.reset(seed=3)
    env.unwrapped.set_assist(glovebox_env.AssistCommand(blend_weight=0.7, twist_world=np.array([0.1, 0, 0, 0, 0, 0.2])))
    for _ in range(150):
        env.step(env.action_space.sample())
    env.unwrapped.set_assist(None)
    env.action_space.seed(11)
    observation, _ = env.reset(seed=11)
    trace = [np.concatenate([observation[key].ravel().astype(float) for key in sorted(observation)])]
    for _ in range(200):
        observation, *_ = env.step(env.action_space.sample())
        trace.append(np.concatenate([observation[key].ravel().astype(float) for key in sorted(observation)]))
    np.testing.assert_array_equal(np.array(trace), fresh)
    env.close()


def test_unknown_task_lists_the_valid_ones():
    with pytest.raises(ConfigurationError, match=r"unknown task 'juggle'; valid tasks: \['free', 'grasp_sensor', "):
        gym.make("Glovebox-v0", task="juggle")


def test_unknown_render_mode_and_camera_are_rejected():
    with pytest.raises(ConfigurationError, match="render_mode"):
        GloveboxEnv(render_mode="video")
    with pytest.raises(ValueError, match="unknown camera 'side'"):
        GloveboxEnv(camera="side")


def test_documented_defaults_match_the_signature():
    doc = inspect.getdoc(GloveboxEnv)
    rows = re.findall(r"^\| (\w+) \| ([^|]+) \|", doc.split("**Arguments**")[1], flags=re.MULTILINE)
    documented = {name: default.strip() for name, default in rows if name != "argument"}
    signature = inspect.signature(GloveboxEnv.__init__)
    actual = {name: p.default for name, p in signature.parameters.items() if name != "self"}
    assert set(documented) == set(actual)
    for name, default in actual.items():
        assert eval(documented[name]) == default, name  # the table holds Python literals


def test_documented_observation_keys_and_shapes_match_the_space():
    doc = inspect.getdoc(GloveboxEnv)
    table = doc.split("**Observation**")[1].split("**Reward**")[0]
    rows = re.findall(r"^\| (\w+) \| \((\d+),\)", table, flags=re.MULTILINE)
    space = GloveboxEnv().observation_space
    assert {key: (int(size),) for key, size in rows} == {key: sub.shape for key, sub in space.spaces.items()}


def test_reward_is_the_sum_of_its_named_terms_and_info_carries_the_safety_signals(env):
    env.reset(seed=0)
    for _ in range(20):
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        terms = {key: value for key, value in info.items() if key.startswith("reward_")}
        assert terms and reward == pytest.approx(sum(terms.values()))
        assert not truncated and not terminated
    for key in (
        "unsafe_contacts",
        "unsafe_contact_count",
        "max_unsafe_contact_force_n",
        "joint_limit_margin_rad",
        "near_joint_limit",
        "clutch_engaged",
        "master_state",
        "clutch_count",
        "feedback_saturated",
    ):
        assert key in info
    assert info["joint_limit_margin_rad"].shape == (7,)


def test_observations_are_fresh_arrays(env):
    first, _ = env.reset(seed=0)
    second, *_ = env.step(np.zeros(9))
    for key in first:
        assert not np.shares_memory(first[key], second[key]), key


@pytest.mark.integration
def test_rendered_front_frame_is_not_blank():
    reason = gl_unavailable_reason()
    if reason:
        pytest.skip(reason)
    env = gym.make("Glovebox-v0", render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 10.0
    for camera in ("top_camera", "wrist_camera"):
        other = env.unwrapped._renderer.render_rgb(camera)
        assert other.std() > 5.0 and not np.array_equal(other, frame)
    env.close()


def test_parameter_groups_of_the_wrong_type_are_named():
    from glovebox_env.clocks import Clocks

    with pytest.raises(ConfigurationError, match="clocks must be a Clocks or None, got 'fast'"):
        gym.make("Glovebox-v0", clocks="fast")
    with pytest.raises(ConfigurationError, match="master_params must be a MasterParams or None"):
        gym.make("Glovebox-v0", master_params={"motion_scale": 2.0})
    with pytest.raises(ConfigurationError, match=r"Clocks\.haptic_rate_hz must be a number, got '500'"):
        Clocks(haptic_rate_hz="500")
