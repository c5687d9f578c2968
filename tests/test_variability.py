"""Operator variability: the level, the habits and their documented ranges, and each behaviour at its rate.

The behaviour tests drive :class:`HumanOperator` on a kinematic rig (the TCP follows the handle
exactly while the clutch is released; no physics), so that hundreds of moves take a second and a
rate can be checked against its probability with a binomial tolerance. A fixed seed keeps each
count reproducible; the tolerance (4 standard deviations) is one that a behaviour that never fires,
or fires always, fails.
"""

import importlib.util
import itertools
import math
from dataclasses import astuple, replace
from pathlib import Path

import numpy as np
import pytest

from glovebox_env import ConfigurationError
from glovebox_env.action_layout import decode_action
from glovebox_env.datasets.generation import run_trial
from glovebox_env.haptics.master_params import MasterParams
from glovebox_env.operators import NAMED_PERSONAS, HumanOperator
from glovebox_env.operators.human_operator import GIVE_UP_S, RIM_BACK_OFF_M, RIM_FORCE_N, RIM_MAX_BACK_OFFS
from glovebox_env.operators.strategy import PARK_BOX_M, vary_plan
from glovebox_env.operators.variability import (
    HUMAN_RANGES,
    SeriesHabits,
    TrialHabits,
    draw_habits,
    draw_series,
    variability_level,
    variability_name,
)
from glovebox_env.sim.spatial import quat_angle_rad, rotate_world
from glovebox_env.tasks.plans import TOOL_DOWN_QUAT, Waypoint

PARAMS = MasterParams()
DT_S = 0.01
PERSONA = NAMED_PERSONAS["steady"]
#: Habits with every behaviour off: each test turns on the one it checks.
QUIET = TrialHabits(
    level=1.0,
    tempo=1.0,
    onset_s=0.0,
    end_s=0.0,
    think_s=1.0,
    look_probability=0.0,
    overshoot_probability=0.0,
    overshoot_fraction=0.1,
    bump_probability=0.0,
    early_closure_probability=0.0,
    slip_probability=0.0,
    anticipatory_probability=0.0,
    small_reindex_probability=0.0,
    split_reindex_probability=0.0,
    grasp_yaw_rad=0.0,
    via_probability=0.0,
    via_offset_m=0.04,
    park_probability=0.0,
    ring_reverse=False,
    ring_lift_m=0.0,
)


class KinematicRig:
    """The handle moves as the action says; the TCP with it unless the clutch is held."""

    def __init__(self, tcp_m=(0.0, 0.0, 0.4)):
        self.tcp = np.array(tcp_m, dtype=float)
        self.tcp_quat = np.array(TOOL_DOWN_QUAT, dtype=float)
        self.handle = np.zeros(3)
        self.handle_quat = np.array([1.0, 0.0, 0.0, 0.0])
        self.log = []

    def observation(self):
        return {
            "ee_pose": np.concatenate((self.tcp, self.tcp_quat)),
            "master_pose": np.concatenate((self.handle, self.handle_quat)),
            "feedback_wrench": np.zeros(6),
        }

    def step(self, action):
        command = decode_action(
            action, max_handle_speed_m_s=PARAMS.max_handle_speed_m_s, max_handle_rate_rad_s=PARAMS.max_handle_rate_rad_s
        )
        velocity = np.asarray(command.velocity_m_s)
        rate = np.asarray(command.rate_rad_s)
        self.handle = self.handle + velocity * DT_S
        self.handle_quat = np.asarray(rotate_world(self.handle_quat, rate * DT_S))
        if not command.clutch_pressed:
            self.tcp = self.tcp + velocity * DT_S * PARAMS.motion_scale
            self.tcp_quat = np.asarray(rotate_world(self.tcp_quat, rate * DT_S))
        self.log.append((self.tcp.copy(), bool(command.clutch_pressed), command.gripper_closure, velocity, rate))


def drive(operator, rig, max_steps=200_000):
    for _ in range(max_steps):
        if operator.done:
            return
        rig.step(operator.act(rig.observation()))
    raise AssertionError(f"the operator did not finish in {max_steps} steps (at waypoint {operator.index})")


