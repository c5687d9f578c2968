"""The arbiter: engage after k agreeing decisions, ramp, release, immediate override, blocking."""

import numpy as np
import pytest

from agents.autocomplete.arbiter import Arbiter, ArbiterEvent, ArbiterParams, engage_candidate
from agents.study.threshold_tuning import ProbabilityStream, choose, replay_engagements, sweep
from glovebox_env.errors import ConfigurationError

NAMES = ("post_in", "place_floor", "grid_survey")
STILL = np.zeros(3)
AHEAD = np.array([0.1, 0.0, 0.0])


def _sure(index, p=0.95):
    probabilities = np.full(3, (1.0 - p) / 2)
    probabilities[index] = p
    return probabilities


def _arbiter(**overrides):
    return Arbiter(task_names=NAMES, params=ArbiterParams(**{"consecutive": 5, **overrides}), dt_s=0.01)


def test_engages_only_after_k_agreeing_decisions_and_ramps_at_the_stated_rate():
    arbiter = _arbiter()
    decisions = [
        arbiter.update(_sure(2), operator_velocity_world_m_s=STILL, assist_heading_world_m=AHEAD) for _ in range(5)
    ]
    assert [d.event for d in decisions[:4]] == [ArbiterEvent.NONE] * 4 and all(
        d.blend_weight == 0.0 for d in decisions[:4]
    )
    assert decisions[4].event is ArbiterEvent.ENGAGE and decisions[4].task == "grid_survey"
    weights = [
        arbiter.update(_sure(2), operator_velocity_world_m_s=STILL, assist_heading_world_m=AHEAD).blend_weight
        for _ in range(100)
    ]
    steps = np.diff([decisions[4].blend_weight, *weights])
    assert np.all(steps <= ArbiterParams().ramp_up_per_s * 0.01 + 1e-12)
    assert weights[-1] == 1.0


def test_a_broken_streak_or_a_small_margin_does_not_engage():
    arbiter = _arbiter()
    for step in range(40):
        index = step % 2  # alternating favourites never agree five times running
        assert (
            arbiter.update(_sure(index), operator_velocity_world_m_s=STILL, assist_heading_world_m=AHEAD).event
            is ArbiterEvent.NONE
        )
    assert engage_candidate(np.array([0.55, 0.45, 0.0]), on_threshold=0.5, margin=0.2) is None
    assert engage_candidate(np.array([0.95, 0.05, 0.0]), on_threshold=0.9, margin=0.5) == 0


def _engaged():
    arbiter = _arbiter()
    for _ in range(100):  # 5 to engage, 67 to ramp to 1 at 1.5 / s
        arbiter.update(_sure(0), operator_velocity_world_m_s=STILL, assist_heading_world_m=AHEAD)
    assert arbiter.engaged and arbiter.weight == 1.0
    return arbiter


def test_release_below_the_off_threshold_ramps_down():
    arbiter = _engaged()
    # The operator's hand moves (with the assist): the recogniser's doubt counts.
    decision = arbiter.update(_sure(0, p=0.45), operator_velocity_world_m_s=AHEAD, assist_heading_world_m=AHEAD)
    assert decision.event is ArbiterEvent.RELEASE and 0.0 < decision.blend_weight < 1.0
    weights = [
        arbiter.update(_sure(0, p=0.45), operator_velocity_world_m_s=STILL, assist_heading_world_m=AHEAD).blend_weight
        for _ in range(60)
    ]
    assert np.all(np.diff([decision.blend_weight, *weights]) <= 0.0) and weights[-1] == 0.0


def test_a_change_of_recognised_task_releases():
    arbiter = _engaged()
    decision = arbiter.update(_sure(1), operator_velocity_world_m_s=AHEAD, assist_heading_world_m=AHEAD)
    assert decision.event is ArbiterEvent.RELEASE and decision.task == "post_in"


def test_with_the_operator_at_rest_the_recogniser_cannot_end_the_assist():
    # The arm's signals are then the assist's own motion: no evidence about the operator.
    arbiter = _engaged()
    for probabilities in (_sure(1), _sure(0, p=0.3)):
        decision = arbiter.update(probabilities, operator_velocity_world_m_s=STILL, assist_heading_world_m=AHEAD)
        assert decision.event is ArbiterEvent.NONE and decision.blend_weight == 1.0
    done = arbiter.update(_sure(0), operator_velocity_world_m_s=STILL, assist_heading_world_m=AHEAD, assist_done=True)
    assert done.event is ArbiterEvent.RELEASE


