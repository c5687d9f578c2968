"""How much one simulated person varies from trial to trial: the variability level and its habits.

A person repeating a glovebox task does not repeat it: the tempo changes from trial to trial and
drifts with practice and fatigue, they stop to look before a move, they start and stop the
recording late, they choose another approach or grasp yaw, they re-index the master in several
ways, and now and then they err and recover. :class:`TrialHabits` holds what one trial of one
person does in each of these respects; :func:`draw_habits` draws it from the ranges of
:data:`HUMAN_RANGES` scaled by a *variability level*:

* ``low`` (0): none of it. The operator is the regular one of :mod:`human_operator` and the
  recordings are bit for bit those of the regression digests (``benchmarks/recording_digests.py``).
* ``realistic`` (1, the default): the ranges of :data:`HUMAN_RANGES` as given.
* ``high`` (2): spreads and rates doubled, for stress tests. Any number >= 0 scales the same way.

Each range names its source in :attr:`HumanRange.source`; where no published figure exists for
this setting the range is marked an assumption there (docs/operators.md lists them all). The
habits draw from their own random generator (``habit_rng``), never from the operator's, so the
operator's own noise, hesitations and aiming errors keep their random stream at every level.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np

from glovebox_env.errors import ConfigurationError

#: The named levels.
VARIABILITY_LEVELS: dict[str, float] = {"low": 0.0, "realistic": 1.0, "high": 2.0}
#: The level generation and the operators use unless told otherwise.
DEFAULT_VARIABILITY = "realistic"
#: Largest level accepted: beyond it probabilities saturate and the operators stop finishing.
MAX_VARIABILITY = 4.0


@dataclass(frozen=True)
class HumanRange:
    """A behaviour's documented range at the ``realistic`` level.

    Attributes:
        low, high: the range [unit].
        unit: its unit.
        source: where the range comes from ("assumption: ..." where nothing published gives it).
    """

    low: float
    high: float
    unit: str
    source: str


KLM = "Card, Moran & Newell 1980, The keystroke-level model, CACM 23(7)"
#: The behaviours and their ranges (see the module docstring). Probabilities are per occasion.
HUMAN_RANGES: dict[str, HumanRange] = {
    "tempo_cv": HumanRange(
        0.05,
        0.12,
        "-",
        "trial-to-trial spread of movement time of one person: 5-12 % (Schmidt et al. 1979, Psychol. Rev. 86)",
    ),
    "practice_exponent": HumanRange(
        0.2, 0.5, "-", "power law of practice T = A + B N^-alpha (Newell & Rosenbloom 1981, Cognitive skills)"
    ),
    "practice_excess": HumanRange(
        0.1,
        0.3,
        "-",
        "first trial's excess over the practised time, B/A; assumption for operators already trained on the rig",
    ),
    "fatigue_per_trial": HumanRange(
        0.0, 0.005, "-", "slowing per trial over a series; assumption (no published figure for glovebox work)"
    ),
    "think_s": HumanRange(0.6, 1.8, "s", f"mental preparation before a sub-task, M = 1.35 s ({KLM})"),
    "look_probability": HumanRange(
        0.15, 0.3, "-", f"chance of a look (an M) before a single move within a sub-task; assumption after {KLM}"
    ),
    "onset_s": HumanRange(
        0.8, 2.5, "s", f"record pressed to first motion: keystroke 0.2 s, homing 0.4 s, M 1.35 s ({KLM})"
    ),
    "end_s": HumanRange(0.6, 2.0, "s", f"task done to record stopped: M, homing, keystroke ({KLM})"),
    "overshoot_probability": HumanRange(
        0.1,
        0.3,
        "-",
        "aimed moves whose primary sub-movement overshoots and is corrected (Meyer et al. 1988, Psychol. Rev. 95; "
        "Elliott, Helsen & Chua 2001, Psychol. Bull. 127)",
    ),
    "overshoot_fraction": HumanRange(
        0.04, 0.1, "-", "overshoot as a fraction of the move's length (Elliott, Helsen & Chua 2001)"
    ),
    "early_closure_probability": HumanRange(
        0.05, 0.15, "-", "grasps closed too early and tried again; assumption (slips of action, Reason 1990)"
    ),
    "bump_probability": HumanRange(
        0.05, 0.2, "-", "set-downs that come down too far and back off; assumption (Reason 1990)"
    ),
    "slip_probability": HumanRange(
        0.02,
        0.06,
        "-",
        "grips too light to hold, the object slipping back and grasped again; assumption (Reason 1990)",
    ),
    "anticipatory_reindex_probability": HumanRange(
        0.2,
        0.6,
        "-",
        "re-indexing at rest before a long move, rather than at the edge during it; assumption (the paper names "
        "re-indexing the main source of operator variability)",
    ),
    "small_reindex_probability": HumanRange(
        0.1, 0.4, "-", "re-indexes that stop halfway, so several small ones replace one; assumption"
    ),
    "split_reindex_probability": HumanRange(
        0.1,
        0.4,
        "-",
        "re-indexes done as translation, then rotation (the Virtuose's TRANS and ROT modes, VirtuoseAPI); assumption",
    ),
    "grasp_yaw_rad": HumanRange(
        0.0,
        0.35,
        "rad",
        "spread of the tool's yaw about vertical for a symmetric object: end-state comfort, Rosenbaum et al. "
        "1990; range an assumption",
    ),
    "via_probability": HumanRange(0.1, 0.3, "-", "long transfers taken through a via point of one's own; assumption"),
    "via_offset_m": HumanRange(0.02, 0.06, "m", "how far such a via lies off the straight line; assumption"),
    "park_probability": HumanRange(
        0.1, 0.3, "-", "parking the arm elsewhere between the tasks of a sequence; assumption"
    ),
    "ring_reverse_probability": HumanRange(0.3, 0.5, "-", "surveying the rings the other way round; assumption"),
    "ring_lift_m": HumanRange(0.0, 0.02, "m", "survey rings flown higher than planned; assumption"),
}


def _middle(name: str) -> float:
    rule = HUMAN_RANGES[name]
    return 0.5 * (rule.low + rule.high)


def variability_level(value: str | float) -> float:
    """The level named by ``value``: "low", "realistic", "high", or a number in [0, MAX_VARIABILITY]."""
    if isinstance(value, str):
        if value in VARIABILITY_LEVELS:
            return VARIABILITY_LEVELS[value]
        try:
            number = float(value)
        except ValueError:
            raise ConfigurationError(
                f"unknown variability {value!r}; use {list(VARIABILITY_LEVELS)} or a number in [0, {MAX_VARIABILITY:g}]"
            ) from None
    else:
        number = float(value)
    if not (math.isfinite(number) and 0.0 <= number <= MAX_VARIABILITY):
        raise ConfigurationError(f"variability must lie in [0, {MAX_VARIABILITY:g}], got {value!r}")
    return number


def variability_name(value: str | float) -> str:
    """How the manifest writes a level: its name where it has one, else the number."""
    level = variability_level(value)
    for name, named in VARIABILITY_LEVELS.items():
        if level == named:
            return name
    return f"{level:g}"


@dataclass(frozen=True)
class SeriesHabits:
    """What stays the same for one person over a series of trials: the practice and fatigue curves.

    The tempo factor of trial n (1-based) is (1 + excess n^-exponent) x (1 + fatigue (n - 1)):
    the persona's parameters are the practised pace, the first trials slower by up to the
    excess, later ones nearer the practised pace, and slower again as fatigue builds.
    """

    practice_exponent: float
    practice_excess: float
    fatigue_per_trial: float

    def tempo(self, trial: int) -> float:
        """The practice and fatigue factor on durations for the series' ``trial``-th trial (1-based)."""
        practice = 1.0 + self.practice_excess * trial**-self.practice_exponent
        return practice * (1.0 + self.fatigue_per_trial * (trial - 1))