def make_operator(waypoints, habits, seed=0, **kwargs):
    return HumanOperator(
        persona=kwargs.pop("persona", PERSONA),
        waypoints=waypoints,
        master_params=PARAMS,
        dt_s=DT_S,
        rng=np.random.default_rng(seed),
        habits=habits,
        habit_rng=np.random.default_rng([seed, 1]),
        **kwargs,
    )


def free_moves(count, length_m=0.2, tolerance_m=0.03):
    """Back and forth along x at 0.4 m, in free space."""
    return [
        Waypoint(((index % 2) * length_m, 0.0, 0.4), TOOL_DOWN_QUAT, 0.0, dwell_s=0.0, tolerance_m=tolerance_m)
        for index in range(1, count + 1)
    ]


def assert_rate(count, trials, probability):
    sigma = math.sqrt(trials * probability * (1.0 - probability))
    assert abs(count - trials * probability) <= 4.0 * sigma + 1.0, (count, trials, probability)


# --- the level -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("value", "level", "name"),
    [
        ("low", 0.0, "low"),
        ("realistic", 1.0, "realistic"),
        ("high", 2.0, "high"),
        ("0.5", 0.5, "0.5"),
        (1.0, 1.0, "realistic"),
    ],
)
def test_levels_by_name_and_number(value, level, name):
    assert variability_level(value) == level
    assert variability_name(value) == name


@pytest.mark.parametrize("bad", ["medium", "-1", "nan", "inf", "9"])
def test_bad_level_is_named(bad):
    with pytest.raises(ConfigurationError, match="variability"):
        variability_level(bad)


def test_every_range_names_its_source_and_is_ordered():
    for name, rule in HUMAN_RANGES.items():
        assert rule.low <= rule.high and rule.source, name


def test_low_draws_no_habits_and_realistic_draws_within_the_documented_ranges():
    series = draw_series(1.0, np.random.default_rng(0))
    assert draw_habits(0.0, np.random.default_rng(0), series=series, trial=1) is None
    for seed in range(50):
        habits = draw_habits(1.0, np.random.default_rng(seed), series=series, trial=1)
        for field, rule in (
            ("look_probability", "look_probability"),
            ("overshoot_probability", "overshoot_probability"),
            ("bump_probability", "bump_probability"),
            ("early_closure_probability", "early_closure_probability"),
            ("slip_probability", "slip_probability"),
            ("anticipatory_probability", "anticipatory_reindex_probability"),
            ("small_reindex_probability", "small_reindex_probability"),
            ("split_reindex_probability", "split_reindex_probability"),
            ("via_probability", "via_probability"),
            ("park_probability", "park_probability"),
        ):
            assert HUMAN_RANGES[rule].low <= getattr(habits, field) <= HUMAN_RANGES[rule].high, field
        assert abs(habits.grasp_yaw_rad) <= HUMAN_RANGES["grasp_yaw_rad"].high


def test_a_higher_level_spreads_the_tempo_and_the_delays_wider():
    def spread(level, field):
        series = SeriesHabits(practice_exponent=0.3, practice_excess=0.0, fatigue_per_trial=0.0)
        values = [
            getattr(draw_habits(level, np.random.default_rng(s), series=series, trial=1), field) for s in range(300)
        ]
        return np.std(np.log(values))

    for field in ("tempo", "onset_s", "end_s", "think_s"):
        realistic, high = spread(1.0, field), spread(2.0, field)
        assert 1.6 < high / realistic < 2.5, field
    # The realistic tempo's spread is the documented trial-to-trial one (5-12 %).
    assert HUMAN_RANGES["tempo_cv"].low * 0.8 < spread(1.0, "tempo") < HUMAN_RANGES["tempo_cv"].high * 1.2


def test_practice_speeds_a_series_up_and_fatigue_slows_it_late():
    practice = SeriesHabits(practice_exponent=0.4, practice_excess=0.3, fatigue_per_trial=0.0)
    tempos = [practice.tempo(trial) for trial in range(1, 21)]
    assert tempos[0] == pytest.approx(1.3) and all(a > b for a, b in itertools.pairwise(tempos))
    tired = replace(practice, fatigue_per_trial=0.02)
    assert tired.tempo(20) > tired.tempo(10)


# --- the plan a person follows ---------------------------------------------------------------


