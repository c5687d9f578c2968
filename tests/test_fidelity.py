"""Named fidelities: what they set, resting bodies asleep, and seeded episodes that repeat."""

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from glovebox_env import Clocks, ConfigurationError
from glovebox_env.fidelity import FIDELITIES, Fidelity, fidelity_named
from glovebox_env.operators import NAMED_PERSONAS, HumanOperator
from glovebox_env.sim.physics import GloveboxPhysics


def test_named_fidelities_keep_the_haptic_and_control_rates():
    assert fidelity_named("reference") == Fidelity(clocks=Clocks(), sleep_resting_bodies=False)
    fast = fidelity_named("fast")
    assert fast.clocks.physics_timestep_s == pytest.approx(0.002) and fast.sleep_resting_bodies
    assert fast.clocks.physics_steps_per_haptic_tick == 1 and fast.clocks.physics_steps_per_control_step == 5
    for fidelity in FIDELITIES.values():
        assert fidelity.clocks.haptic_dt_s == pytest.approx(0.002) and fidelity.clocks.dt == pytest.approx(0.01)
    env = gym.make("Glovebox-v0", **fast.env_kwargs())
    assert env.unwrapped.physics.model.opt.timestep == pytest.approx(0.002)
    assert env.unwrapped.dt == pytest.approx(0.01)
    with pytest.raises(ConfigurationError, match=r"unknown fidelity 'coarse'.*reference"):
        fidelity_named("coarse")


def _body_tree(physics: GloveboxPhysics, name: str) -> int:
    return int(physics.model.body_treeid[physics.model.body(name).id])


def test_resting_objects_sleep_and_the_arm_never_does():
    physics = GloveboxPhysics(timestep_s=0.002, sleep_resting_bodies=True)
    physics.reset_to_home()
    physics.forward()
    physics.step(1500)  # 3 s: the canister and the probe settle on their supports
    data = physics.data
    arm_tree = _body_tree(physics, "shoulder_link")
    resting = [_body_tree(physics, name) for name in ("canister", "probe")]
    assert data.tree_awake[arm_tree] and not any(data.tree_awake[tree] for tree in resting)
    for name in ("canister", "probe"):  # asleep, they stand still where they rest
        first_dof = int(physics.model.body(name).dofadr[0])
        np.testing.assert_array_equal(data.qvel[first_dof : first_dof + 6], 0.0)
    # Without the option every body is simulated throughout.
    awake = GloveboxPhysics(timestep_s=0.002)
    awake.reset_to_home()
    awake.forward()
    awake.step(1500)
    assert all(awake.data.tree_awake)
    assert not awake.model.opt.enableflags & int(mujoco.mjtEnableBit.mjENBL_SLEEP)


def _episode_digest(env, seed: int) -> tuple[bytes, bool]:
    observation, _ = env.reset(seed=seed)
    core = env.unwrapped
    operator = HumanOperator.for_env(core, persona=NAMED_PERSONAS["steady"], rng=np.random.default_rng(seed))
    states = []
    for _ in range(env.spec.max_episode_steps):
        observation, _, terminated, truncated, info = env.step(operator.act(observation))
        states.append(core.physics.data.qpos.copy())
        if terminated or truncated:
            break
    return np.asarray(states).tobytes(), bool(info["success"])


@pytest.mark.integration
def test_a_seeded_fast_episode_repeats_in_a_reused_env():
    # place_floor: the probe sleeps in its holder the whole episode; a reset must not leave a
    # body asleep where the last episode put it.
    kwargs = fidelity_named("fast").env_kwargs()
    reused = gym.make("Glovebox-v0", task="place_floor", **kwargs)
    first, success = _episode_digest(reused, 3)
    _episode_digest(reused, 4)
    again, _ = _episode_digest(reused, 3)
    fresh, _ = _episode_digest(gym.make("Glovebox-v0", task="place_floor", **kwargs), 3)
    assert success and first == again == fresh