def test_opposing_the_assist_overrides_at_once_and_blocks_that_task():
    arbiter = _engaged()
    against = -0.2 * AHEAD / np.linalg.norm(AHEAD)
    events = [
        arbiter.update(_sure(0), operator_velocity_world_m_s=against, assist_heading_world_m=AHEAD)
        for _ in range(arbiter.params.override_steps)
    ]
    assert events[-1].event is ArbiterEvent.OVERRIDE and events[-1].blend_weight == 0.0
    assert all(e.event is ArbiterEvent.NONE for e in events[:-1])
    # The refused task is not taken again while the recogniser still favours it.
    for _ in range(50):
        assert (
            arbiter.update(_sure(0), operator_velocity_world_m_s=STILL, assist_heading_world_m=AHEAD).event
            is ArbiterEvent.NONE
        )
    # Moving with the assist never overrides.
    arbiter = _engaged()
    for _ in range(50):
        assert (
            arbiter.update(_sure(0), operator_velocity_world_m_s=AHEAD, assist_heading_world_m=AHEAD).event
            is ArbiterEvent.NONE
        )


def test_bad_parameters_and_probabilities_are_refused():
    with pytest.raises(ConfigurationError, match="off_threshold"):
        ArbiterParams(on_threshold=0.5, off_threshold=0.6)
    with pytest.raises(ConfigurationError, match=r"consecutive must be a whole number, got 2\.5"):
        ArbiterParams(consecutive=2.5)
    with pytest.raises(ConfigurationError, match="override_steps must be a whole number, got True"):
        ArbiterParams(override_steps=True)
    with pytest.raises(ValueError, match="shape"):
        _arbiter().update(np.ones(4) / 4, operator_velocity_world_m_s=STILL, assist_heading_world_m=AHEAD)


def test_threshold_sweep_prefers_fast_settings_without_wrong_engagements():
    # The recogniser is briefly sure of the wrong class (index 1) before settling on the true one.
    probabilities = np.tile(_sure(1, 0.96), (200, 1))
    probabilities[40:] = _sure(0, 0.97)
    streams = [ProbabilityStream("post_in", "validation1", 0, probabilities.astype(np.float32), 0.01)]

    def replay(consecutive):
        params = ArbiterParams(on_threshold=0.9, margin=0.5, consecutive=consecutive)
        return replay_engagements(probabilities, task_names=NAMES, params=params, dt_s=0.01)

    # k = 30 engages on the wrong class, releases when the favourite changes (step 40), then
    # engages right after 30 more agreeing decisions.
    assert replay(30) == [(29, 1), (70, 0)]
    assert replay(60) == [(99, 0)]
    chosen = choose(sweep(streams, task_names=NAMES), max_wrong_rate=0.0)
    assert chosen.wrong_rate == 0.0 and chosen.consecutive > 40


@pytest.mark.integration
def test_validation_streams_come_from_the_varied_person_of_the_study():
    from agents.autocomplete.shipped import SHIPPED_MODEL_PATH
    from agents.study.threshold_tuning import record_stream, tune_thresholds, validation_personas
    from intent.model import IntentModel

    model = IntentModel.load(SHIPPED_MODEL_PATH)
    persona = validation_personas(1)[0]

    def stream(variability):
        return record_stream(model=model, task="place_floor", persona=persona, seed=3, variability=variability)

    low, varied, again = stream("low"), stream("realistic"), stream("realistic")
    np.testing.assert_array_equal(varied.probabilities, again.probabilities)  # one person per seed
    # The realistic person waits before moving (motion onset after the recording starts).
    assert len(varied.probabilities) > len(low.probabilities)
    with pytest.raises(ConfigurationError, match="unknown variability 'wild'"):
        tune_thresholds(
            model_path=SHIPPED_MODEL_PATH, tasks=("place_floor",), personas=[persona], seeds=(0,), variability="wild"
        )
    with pytest.raises(ConfigurationError, match=r"tasks \['stack'\] are not among the model's classes"):
        tune_thresholds(model_path=SHIPPED_MODEL_PATH, tasks=("stack",), personas=[persona], seeds=(0,))


@pytest.mark.integration
def test_tuning_on_two_worker_processes_chooses_as_on_one():
    from agents.autocomplete.shipped import SHIPPED_MODEL_PATH
    from agents.study.threshold_tuning import tune_thresholds, validation_personas

    def tune(workers):
        return tune_thresholds(
            model_path=SHIPPED_MODEL_PATH,
            tasks=("place_floor", "post_in"),
            personas=validation_personas(1),
            seeds=(0,),
            progress=False,
            workers=workers,
        )

    serial, parallel = tune(1), tune(2)
    assert parallel == serial  # the same chosen params, sweep rows (in order) and chosen row