def grasp_plan():
    return [
        Waypoint((0.0, 0.0, 0.4), TOOL_DOWN_QUAT, 0.0, dwell_s=0.2),
        Waypoint((0.0, 0.0, 0.32), TOOL_DOWN_QUAT, 0.0, dwell_s=0.3, tolerance_m=0.005),
        Waypoint((0.0, 0.0, 0.32), TOOL_DOWN_QUAT, 1.0, dwell_s=0.8),
        Waypoint((0.0, 0.0, 0.4), TOOL_DOWN_QUAT, 1.0, dwell_s=0.2),
    ]


def test_early_closures_and_vias_at_their_rates_and_the_yaw_on_every_keyframe():
    habits = replace(QUIET, early_closure_probability=0.3, via_probability=0.4, grasp_yaw_rad=0.3)
    rng = np.random.default_rng(3)
    early = vias = 0
    trials = 400
    for _ in range(trials):
        plan = [*grasp_plan(), Waypoint((0.4, 0.0, 0.4), TOOL_DOWN_QUAT, 1.0)]
        varied, closures = vary_plan(plan, habits, rng)
        early += closures
        vias += len(varied) - len(plan) - 2 * closures
        for waypoint in varied:
            assert quat_angle_rad(np.asarray(waypoint.quat_world), np.asarray(TOOL_DOWN_QUAT)) == pytest.approx(0.3)
        if closures:  # closed above the object, opened again, then down to the grasp point
            closed, opened, descent = varied[1], varied[2], varied[3]
            assert closed.gripper_closure == 1.0 and opened.gripper_closure == 0.0
            assert closed.position_world_m[2] > descent.position_world_m[2] + 0.03
    assert_rate(early, trials, 0.3)
    assert_rate(vias, trials, 0.4)  # one long transfer at travel height per plan


def test_parking_lifts_clear_then_goes_to_the_park_box():
    habits = replace(QUIET, park_probability=1.0)
    varied, _ = vary_plan(grasp_plan(), habits, np.random.default_rng(0), park_from_m=(0.3, 0.0, 0.2))
    rise, park = varied[0], varied[1]
    assert rise.position_world_m[:2] == (0.3, 0.0) and rise.position_world_m[2] >= PARK_BOX_M[0][2]
    assert all(lo <= v <= hi for lo, v, hi in zip(PARK_BOX_M[0], park.position_world_m, PARK_BOX_M[1], strict=True))
    assert vary_plan(grasp_plan(), habits, np.random.default_rng(0))[0] == grasp_plan()


# --- the behaviours while driving ------------------------------------------------------------


def test_overshoots_pass_the_goal_and_come_back_at_their_rate():
    moves = 120
    operator = make_operator(free_moves(moves), replace(QUIET, overshoot_probability=0.3, overshoot_fraction=0.1))
    rig = KinematicRig()
    drive(operator, rig)
    # Every move but the first is 0.2 m along x; the first starts at the goal's x, so it may not.
    assert_rate(operator.events["overshoot"], moves - 1, 0.3)
    beyond = max(tcp[0] for tcp, *_ in rig.log)
    assert beyond > 0.2 + 0.01  # past the far goal by about 10 % of 0.2 m
    assert operator.done


def test_looks_pause_before_moves_at_their_rate():
    moves = 150
    operator = make_operator(free_moves(moves), replace(QUIET, look_probability=0.25, think_s=1.0))
    drive(operator, KinematicRig())
    # One reaction (hence one chance of a look) per move, one more after each re-index.
    chances = moves + operator.clutch_count
    assert_rate(operator.events["look"], chances, 0.25)


def test_bumps_come_down_below_the_set_down_point_and_back_off():
    plan = []
    for index in range(60):
        x = 0.1 * (index % 2)
        plan += [
            Waypoint((x, 0.0, 0.2), TOOL_DOWN_QUAT, 1.0, dwell_s=0.0),
            Waypoint((x, 0.0, 0.1), TOOL_DOWN_QUAT, 1.0, dwell_s=0.1, tolerance_m=0.005),
            Waypoint((x, 0.0, 0.1), TOOL_DOWN_QUAT, 0.0, dwell_s=0.1),
        ]
    operator = make_operator(plan, replace(QUIET, bump_probability=0.4))
    rig = KinematicRig(tcp_m=(0.0, 0.0, 0.2))
    drive(operator, rig)
    assert_rate(operator.events["bump"], 60, 0.4)
    assert min(tcp[2] for tcp, *_ in rig.log) < 0.1 - 0.004


