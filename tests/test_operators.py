"""Simulated operators: personas, human-like motion, clutch habits, and task completion."""

import gymnasium as gym
import numpy as np
import pytest

from glovebox_env import ConfigurationError
from glovebox_env.fidelity import fidelity_named
from glovebox_env.operators import (
    HELD_OUT_PERSONAS,
    NAMED_PERSONAS,
    TRAINING_PERSONAS,
    HumanOperator,
    Persona,
    sample_persona,
)
from glovebox_env.tasks.registry import PAPER_TASKS

TASKS = PAPER_TASKS


def run_episode(task, persona, seed, fidelity="reference"):
    env = gym.make("Glovebox-v0", task=task, **fidelity_named(fidelity).env_kwargs())
    observation, _ = env.reset(seed=seed)
    core = env.unwrapped
    operator = HumanOperator(
        persona=persona,
        waypoints=core.task.nominal_plan(core.physics),
        master_params=core.master_params,
        dt_s=core.dt,
        rng=np.random.default_rng(seed),
    )
    unsafe_steps, actions = 0, []
    for _ in range(env.spec.max_episode_steps):
        action = operator.act(observation)
        actions.append(action)
        observation, _, terminated, truncated, info = env.step(action)
        unsafe_steps += bool(info["unsafe_contact_count"])
        if terminated or truncated:
            break
    env.close()
    return info, unsafe_steps, np.array(actions)


def test_named_personas_split_into_training_and_held_out():
    assert len(NAMED_PERSONAS) >= 6
    assert set(TRAINING_PERSONAS) | set(HELD_OUT_PERSONAS) == set(NAMED_PERSONAS)
    assert not set(TRAINING_PERSONAS) & set(HELD_OUT_PERSONAS)


def test_sampled_personas_are_valid_and_differ():
    rng = np.random.default_rng(0)
    first, second = sample_persona(rng, name="a"), sample_persona(rng, name="b")
    assert first != second and 0.15 <= first.reaction_delay_s <= 0.35


def test_bad_persona_is_rejected():
    with pytest.raises(ConfigurationError, match="clutch_threshold"):
        Persona(name="x", clutch_threshold=0.99)
    with pytest.raises(ConfigurationError, match="reaction_delay_s"):
        Persona(name="x", reaction_delay_s=-0.1)


# Each task by one persona and each persona on some task (the full matrix is marked slow).
@pytest.mark.integration
@pytest.mark.parametrize(
    ("task", "persona"),
    list(zip(TASKS, ["steady", "brisk", "cautious", "clutch_happy", "stretcher", "shaky", "steady"], strict=True)),
)
def test_operators_complete_tasks_through_the_master_in_a_human_time(task, persona):
    info, unsafe_steps, actions = run_episode(task, NAMED_PERSONAS[persona], seed=0)
    assert info["success"], (task, persona, info["phase"])
    assert 2.0 < info["time_s"] < 40.0
    assert unsafe_steps == 0
    # The first movement waits for the person's reaction.
    delay_steps = int(NAMED_PERSONAS[persona].reaction_delay_s * 0.8 / 0.01)
    np.testing.assert_array_equal(actions[:delay_steps, :6], 0.0)


@pytest.mark.integration
@pytest.mark.parametrize(
    ("task", "persona"),
    list(zip(TASKS, ["brisk", "cautious", "clutch_happy", "stretcher", "shaky", "steady", "shaky"], strict=True)),
)
def test_operators_complete_tasks_at_the_fast_fidelity(task, persona):
    info, unsafe_steps, _ = run_episode(task, NAMED_PERSONAS[persona], seed=2, fidelity="fast")
    assert info["success"], (task, persona, info["phase"])
    assert 2.0 < info["time_s"] < 40.0
    assert unsafe_steps == 0


@pytest.mark.integration
def test_clutch_habits_differ_between_personas():
    eager, _, _ = run_episode("post_in", NAMED_PERSONAS["clutch_happy"], seed=1)
    sparing, _, _ = run_episode("post_in", NAMED_PERSONAS["stretcher"], seed=1)
    assert eager["success"] and sparing["success"]
    assert eager["clutch_count"] > sparing["clutch_count"] + 2


@pytest.mark.integration
def test_motion_is_noisy_and_seeded():
    _, _, first = run_episode("place_floor", NAMED_PERSONAS["shaky"], seed=3)
    _, _, again = run_episode("place_floor", NAMED_PERSONAS["shaky"], seed=3)
    _, _, other = run_episode("place_floor", NAMED_PERSONAS["shaky"], seed=4)
    np.testing.assert_array_equal(first, again)
    assert first.shape != other.shape or not np.array_equal(first, other)


@pytest.mark.slow
@pytest.mark.parametrize("task", TASKS)
def test_every_named_persona_completes_every_task_at_both_fidelities(task):
    means = {}
    for fidelity in ("reference", "fast"):
        durations, clutches = [], []
        for persona in sorted(NAMED_PERSONAS):
            for seed in (0, 1):
                info, unsafe_steps, _ = run_episode(task, NAMED_PERSONAS[persona], seed, fidelity)
                assert info["success"], (task, persona, seed, fidelity, info["phase"])
                assert 2.0 < info["time_s"] < 40.0, (task, persona, seed, fidelity)
                assert unsafe_steps == 0, (task, persona, seed, fidelity)
                durations.append(info["time_s"])
                clutches.append(info["clutch_count"])
        means[fidelity] = (np.mean(durations), np.mean(clutches))
    # Single episodes part ways between the step sizes (a probe that catches the holder's rim at
    # one and not at the other), so the fast fidelity is held to the reference's means.
    assert means["fast"][0] == pytest.approx(means["reference"][0], rel=0.1)
    assert means["fast"][1] == pytest.approx(means["reference"][1], rel=0.15, abs=0.5)


