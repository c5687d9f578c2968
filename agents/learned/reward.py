"""The reward of ``GloveboxAssist-v0``.

Task progress and success, less operator effort, contacts and deviation from what the operator
is doing. Terms are summed over the control steps of one assist decision; each is also in ``info`` as
``reward_<name>``. Progress is potential-based within a task phase (the drop in the TCP's
distance to the phase's goal point, and the survey coverage gained), so a policy cannot farm it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np

from agents.episode.effort_meter import StepEffort
from glovebox_env.errors import ConfigurationError

REWARD_TERMS = ("success", "progress", "coverage", "time", "effort", "contact", "deviation", "correction")


@dataclass(frozen=True)
class AssistRewardWeights:
    """Weights of the reward terms (all >= 0; the sign is the term's).

    Attributes:
        success: once, on the step the task succeeds.
        progress_per_m: per metre the TCP closes on the current phase's goal point.
        coverage: per unit of survey coverage gained (surveys only).
        time_per_s: cost per second of episode (the operator's time).
        path_per_m: cost per metre of handle travel (master frame).
        clutch: cost per clutch press.
        work_per_j: cost per joule the hand works against the rendered force.
        contact_per_s: cost per second in contact with the glovebox.
        deviation_per_m: cost per metre of handle travel while the assist holds a share of the
            arm, times that share: the operator driving against, or around, the assist.
        correction: residual mode only: cost per decision of the squared residual action after
            its dead band (sum over its entries), so the policy corrects the rule-based assist only where that
            pays; the effort a jittering correction causes (it drags the resting hand through
            the guidance force) arrives later and noisier than this.
    """

    success: float = 20.0
    progress_per_m: float = 10.0
    coverage: float = 10.0
    time_per_s: float = 1.0
    path_per_m: float = 20.0
    clutch: float = 1.0
    work_per_j: float = 2.0
    contact_per_s: float = 20.0
    deviation_per_m: float = 50.0
    correction: float = 1.0

    def __post_init__(self) -> None:
        negative = [field.name for field in fields(self) if not getattr(self, field.name) >= 0.0]
        if negative:
            raise ConfigurationError(f"reward weights must be >= 0, got negative or NaN {negative} in {self}")

    @classmethod
    def from_dict(cls, values: dict[str, float]) -> AssistRewardWeights:
        """From a settings dict; unknown keys are an error."""
        known = {field.name for field in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ConfigurationError(f"unknown reward weights {unknown}; known: {sorted(known)}")
        return cls(**{key: float(value) for key, value in values.items()})

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass
class PhaseProgress:
    """The last step's phase, distance to its goal [m] and survey coverage (for the potentials)."""

    phase: str
    distance_m: float
    coverage: float


def step_reward_terms(
    weights: AssistRewardWeights,
    *,
    effort: StepEffort,
    previous: PhaseProgress,
    current: PhaseProgress,
    success: bool,
    assist_weight: float,
    operator_resting: bool,
    dt_s: float,
) -> dict[str, float]:
    """The reward terms of one control step (see :class:`AssistRewardWeights`)."""
    closing_m = previous.distance_m - current.distance_m if current.phase == previous.phase else 0.0
    deviation_m = 0.0 if operator_resting else assist_weight * effort.path_m
    return {
        "success": weights.success if success else 0.0,
        "progress": weights.progress_per_m * closing_m,
        "coverage": weights.coverage * max(0.0, current.coverage - previous.coverage),
        "time": -weights.time_per_s * dt_s,
        "effort": -(
            weights.path_per_m * effort.path_m
            + weights.clutch * effort.clutch_presses
            + weights.work_per_j * effort.work_j
        ),
        "contact": -weights.contact_per_s * dt_s if effort.contact else 0.0,
        "deviation": -weights.deviation_per_m * deviation_m,
        "correction": 0.0,  # charged once per decision: correction_cost
    }


def correction_cost(weights: AssistRewardWeights, action: np.ndarray) -> float:
    """The residual's per-decision cost of its action (see ``AssistRewardWeights.correction``)."""
    return -weights.correction * float(np.sum(np.square(action)))