@dataclass(frozen=True)
class TrialHabits:
    """What one trial of one person does differently (see :func:`draw_habits`).

    Attributes:
        level: the variability level drawn at.
        tempo: factor on every movement's duration and on the pauses [-] (>1: slower).
        onset_s: from the start of the recording to the first move [s].
        end_s: from the end of the task to the end of the recording [s].
        think_s: the mean pause before each sub-task of a sequence [s].
        look_probability: chance of a look of about ``think_s`` before a single move [-].
        overshoot_probability, overshoot_fraction: chance that a long move or a large turn (the
            tool turned down) overshoots, and by what fraction of its length or angle [-].
        bump_probability: chance that a set-down comes down too far onto the surface [-].
        early_closure_probability: chance that a grasp closes too early, above the object [-].
        slip_probability: chance that a grip is too light and the object slips back out [-].
        anticipatory_probability: chance of re-indexing at rest before a move that would take
            the handle past its threshold [-].
        small_reindex_probability: chance that a re-index stops halfway back [-].
        split_reindex_probability: chance that a re-index does translation, then rotation [-].
        grasp_yaw_rad: the tool's yaw about world z on every keyframe of this trial [rad].
        via_probability, via_offset_m: chance of a via point on a long transfer, and its offset [m].
        park_probability: chance of parking elsewhere before the next task of a sequence [-].
        ring_reverse: survey the rings the other way round.
        ring_lift_m: fly the survey rings this much higher [m].
    """

    level: float
    tempo: float
    onset_s: float
    end_s: float
    think_s: float
    look_probability: float
    overshoot_probability: float
    overshoot_fraction: float
    bump_probability: float
    early_closure_probability: float
    slip_probability: float
    anticipatory_probability: float
    small_reindex_probability: float
    split_reindex_probability: float
    grasp_yaw_rad: float
    via_probability: float
    via_offset_m: float
    park_probability: float
    ring_reverse: bool
    ring_lift_m: float