class RimRig(KinematicRig):
    """A kinematic rig with an object's rim under the grasp point at (0, 0).

    A TCP lower than ``rim_z_m`` more than ``clearance_m`` off the object's axis has a finger on
    the rim: it is held at that height and the handle is pushed up (twice :data:`RIM_FORCE_N`).
    """

    def __init__(self, tcp_m, *, rim_z_m=0.35, clearance_m=0.008):
        super().__init__(tcp_m=tcp_m)
        self.rim_z_m, self.clearance_m = rim_z_m, clearance_m
        self.on_rim = []  # per step: (TCP [m], on the rim)

    def _touching(self):
        return math.hypot(self.tcp[0], self.tcp[1]) > self.clearance_m and self.tcp[2] <= self.rim_z_m + 1e-9

    def observation(self):
        observation = super().observation()
        if self._touching():
            observation["feedback_wrench"][2] = 2.0 * RIM_FORCE_N
        return observation

    def step(self, action):
        super().step(action)
        if math.hypot(self.tcp[0], self.tcp[1]) > self.clearance_m and self.tcp[2] < self.rim_z_m:
            self.tcp[2] = self.rim_z_m
        self.on_rim.append((self.tcp.copy(), self._touching()))


def rim_descent_plan():
    """The grasp plan, its approach 2 cm to the side and low: the descent comes in slanted, onto the rim."""
    approach, *rest = grasp_plan()
    return [replace(approach, position_world_m=(0.0, 0.02, 0.37), dwell_s=0.0), *rest]


def test_a_finger_landing_on_the_rim_backs_off_and_comes_down_again_over_the_grasp_point():
    operator = make_operator(rim_descent_plan(), QUIET)
    rig = RimRig(tcp_m=(0.0, 0.02, 0.37))
    drive(operator, rig)
    assert 1 <= operator.events["rim_back_off"] < RIM_MAX_BACK_OFFS
    touching = [index for index, (_, on_rim) in enumerate(rig.on_rim) if on_rim]
    first, last = touching[0], touching[-1]
    # Off the rim within a reaction and a reach, up by the back-off, before any slide across it.
    rim_xy = rig.on_rim[first][0][:2]
    assert max(tcp[2] for tcp, _ in rig.on_rim[first:]) > rig.rim_z_m + 0.8 * RIM_BACK_OFF_M
    assert max(math.dist(tcp[:2], rim_xy) for tcp, _ in rig.on_rim[first : last + 1]) < 0.004
    # Then down over the grasp point, clear of the rim, and the grasp closes there.
    closing = next(index for index, (_, _, grip, *_) in enumerate(rig.log) if grip > 0.5)
    assert closing > last
    assert math.hypot(*rig.log[closing][0][:2]) < rig.clearance_m
    assert rig.log[closing][0][2] < 0.32 + 0.005


def test_the_regular_operator_slides_across_the_rim_and_back_offs_are_bounded():
    regular = make_operator(rim_descent_plan(), None)
    rig = RimRig(tcp_m=(0.0, 0.02, 0.37))
    drive(regular, rig)
    assert regular.events["rim_back_off"] == 0
    on_rim = [tcp for tcp, touching in rig.on_rim if touching]
    assert on_rim and math.dist(on_rim[0][:2], on_rim[-1][:2]) > 0.003  # slid on, pushing down
    # A rim that every descent lands on (no clearance): the person backs off so often, then pushes on.
    varied = make_operator(rim_descent_plan(), QUIET)
    drive(varied, RimRig(tcp_m=(0.0, 0.02, 0.37), clearance_m=0.0))
    assert varied.events["rim_back_off"] == RIM_MAX_BACK_OFFS


