"""Shared control: when the assist takes over, how strongly, and when it hands back.

The arbiter reads the online recogniser's calibrated probabilities once per env step (a
decision) and the operator's hand motion, and sets the blend weight of the assist:

* engage on task T when T's probability is at least ``on_threshold`` and beats the runner-up by
  ``margin``, for ``consecutive`` decisions in a row;
* while engaged the weight rises at ``ramp_up_per_s`` to 1; it falls at ``ramp_down_per_s`` to
  0 once the arbiter releases: when T's probability drops below ``off_threshold`` or another
  task becomes the recognised one while the operator's hand moves (faster than
  ``active_speed_m_s``), or when the completer has finished or stopped. With the hand at rest
  the recogniser reads the assist's own motion in the arm's signals, and early in an episode it
  can then talk itself out of a correct takeover (a probe carried round the canister looks like
  a probe carried back to its holder); that is no evidence about the operator;
* an override releases at once (weight 0 in one step): the operator's hand moves faster than
  ``override_speed_m_s`` against the assist's heading (the way from the TCP to the waypoint the
  assist is driving to; cosine below ``override_cosine``) for ``override_steps`` steps. The
  heading, unlike the assist's velocity, is defined while the assist dwells or starts a leg. The overridden task is then blocked until the recogniser has
  preferred another task for ``consecutive`` decisions, so the assist does not grab back what
  the operator just refused.

So once engaged the operator's own hand is the evidence that counts: its override ends a wrong
takeover. Thresholds are chosen on validation operators
(:mod:`agents.study.threshold_tuning`).
"""

from __future__ import annotations

import enum
import json
import numbers
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from glovebox_env.action_layout import ACTION_VELOCITY
from glovebox_env.errors import ConfigurationError


@dataclass(frozen=True)
class ArbiterParams:
    """Thresholds and rates of the :class:`Arbiter` (decisions at the env rate, 100 Hz).

    Attributes:
        on_threshold: top probability needed to engage.
        margin: lead over the runner-up needed to engage.
        consecutive: decisions in a row that must agree before engaging.
        off_threshold: probability of the engaged task below which the assist releases.
        ramp_up_per_s: blend-weight rise [1/s].
        ramp_down_per_s: blend-weight fall on a release [1/s].
        override_speed_m_s: operator hand speed (slave scale) that can override [m/s].
        override_cosine: cosine between the operator's motion and the assist's heading below
            which the operator opposes the assist.
        override_steps: steps of opposing motion that trigger an override; 0.4 s, longer than an
            operator's reaction delay (0.15-0.35 s), so the motion a person is still finishing
            when the assist takes over is not taken for a refusal.
        active_speed_m_s: operator hand speed above which the recogniser's doubts may release
            the assist [m/s].
    """

    on_threshold: float = 0.9
    margin: float = 0.5
    consecutive: int = 30
    off_threshold: float = 0.5
    ramp_up_per_s: float = 1.5
    ramp_down_per_s: float = 2.0
    override_speed_m_s: float = 0.04
    override_cosine: float = 0.0
    override_steps: int = 40
    active_speed_m_s: float = 0.01

    def __post_init__(self) -> None:
        for name in ("consecutive", "override_steps"):
            value = getattr(self, name)
            # bool is an int to Python; a count of True decisions is a mistake in the file.
            if isinstance(value, bool) or not isinstance(value, numbers.Integral):
                raise ConfigurationError(f"ArbiterParams.{name} must be a whole number, got {value!r}")
        if not 0.0 < self.off_threshold < self.on_threshold <= 1.0:
            raise ConfigurationError(
                f"thresholds need 0 < off_threshold < on_threshold <= 1, got {self.off_threshold}, {self.on_threshold}"
            )
        if not (0.0 <= self.margin < 1.0 and self.consecutive >= 1 and self.override_steps >= 1):
            raise ConfigurationError(f"bad margin / consecutive / override_steps in {self}")
        if not (
            self.ramp_up_per_s > 0.0
            and self.ramp_down_per_s > 0.0
            and self.override_speed_m_s > self.active_speed_m_s >= 0.0
        ):
            raise ConfigurationError(f"ramps must be positive and override_speed > active_speed >= 0 in {self}")