def series_rng(persona: str, level: float) -> np.random.Generator:
    """The generator of a person's series habits: the same for every trial of ``persona`` at ``level``."""
    return np.random.default_rng([zlib.crc32(persona.encode()), round(1000 * level), 7])


def draw_series(level: float, rng: np.random.Generator) -> SeriesHabits:
    """One person's practice and fatigue curves at ``level`` (>0)."""
    exponent = HUMAN_RANGES["practice_exponent"]
    excess = HUMAN_RANGES["practice_excess"]
    fatigue = HUMAN_RANGES["fatigue_per_trial"]
    return SeriesHabits(
        practice_exponent=float(rng.uniform(exponent.low, exponent.high)),
        practice_excess=level * float(rng.uniform(excess.low, excess.high)),
        fatigue_per_trial=level * float(rng.uniform(fatigue.low, fatigue.high)),
    )


def _probability(name: str, level: float, rng: np.random.Generator) -> float:
    rule = HUMAN_RANGES[name]
    return min(0.9, level * float(rng.uniform(rule.low, rule.high)))


def _spread(name: str, level: float, rng: np.random.Generator) -> float:
    """A duration drawn log-normally about the range's middle, its spread growing with ``level``."""
    rule = HUMAN_RANGES[name]
    middle = _middle(name)
    # The range spans about +-2 sigma at the realistic level.
    sigma = level * math.log(rule.high / rule.low) / 4.0
    return middle * float(np.exp(rng.normal(0.0, sigma)))


def draw_habits(level: float, rng: np.random.Generator, *, series: SeriesHabits, trial: int) -> TrialHabits | None:
    """One trial's habits at ``level``; None at level 0 (the regular operator, today's recordings).

    ``rng`` is the trial's habit generator (never the operator's own); ``series`` and ``trial``
    (1-based) give the practice and fatigue factor.
    """
    if level == 0.0:
        return None
    tempo_cv = level * float(rng.uniform(HUMAN_RANGES["tempo_cv"].low, HUMAN_RANGES["tempo_cv"].high))
    tempo = float(np.exp(rng.normal(0.0, tempo_cv))) * series.tempo(trial)
    overshoot = HUMAN_RANGES["overshoot_fraction"]
    via_offset = HUMAN_RANGES["via_offset_m"]
    yaw = HUMAN_RANGES["grasp_yaw_rad"]
    lift = HUMAN_RANGES["ring_lift_m"]
    return TrialHabits(
        level=level,
        tempo=tempo,
        onset_s=_spread("onset_s", level, rng),
        end_s=_spread("end_s", level, rng),
        think_s=_spread("think_s", level, rng),
        look_probability=_probability("look_probability", level, rng),
        overshoot_probability=_probability("overshoot_probability", level, rng),
        overshoot_fraction=min(0.25, level * float(rng.uniform(overshoot.low, overshoot.high))),
        bump_probability=_probability("bump_probability", level, rng),
        early_closure_probability=_probability("early_closure_probability", level, rng),
        slip_probability=_probability("slip_probability", level, rng),
        anticipatory_probability=_probability("anticipatory_reindex_probability", level, rng),
        small_reindex_probability=_probability("small_reindex_probability", level, rng),
        split_reindex_probability=_probability("split_reindex_probability", level, rng),
        # Clipped at every level: a wider yaw takes the fingers into the port's walls.
        grasp_yaw_rad=float(np.clip(rng.normal(0.0, level * yaw.high / 2.0), -yaw.high, yaw.high)),
        via_probability=_probability("via_probability", level, rng),
        via_offset_m=min(0.08, level * float(rng.uniform(via_offset.low, via_offset.high))),
        park_probability=_probability("park_probability", level, rng),
        ring_reverse=bool(rng.random() < _probability("ring_reverse_probability", level, rng)),
        ring_lift_m=min(0.04, level * float(rng.uniform(lift.low, lift.high))),
    )


def trial_habits(
    variability: str | float, *, persona: str, seed: int, trial: int
) -> tuple[TrialHabits | None, np.random.Generator]:
    """The habits of ``persona``'s ``trial``-th trial (1-based) at ``variability``, and their generator.

    None at ``low``. The generator is seeded from the trial's ``seed`` apart from the operator's
    (``default_rng(seed)``), so the operator's own draws are those of the regular operator at
    every level; the practice and fatigue curves are the person's over the whole series
    (:func:`series_rng`).
    """
    level = variability_level(variability)
    habit_rng = np.random.default_rng([seed, 1])
    if level == 0.0:
        return None, habit_rng
    series = draw_series(level, series_rng(persona, level))
    return draw_habits(level, habit_rng, series=series, trial=trial), habit_rng
