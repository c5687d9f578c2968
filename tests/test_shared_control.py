"""Shared control in the loop: handover continuity, wrong takeovers overridden, effort saved."""

import math

import gymnasium as gym
import numpy as np
import pytest

import glovebox_env  # noqa: F401
from agents.autocomplete.arbiter import Arbiter, ArbiterEvent, ArbiterParams
from agents.autocomplete.completer import TaskCompleter
from agents.autocomplete.kinematics import ArmKinematics
from agents.cli.main import main
from agents.episode.effort_episode import run_episode
from agents.episode.hooks import OracleSource
from glovebox_env.errors import ConfigurationError
from glovebox_env.operators import NAMED_PERSONAS
from glovebox_env.tasks.registry import PAPER_TASKS

NAMES = PAPER_TASKS
REST = np.array([0, 0, 0, 0, 0, 0, -1.0, 1.0, 1.0])  # hand still, gripper trigger held closed


@pytest.fixture(scope="module")
def kinematics():
    env = gym.make("Glovebox-v0")
    yield ArmKinematics(env.unwrapped.physics)
    env.close()


def _one_hot(name):
    """Certainty about ``name``; None: no idea (uniform)."""
    if name is None:
        return np.full(len(NAMES), 1.0 / len(NAMES))
    return np.array([1.0 if n == name else 0.0 for n in NAMES])


@pytest.mark.integration
def test_no_jump_in_target_or_rendered_force_at_engage_release_and_override(kinematics):
    env = gym.make("Glovebox-v0", task="place_floor")
    core = env.unwrapped
    env.reset(seed=1)
    arbiter = Arbiter(task_names=NAMES, params=ArbiterParams(consecutive=5), dt_s=core.dt)
    completer = TaskCompleter(kinematics)
    # Recognised task over time: place_floor, then unsure (a release), then place_floor again.
    script = ["place_floor"] * 120 + [None] * 60 + ["place_floor"] * 200
    desired, forces, events = [], [], []
    action = REST.copy()
    for step, name in enumerate(script):
        opposing = 280 <= step < 330  # the operator pushes against the assist: an override
        # While the recogniser is unsure the hand moves gently along (the doubt then counts).
        along = name is None
        direction = completer.heading_world_m(core) / max(1e-9, np.linalg.norm(completer.heading_world_m(core)))
        velocity = -0.1 * direction if opposing else 0.02 * direction if along else np.zeros(3)
        decision = arbiter.update(
            _one_hot(name),
            operator_velocity_world_m_s=velocity,
            assist_heading_world_m=completer.heading_world_m(core),
            assist_done=completer.finished,
        )
        if decision.event is ArbiterEvent.ENGAGE:
            completer.start(core, decision.task)
        elif decision.event is ArbiterEvent.RELEASE:
            core.reanchor_operator()
        if decision.blend_weight > 0.0:
            core.set_assist(completer.command(core, blend_weight=decision.blend_weight, contact_force_n=0.0))
        else:
            core.set_assist(None)
        action = REST.copy()
        action[:3] = np.clip(velocity / core.master_params.max_handle_speed_m_s, -1, 1)
        observation, _, terminated, _, _ = env.step(action)
        desired.append(np.array(core.teleop.desired_position_world_m))
        forces.append(observation["feedback_wrench"][:3].copy())
        events.append(decision.event)
        if terminated:
            break
    kinds = {event for event in events}
    assert {ArbiterEvent.ENGAGE, ArbiterEvent.RELEASE, ArbiterEvent.OVERRIDE} <= kinds
    desired_steps = np.linalg.norm(np.diff(desired, axis=0), axis=1)
    force_steps = np.linalg.norm(np.diff(forces, axis=0), axis=1)
    for index, event in enumerate(events[1:], start=1):
        if event is ArbiterEvent.NONE:
            continue
        window = slice(index - 1, index + 2)
        # The target moves no more than the assist's 0.25 m/s (or the operator's push) allows
        # in 10 ms, and the rendered force changes by less than one newton per step.
        assert desired_steps[window].max() < 0.006, (event, desired_steps[window])
        assert force_steps[window].max() < 1.0, (event, force_steps[window])
    env.close()