def test_a_light_grip_opens_during_the_lift():
    trials, slips = 150, 0
    for seed in range(trials):
        operator = make_operator(grasp_plan(), replace(QUIET, slip_probability=0.3), seed=seed)
        rig = KinematicRig()
        drive(operator, rig)
        # On the way up from the grasp (0.32 m) to the lift's top (0.4 m), after the gripper closed.
        closed = next(i for i, (_, _, grip, *_) in enumerate(rig.log) if grip > 0.5)
        lifting = [grip for tcp, _, grip, *_ in rig.log[closed:] if 0.34 < tcp[2] < 0.39]
        opened = operator.events["slip"] > 0
        slips += opened
        # The gripper stays closed on the way up, unless the grip slipped: then it is open.
        assert max(lifting) < 0.5 if opened else min(lifting) > 0.5, seed
    assert_rate(slips, trials, 0.3)


def reindex_runs(habits, seed=0):
    """A long reach with a tight clutch threshold: it needs several re-indexes."""
    persona = replace(PERSONA, clutch_threshold=0.45, recentre_fraction=0.1)
    plan = [Waypoint((0.8 * (index % 2), 0.0, 0.4), TOOL_DOWN_QUAT, 0.0, dwell_s=0.0) for index in range(1, 41)]
    operator = make_operator(plan, habits, seed=seed, persona=persona)
    rig = KinematicRig()
    drive(operator, rig)
    return operator, rig


def presses(rig):
    """The clutch presses: (translation moved, rotation moved) while each was held."""
    runs, current = [], None
    for _, clutch, _, velocity, rate in rig.log:
        if clutch and current is None:
            current = [0.0, 0.0]
        if clutch:
            current[0] += float(np.linalg.norm(velocity))
            current[1] += float(np.linalg.norm(rate))
        elif current is not None:
            runs.append(tuple(current))
            current = None
    return runs


def test_anticipatory_reindexes_press_the_clutch_at_rest():
    operator, rig = reindex_runs(replace(QUIET, anticipatory_probability=0.5))
    assert operator.events["anticipatory_reindex"] > 5
    # The press starts with the TCP still: the step before it did not move the TCP.
    starts = [i for i in range(1, len(rig.log)) if rig.log[i][1] and not rig.log[i - 1][1]]
    at_rest = sum(np.allclose(rig.log[i - 1][0], rig.log[i - 2][0]) for i in starts if i >= 2)
    assert at_rest >= operator.events["anticipatory_reindex"]
    quiet, _ = reindex_runs(QUIET)
    assert quiet.events["anticipatory_reindex"] == 0


def test_small_reindexes_need_more_presses():
    small, _ = reindex_runs(replace(QUIET, small_reindex_probability=0.9))
    regular, _ = reindex_runs(QUIET)
    assert small.events["small_reindex"] > 0.7 * small.clutch_count
    assert small.clutch_count > 1.2 * regular.clutch_count


def test_split_reindexes_move_translation_then_rotation():
    plan = [
        Waypoint((0.8 * (index % 2), 0.0, 0.4), rotate_world(TOOL_DOWN_QUAT, (0.0, 0.0, 0.5 * (index % 2))), 0.0)
        for index in range(1, 31)
    ]
    persona = replace(PERSONA, clutch_threshold=0.45, recentre_fraction=0.1)
    operator = make_operator(plan, replace(QUIET, split_reindex_probability=1.0), persona=persona)
    rig = KinematicRig()
    drive(operator, rig)
    runs = presses(rig)
    # Each press moves one of the two, never both: translation first, then rotation where needed.
    assert all(translation == 0.0 or rotation == 0.0 for translation, rotation in runs)
    translation_only = sum(translation > 0.0 for translation, _ in runs)
    rotation_only = sum(translation == 0.0 and rotation > 0.0 for translation, rotation in runs)
    assert translation_only == operator.events["split_reindex"] > 0
    assert 0 < rotation_only <= translation_only
    _, regular_rig = reindex_runs(QUIET)
    assert all(translation > 0.0 for translation, _ in presses(regular_rig))


def test_a_varied_operator_gives_up_a_keyframe_out_of_reach():
    class Stuck(KinematicRig):
        def step(self, action):
            tcp = self.tcp.copy()
            super().step(action)
            self.tcp = tcp  # the arm does not follow: the goal stays out of reach

    operator = make_operator(free_moves(3), QUIET)
    rig = Stuck()
    steps = 0
    while not operator.done:
        rig.step(operator.act(rig.observation()))
        steps += 1
    assert operator.events["gave_up"] == 1
    assert GIVE_UP_S <= steps * DT_S <= GIVE_UP_S + 1.0
    # The regular operator keeps trying (the regression recordings run to the time limit).
    regular = make_operator(free_moves(3), None)
    for _ in range(round(2 * GIVE_UP_S / DT_S)):
        rig.step(regular.act(rig.observation()))
    assert not regular.done