def save_arbiter_params(path: Path, params: ArbiterParams, *, provenance: dict[str, object]) -> None:
    """Write the chosen parameters with how they were chosen (JSON)."""
    if path.is_dir():
        raise ConfigurationError(f"{path} is a folder; give a file name")
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_suffix(path.suffix + ".tmp")
    temporary.write_text(json.dumps({"arbiter": asdict(params), "provenance": provenance}, indent=2) + "\n")
    temporary.replace(path)


def load_arbiter_params(path: Path) -> ArbiterParams:
    """Read parameters written by :func:`save_arbiter_params`; a bad file says what is wrong."""
    try:
        document = json.loads(Path(path).read_text())
        values = document["arbiter"]
        return ArbiterParams(**values)
    except FileNotFoundError:
        raise ConfigurationError(f"no arbiter parameters at {path}") from None
    except (json.JSONDecodeError, KeyError, TypeError) as error:
        raise ConfigurationError(f"{path} is not an arbiter-parameter file ({error})") from None


class ArbiterEvent(enum.Enum):
    """What changed at a decision."""

    NONE = "none"
    ENGAGE = "engage"
    RELEASE = "release"
    OVERRIDE = "override"


@dataclass(frozen=True)
class Decision:
    """The arbiter's output for one step.

    Attributes:
        blend_weight: assist share for the next step, 0 to 1.
        task: the task the assist works on (or is letting go of), else None.
        event: what happened at this decision.
    """

    blend_weight: float
    task: str | None
    event: ArbiterEvent


def engage_candidate(probabilities: NDArray[np.floating], *, on_threshold: float, margin: float) -> int | None:
    """Class index whose probability passes the on-threshold with the margin, else None."""
    order = np.argsort(probabilities)
    best, runner_up = int(order[-1]), float(probabilities[order[-2]]) if len(order) > 1 else 0.0
    top = float(probabilities[best])
    return best if top >= on_threshold and top - runner_up >= margin else None