@pytest.mark.integration
def test_oracle_autocompletion_saves_master_motion_and_clutching(kinematics):
    persona = NAMED_PERSONAS["stretcher"]
    alone = run_episode(task="place_floor", persona=persona, condition="unassisted", seed=2, kinematics=kinematics)
    helped = run_episode(
        task="place_floor",
        persona=persona,
        condition="oracle",
        seed=2,
        kinematics=kinematics,
        intent=OracleSource(task_names=NAMES, task="place_floor"),
    )
    assert alone.success and helped.success
    assert helped.engagements == 1 and helped.wrong_takeovers == 0 and helped.overrides == 0
    assert helped.master_path_m < 0.5 * alone.master_path_m
    assert helped.active_time_s < alone.active_time_s
    assert not math.isnan(helped.takeover_latency_s)


@pytest.mark.integration
def test_an_episode_runs_at_the_fidelity_asked_for(kinematics, monkeypatch):
    timesteps = []
    make = gym.make

    def recording_make(*args, **kwargs):
        env = make(*args, **kwargs)
        timesteps.append(float(env.unwrapped.physics.model.opt.timestep))
        return env

    monkeypatch.setattr(gym, "make", recording_make)
    oracle = OracleSource(task_names=NAMES, task="place_floor")
    persona = NAMED_PERSONAS["stretcher"]
    fast = run_episode(
        task="place_floor",
        persona=persona,
        condition="oracle",
        seed=2,
        kinematics=kinematics,
        intent=oracle,
        fidelity="fast",
    )
    assert timesteps == [0.002]  # the fast fidelity's 2 ms physics step (reference: 0.5 ms)
    assert fast.success and fast.engagements == 1 and fast.wrong_takeovers == 0
    with pytest.raises(ConfigurationError, match="unknown fidelity 'coarse'"):
        run_episode(task="place_floor", persona=persona, condition="unassisted", seed=2, fidelity="coarse")


class _WrongThenRight:
    """Sure of post_out for the first 2 s, then of the true task."""

    task_names = NAMES

    def __init__(self, true_task):
        self.true_task = true_task
        self.steps = 0

    def reset(self):
        self.steps = 0

    def update(self, joint_state):
        self.steps += 1
        return _one_hot("post_out" if self.steps < 200 else self.true_task)


@pytest.mark.integration
def test_a_wrong_takeover_is_counted_and_the_operator_takes_control_back(kinematics):
    result = run_episode(
        task="grasp_sensor",
        persona=NAMED_PERSONAS["steady"],
        condition="intent",
        seed=0,
        kinematics=kinematics,
        intent=_WrongThenRight("grasp_sensor"),
        arbiter_params=ArbiterParams(consecutive=10),
    )
    assert result.wrong_takeovers >= 1 and result.overrides >= 1
    assert result.success


@pytest.mark.integration
def test_glovebox_evaluate_writes_the_table_and_plot(tmp_path, capsys):
    out = tmp_path / "study"
    status = main(
        ["evaluate", "--tasks", "place_floor", "--personas", "stretcher", "--seeds", "1", "--out", str(out), "--quiet"]
    )
    assert status == 0
    text = (out / "summary.md").read_text()
    for condition in ("unassisted", "intent", "belief", "oracle"):
        assert f"| place_floor | {condition} | 1 |" in text
    assert (out / "effort.png").stat().st_size > 10_000
    output = capsys.readouterr().out
    assert "master path" in output and "belief + autocompletion vs unassisted" in output
    assert (out / "goal_belief.json").exists()
    assert len((out / "episodes.csv").read_text().splitlines()) == 5


def test_evaluate_rejects_unknown_personas_and_conditions(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["evaluate", "--personas", "nobody", "--out", str(tmp_path)])
    assert exit_info.value.code == 2 and "unknown personas" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["evaluate", "--conditions", "telepathy", "--out", str(tmp_path)])
    assert "unknown conditions" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["evaluate", "--variability", "wild", "--out", str(tmp_path)])
    assert "unknown variability 'wild'" in capsys.readouterr().err


@pytest.mark.integration
def test_the_study_meets_the_same_varied_person_under_every_condition(kinematics):
    """At realistic the operator's habits follow the seed, not the condition; at low there are none."""

    def unassisted(variability, seed):
        return run_episode(
            task="place_floor",
            persona=NAMED_PERSONAS["steady"],
            condition="unassisted",
            seed=seed,
            kinematics=kinematics,
            variability=variability,
        )

    low, varied, again = unassisted("low", 3), unassisted("realistic", 3), unassisted("realistic", 3)
    assert varied == again  # the same person for the same seed
    assert (
        varied.success and varied.completion_time_s > low.completion_time_s
    )  # the realistic person pauses and starts late