def _random_reach_arguments(rng, constants):
    """Arguments of one reach step: poses near a random reach, the handle near its edge, some force."""

    def unit_quat():
        q = rng.normal(size=4)
        return tuple((q / np.linalg.norm(q)).tolist())

    start, goal = tuple(rng.uniform(-0.3, 0.3, 3).tolist()), tuple(rng.uniform(-0.3, 0.3, 3).tolist())
    return (
        start,
        goal,
        unit_quat(),
        tuple(rng.uniform(-0.5, 0.5, 3).tolist()),
        float(rng.uniform(0.3, 2.0)),
        float(rng.uniform(0.0, 1.0)),
        float(rng.uniform(0.0, 1.9)),
        tuple(rng.uniform(-0.3, 0.3, 3).tolist()) + unit_quat(),
        tuple(rng.uniform(-0.06, 0.06, 3).tolist()) + unit_quat(),
        tuple(rng.normal(0.0, 8.0, 3).tolist()),
        tuple(rng.normal(0.0, 0.01, 6).tolist()),
        tuple(rng.normal(0.0, 4.0, 3).tolist()),
        tuple(rng.normal(size=6).tolist()),
        float(rng.uniform(0.0, 30.0)),
        constants,
    )


def test_the_compiled_reach_motion_computes_what_its_python_source_does():
    from glovebox_env.operators.motion_kernel import reach_motion
    from glovebox_env.sim.compiled import bind

    env = gym.make("Glovebox-v0", task="post_in")
    env.reset(seed=0)
    operator = HumanOperator.for_env(env.unwrapped, persona=NAMED_PERSONAS["shaky"], rng=np.random.default_rng(0))
    rng = np.random.default_rng(7)
    interpreted = getattr(reach_motion, "py_func", reach_motion)
    compiled = None
    clutched = 0
    for _ in range(300):
        arguments = _random_reach_arguments(rng, operator._constants)
        compiled = compiled or bind(reach_motion, *arguments)
        expected = interpreted(*arguments)
        assert compiled(*arguments) == expected  # the same floats, bit for bit
        motion, clutch, _, _ = expected
        assert all(-1.0 <= value <= 1.0 for value in motion)
        clutched += clutch
    # The random cases reach both outcomes of the clutch check.
    assert 0 < clutched < 300
    env.close()


def test_the_operator_stops_pushing_into_an_unexpected_force_but_not_into_a_steady_load():
    from glovebox_env.operators.motion_kernel import yielded

    env = gym.make("Glovebox-v0", task="post_in")
    env.reset(seed=0)
    operator = HumanOperator.for_env(env.unwrapped, persona=NAMED_PERSONAS["steady"], rng=np.random.default_rng(0))
    constants = operator._constants
    env.close()
    # A 20 N push back along -x while moving +x: the +x motion goes, the sideways motion stays.
    velocity, expected = yielded((0.1, 0.05, 0.0), (-20.0, 0.0, 0.0), (0.0, 0.0, 0.0), constants)
    assert velocity[0] == pytest.approx(0.0, abs=1e-12)
    assert velocity[1] == 0.05
    assert -20.0 < expected[0] < 0.0  # it starts getting used to the force
    # Moving away from the force is left alone.
    assert yielded((-0.1, 0.0, 0.0), (-20.0, 0.0, 0.0), (0.0, 0.0, 0.0), constants)[0] == (-0.1, 0.0, 0.0)
    # A load it has adapted to (a carried canister's weight) is held, not yielded to.
    load = (0.0, 0.0, -15.0)
    assert yielded((0.0, 0.0, -0.1), load, load, constants)[0] == (0.0, 0.0, -0.1)


def _lift_then_slip(operator_scene: bool):
    """A post-in episode at fast where the canister is put back on its tray as the operator lifts it."""
    from glovebox_env.fidelity import fidelity_named
    from glovebox_env.tasks.scene import place_free_body

    env = gym.make("Glovebox-v0", task="post_in", **fidelity_named("fast").env_kwargs())
    observation, info = env.reset(seed=0)
    core = env.unwrapped
    start = tuple(core.physics.data.body("canister").xpos)
    operator = HumanOperator.for_env(core, persona=NAMED_PERSONAS["steady"], rng=np.random.default_rng(0))
    if not operator_scene:
        operator.scene = None
    lift = len(operator.waypoints) - 1
    for _ in range(4000):
        observation, _, terminated, _, info = env.step(operator.act(observation))
        assert not terminated
        lifted = core.physics.data.body("canister").xpos[2] > start[2] + 0.01  # short of success
        if info["held_object"] == "canister" and operator.index == lift and lifted:
            break
    assert lifted, "the operator did not get to lift the canister"
    # It slips out of the fingers and comes to rest on the tray beside where it stood.
    place_free_body(core.physics, "canister", (start[0], start[1] + 0.05, start[2]))
    gripper_after_slip, successes = [], 0
    for _ in range(4000):
        action = operator.act(observation)
        gripper_after_slip.append(action[7])
        observation, _, terminated, _, info = env.step(action)
        successes += info["success"]
        if terminated:
            break
    env.close()
    return operator, info, min(gripper_after_slip)


@pytest.mark.integration
def test_an_operator_that_drops_what_it_lifts_grasps_it_again():
    operator, info, lowest_gripper = _lift_then_slip(operator_scene=True)
    assert info["success"] and info["held_object"] == "canister"
    assert operator.regrasps == 1
    assert lowest_gripper == -1.0  # it opened the hand to grasp afresh
    # Without the view of the scene it carries on with empty fingers and never succeeds.
    blind, info, _ = _lift_then_slip(operator_scene=False)
    assert blind.done and not info["success"] and blind.regrasps == 0