class Arbiter:
    """The engage / blend / release / override state machine.

    Args:
        task_names: task name of each class index of the recogniser, (K,).
        params: thresholds and rates.
        dt_s: decision period (the env step) [s].
    """

    def __init__(self, *, task_names: tuple[str, ...], params: ArbiterParams, dt_s: float) -> None:
        self.task_names = task_names
        self.params = params
        self.dt_s = dt_s
        self.reset()

    def reset(self) -> None:
        """Operator in control, nothing blocked (a new episode)."""
        self.weight = 0.0
        self.task: str | None = None
        self.engaged = False
        self._streak_class: int | None = None
        self._streak = 0
        self._opposing = 0
        self._blocked: int | None = None
        self._unblock_streak = 0
        self._engaged_class = -1

    def _count_streak(self, candidate: int | None) -> int:
        if candidate is None or candidate != self._streak_class:
            self._streak_class = candidate
            self._streak = 0 if candidate is None else 1
        else:
            self._streak += 1
        return self._streak

    def update(
        self,
        probabilities: NDArray[np.floating],
        *,
        operator_velocity_world_m_s: NDArray[np.floating],
        assist_heading_world_m: NDArray[np.floating],
        assist_done: bool = False,
    ) -> Decision:
        """One decision (see the module docstring).

        Args:
            probabilities: the recogniser's class probabilities, (K,).
            operator_velocity_world_m_s: the operator's hand velocity at slave scale [m/s], (3,).
            assist_heading_world_m: from the TCP to the assist's current waypoint [m], (3,).
            assist_done: the completer has finished or stopped, so the assist lets go.
        """
        p = self.params
        probabilities = np.asarray(probabilities, dtype=float)
        if probabilities.shape != (len(self.task_names),) or not np.all(np.isfinite(probabilities)):
            raise ValueError(f"probabilities must be finite with shape ({len(self.task_names)},), got {probabilities}")
        top = int(probabilities.argmax())
        self._update_block(top)
        if not self.engaged:
            candidate = engage_candidate(probabilities, on_threshold=p.on_threshold, margin=p.margin)
            if candidate == self._blocked:
                candidate = None
            if self._count_streak(candidate) >= p.consecutive and not assist_done:
                assert candidate is not None
                self.engaged = True
                self.task = self.task_names[candidate]
                self._engaged_class = candidate
                self._opposing = 0
                # From the weight a release may have left: the blend never jumps.
                self.weight = min(1.0, self.weight + p.ramp_up_per_s * self.dt_s)
                return Decision(self.weight, self.task, ArbiterEvent.ENGAGE)
            # Not engaged: a weight left from a release ramps down.
            self.weight = max(0.0, self.weight - p.ramp_down_per_s * self.dt_s)
            return Decision(self.weight, self.task if self.weight > 0.0 else None, ArbiterEvent.NONE)

        if self.opposes(np.asarray(operator_velocity_world_m_s, float), np.asarray(assist_heading_world_m, float)):
            self._blocked = self._engaged_class
            self._unblock_streak = 0
            return self._release(ArbiterEvent.OVERRIDE, immediate=True)
        engaged_probability = float(probabilities[self._engaged_class])
        doubted = engaged_probability < p.off_threshold or top != self._engaged_class
        # With the operator's hand at rest the arm's signals are the assist's own motion: what
        # the recogniser reads then says nothing about the operator, so it cannot end the assist.
        operator_active = float(np.linalg.norm(operator_velocity_world_m_s)) > p.active_speed_m_s
        if assist_done or (doubted and operator_active):
            return self._release(ArbiterEvent.RELEASE, immediate=False)
        self.weight = min(1.0, self.weight + p.ramp_up_per_s * self.dt_s)
        return Decision(self.weight, self.task, ArbiterEvent.NONE)

    def _release(self, event: ArbiterEvent, *, immediate: bool) -> Decision:
        self.engaged = False
        self._streak_class, self._streak = None, 0
        task = self.task
        if immediate:
            self.weight = 0.0
        else:
            self.weight = max(0.0, self.weight - self.params.ramp_down_per_s * self.dt_s)
        return Decision(self.weight, task, event)

    def _update_block(self, top: int) -> None:
        if self._blocked is None:
            return
        self._unblock_streak = self._unblock_streak + 1 if top != self._blocked else 0
        if self._unblock_streak >= self.params.consecutive:
            self._blocked = None

    def opposes(self, operator: NDArray[np.float64], heading: NDArray[np.float64]) -> bool:
        """One step of the override test: the hand has opposed ``heading`` for ``override_steps`` steps.

        ``operator``: the hand's velocity at slave scale [m/s], (3,); ``heading``: from the TCP to
        the assist's waypoint [m], (3,).
        """
        p = self.params
        speed = float(np.linalg.norm(operator))
        distance = float(np.linalg.norm(heading))
        opposing = False
        if speed > p.override_speed_m_s:
            # Against the assist's heading; with the assist on its goal any firm motion opposes.
            cosine = float(operator @ heading) / (speed * distance) if distance > 1e-3 else -1.0
            opposing = cosine < p.override_cosine
        self._opposing = self._opposing + 1 if opposing else 0
        return self._opposing >= p.override_steps


def hand_velocity_world(
    action: NDArray[np.floating], *, max_handle_speed_m_s: float, motion_scale: float
) -> NDArray[np.float64]:
    """The operator's hand velocity in a Glovebox-v0 action, at slave scale [m/s], (3,).

    The master's axes are the world's (the mapping is a translation and a scale).
    """
    return np.clip(np.asarray(action[ACTION_VELOCITY], dtype=float), -1.0, 1.0) * (max_handle_speed_m_s * motion_scale)