def test_without_habits_the_operator_draws_as_before():
    """The regular operator's actions do not depend on a habit generator it is never given."""
    first = make_operator(free_moves(6), None)
    second = HumanOperator(
        persona=PERSONA, waypoints=free_moves(6), master_params=PARAMS, dt_s=DT_S, rng=np.random.default_rng(0)
    )
    rig_a, rig_b = KinematicRig(), KinematicRig()
    for _ in range(2000):
        action_a, action_b = first.act(rig_a.observation()), second.act(rig_b.observation())
        assert np.array_equal(action_a, action_b)
        rig_a.step(action_a)
        rig_b.step(action_b)
    assert first.events == dict.fromkeys(first.events, 0)


# --- level low is the regression data --------------------------------------------------------


def _digests_module():
    path = Path(__file__).resolve().parents[1] / "benchmarks" / "recording_digests.py"
    spec = importlib.util.spec_from_file_location("recording_digests", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.integration
def test_level_low_reproduces_the_regression_recordings_bit_for_bit():
    """A spread of the regression set (an operator trial, a grid survey, a data-1 run) against its digests."""
    digests = _digests_module()
    expected = set((Path(digests.__file__).parent / "low_digests.txt").read_text().splitlines())
    specs = digests.digest_specs("low")
    chosen = [specs[1], next(s for s in specs if s.preset == "data3"), next(s for s in specs if s.preset == "data1")]
    for spec in chosen:
        for recorded in run_trial(spec):
            assert digests.digest_line(spec, recorded) in expected, recorded.name
    # The same trials at realistic record other rows: the level is not a no-op.
    varied = replace(chosen[0], variability="realistic")
    assert digests.digest_line(varied, run_trial(varied)[0]) not in expected


# --- the benchmark no longer leaks the duration as it did ------------------------------------


def _e5_duration_only(folder):
    from intent.experiments import EXPERIMENTS, GROUPED, run_experiment, summary_rows
    from intent.recordings import load_recordings

    sources = {"data2": load_recordings(folder, successful_only=True)}
    results = run_experiment(EXPERIMENTS["E5"], sources, protocols=(GROUPED,), methods=("duration_only",))
    return summary_rows(results)[0]["macro_f1_mean"]


@pytest.mark.slow
def test_realistic_data2_leaks_far_less_of_the_task_through_its_duration(tmp_path):
    """E5 (six tasks of one operator) from the trial's duration alone, grouped protocol, 5 seeds.

    At ``low`` one person repeats each task almost exactly and the duration names the task; at
    ``realistic`` the person's tempo, pauses, strategy and errors spread it (docs/intent.md).
    """
    from glovebox_env.datasets.generation import generate

    scores = {}
    for level in ("low", "realistic"):
        folder = tmp_path / level
        generate(
            preset="data2", out=folder, trials=10, seed=0, workers=2, fidelity="fast", variability=level, progress=False
        )
        scores[level] = _e5_duration_only(folder)
    assert scores["low"] >= 0.85, scores
    assert scores["realistic"] <= 0.75 and scores["realistic"] <= scores["low"] - 0.15, scores


@pytest.mark.integration
def test_the_operators_report_measures_the_same_trials_in_the_same_order_on_two_workers(monkeypatch):
    from glovebox_env.datasets import realism

    chosen = realism.trial_specs("operators", trials=1, seed=0, fidelity="fast", variability="low")[:3]
    # The specs are made in the driver and sent to the workers as jobs, so a shorter list suffices.
    monkeypatch.setattr(realism, "trial_specs", lambda *args, **kwargs: list(chosen))
    one = realism.measure_levels(["low"], trials=1, workers=1, progress=False)
    two = realism.measure_levels(["low"], trials=1, workers=2, progress=False)
    assert [(measure.task, measure.persona) for measure in one] == [(spec.task, spec.persona) for spec in chosen]
    np.testing.assert_equal([astuple(measure) for measure in two], [astuple(measure) for measure in one])  # NaN == NaN
