"""What a learned assist's action does on Glovebox-v0's assist channel.

Three modes, each turning the policy's action (held for one decision) into an
:class:`~glovebox_env.haptics.assist_channel.AssistCommand` per control step:

``direct`` (action (5,) in [-1, 1]): the policy drives alone. ``a[0]`` asks for a blend weight
(a + 1) / 2, reached at the arbiter's ramp rates (so the blend never jumps); ``a[1:4]`` is the
assist's TCP velocity, world frame, x 0.2 m/s, integrated from where the arm is driven when the
assist starts and kept within 5 cm of the TCP; ``a[4]`` the gripper closure (a + 1) / 2. The
orientation stays the operator's. While the asked-for weight is at least 0.5 the assist claims
the task, and the operator is shown it.

``residual`` (action (4,) in [-1, 1]): a correction of the rule-based assist (arbiter and
Pinocchio completer, :class:`~agents.autocomplete.rule_assist.RuleAssist`), through a dead band of 0.1 (an
entry a acts as sign(a) max(0, |a| - 0.1) / 0.9). ``a[0:3]`` offsets the completer's
target, world frame, x 3 cm (the offset moves at most 0.05 m/s; the completer then judges its
arrival at a waypoint against the corrected point); ``a[3]`` gates the arbiter's weight: the gate
follows clip(2 + 2a, 0, 1) (open for a >= -0.5, closed at -1) at the same ramp rates, and the
blend weight is the arbiter's times the gate (so an override still drops it at once).
The zero action is the rule-based assist itself. The operator is shown the arbiter's task while
the gate is at least half open.

``arbitration`` (action (1 + K,) in [-1, 1], K the recogniser's classes): the policy arbitrates
and the completers move. ``a[0]`` is the residual's gate on the arbiter's weight (above);
``a[1:]`` are task preferences: after the same dead band, x 4, they are added to the log of the
recogniser's probabilities, and the arbiter engages, holds and releases on the re-normalised
result. A preference can so commit the assist to a task the recogniser is not yet sure of, or
hold it back from one it is; the arbiter's override and its ramps stay as they are, and the
wrong-takeover count is the arbiter's. The zero action is the rule-based assist itself.

When the blend weight starts to fall the master re-anchors at the arm's target, so the falling
weight hands the arm back where it is instead of dragging it to where the operator left it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from agents.autocomplete.arbiter import ArbiterParams
from agents.autocomplete.rule_assist import RuleAssist
from glovebox_env.env import GloveboxEnv
from glovebox_env.errors import ConfigurationError
from glovebox_env.haptics.assist_channel import AssistCommand

ASSIST_MODES = ("direct", "residual", "arbitration")
#: Modes built on the rule-based assist (their zero action is the rule).
RULE_MODES = ("residual", "arbitration")
#: Task-preference scale of the arbitration mode [log-probability per unit action].
PREFERENCE_SCALE = 4.0


def action_size(mode: str, num_classes: int) -> int:
    """Length of a ``mode`` action with a recogniser of ``num_classes`` classes."""
    return {"direct": 5, "residual": 4, "arbitration": 1 + num_classes}[mode]


#: Asked-for weight at or above which a direct assist claims the task.
CLAIM_WEIGHT = 0.5


@dataclass(frozen=True)
class AssistActionLimits:
    """Scales and rates of the learned assist's action.

    Attributes:
        max_speed_m_s: direct mode's TCP speed at |a| = 1 [m/s].
        max_lead_m: how far a direct target may lead the TCP [m].
        max_offset_m: residual mode's target offset at |a| = 1 [m].
        residual_deadband: residual and arbitration entries below this in size count as zero
            (the rest is rescaled to reach full scale at 1), so a policy's small output noise
            leaves the rule-based assist exactly as it is.
        max_offset_rate_m_s: fastest change of that offset [m/s].
        weight_rise_per_s: blend weight ramp up [1/s] (the arbiter's).
        weight_fall_per_s: blend weight ramp down [1/s] (the arbiter's).
    """

    max_speed_m_s: float = 0.2
    max_lead_m: float = 0.05
    max_offset_m: float = 0.03
    residual_deadband: float = 0.1
    max_offset_rate_m_s: float = 0.05
    weight_rise_per_s: float = ArbiterParams.ramp_up_per_s
    weight_fall_per_s: float = ArbiterParams.ramp_down_per_s

    def __post_init__(self) -> None:
        values = (
            self.max_speed_m_s,
            self.max_lead_m,
            self.max_offset_m,
            self.max_offset_rate_m_s,
            self.weight_rise_per_s,
            self.weight_fall_per_s,
        )
        if not all(math.isfinite(value) and value > 0.0 for value in values):
            raise ConfigurationError(f"assist action limits must be positive and finite, got {self}")
        if not 0.0 <= self.residual_deadband < 1.0:
            raise ConfigurationError(f"residual_deadband must lie in [0, 1), got {self.residual_deadband}")


def _slew(value: float, set_point: float, *, rise: float, fall: float) -> float:
    """One step of ``value`` towards ``set_point``, rising at most ``rise``, falling at most ``fall``."""
    return min(set_point, value + rise) if set_point >= value else max(set_point, value - fall)


class _ReleaseWatch:
    """Re-anchors the master when the blend weight starts to fall (module docstring)."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._weight = 0.0
        self._falling = False

    def watch(self, env: GloveboxEnv, weight: float) -> None:
        falling = weight < self._weight
        if falling and not self._falling and weight > 0.0:
            env.reanchor_operator()
        self._falling = falling
        self._weight = weight


def deadband(action: NDArray[np.floating], width: float) -> NDArray[np.float64]:
    """Entries within ``width`` of 0 become 0; the rest shrink towards 0 by ``width``, rescaled so 1 stays 1."""
    values = np.asarray(action, dtype=float)
    return np.sign(values) * np.maximum(0.0, np.abs(values) - width) / (1.0 - width)


class _LearnedChannel:
    """What both modes share: the held action, the weight's ramp rates and the release watch."""

    mode = ""

    def __init__(self, *, limits: AssistActionLimits, dt_s: float, action_size: int) -> None:
        self.limits = limits
        self.dt_s = dt_s
        self._rise = limits.weight_rise_per_s * dt_s
        self._fall = limits.weight_fall_per_s * dt_s
        self._release = _ReleaseWatch()
        self.weight = 0.0
        self.action = np.zeros(action_size)

    def _reset_channel(self) -> None:
        self._release.reset()
        self.weight = 0.0
        self.action = np.zeros_like(self.action)

    def set_action(self, action: NDArray[np.floating]) -> None:
        """Hold the policy's action (clipped to [-1, 1]) until the next decision."""
        self.action = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)


class DirectAssist(_LearnedChannel):
    """The ``direct`` mode (module docstring); counts its claims like the rule assist's engagements."""

    mode = "direct"

    def __init__(self, *, task: str, limits: AssistActionLimits, dt_s: float) -> None:
        super().__init__(limits=limits, dt_s=dt_s, action_size=action_size("direct", 0))
        self.task = task
        self.reset(true_task=task)

    def reset(self, *, true_task: str) -> None:
        self._reset_channel()
        self.true_task = true_task
        self.assist_task: str | None = None
        self._target_m: NDArray[np.float64] | None = None
        self.engagements = self.wrong_takeovers = self.overrides = 0
        self.takeover_latency_s = math.nan

    def command(self, env: GloveboxEnv, *, time_s: float, **_: object) -> AssistCommand | None:
        """The command for the next env step."""
        asked = 0.5 * (self.action[0] + 1.0)
        claims = asked >= CLAIM_WEIGHT
        if claims and self.assist_task is None:
            self.engagements += 1
            if self.task != self.true_task:
                self.wrong_takeovers += 1
            elif math.isnan(self.takeover_latency_s):
                self.takeover_latency_s = time_s
        self.assist_task = self.task if claims else None
        self.weight = weight = _slew(self.weight, asked, rise=self._rise, fall=self._fall)
        self._release.watch(env, weight)
        if weight <= 0.0:
            self._target_m = None
            return None
        tcp = np.asarray(env.physics.tcp_position_view, dtype=float)
        if self._target_m is None:
            self._target_m = np.asarray(env.teleop.controller.commanded_position_world_m, dtype=float)
        target = self._target_m + self.action[1:4] * self.limits.max_speed_m_s * self.dt_s
        lead = target - tcp
        distance = float(np.linalg.norm(lead))
        if distance > self.limits.max_lead_m:
            target = tcp + lead * (self.limits.max_lead_m / distance)
        self._target_m = np.asarray(env.workspace.clamp(target), dtype=float)
        return AssistCommand(
            blend_weight=weight,
            target_position_world_m=self._target_m,
            gripper_closure=0.5 * (float(self.action[4]) + 1.0),
        )


class _RuleChannel(_LearnedChannel):
    """What the residual and arbitration modes share: the rule assist, its counters and the gate."""

    #: Index of the gate's entry in the action.
    gate_index = 0

    def __init__(self, *, rule: RuleAssist, limits: AssistActionLimits, dt_s: float, action_size: int) -> None:
        super().__init__(limits=limits, dt_s=dt_s, action_size=action_size)
        self.rule = rule
        self.reset(true_task=None)

    def reset(self, *, true_task: str | None) -> None:
        self._reset_channel()
        self.rule.reset(true_task=true_task)
        #: The gate as it stands: it follows the policy's set point at the ramp rates.
        self.gate = 1.0
        self.rule_weight = 0.0

    @property
    def correction(self) -> NDArray[np.float64]:
        """The held action after the dead band: what actually corrects the rule."""
        return deadband(self.action, self.limits.residual_deadband)

    # The study's counters are the rule assist's.
    @property
    def engagements(self) -> int:
        return self.rule.engagements

    @property
    def wrong_takeovers(self) -> int:
        return self.rule.wrong_takeovers

    @property
    def overrides(self) -> int:
        return self.rule.overrides

    @property
    def takeover_latency_s(self) -> float:
        return self.rule.takeover_latency_s

    @property
    def assist_task(self) -> str | None:
        return self.rule.assist_task if self.gate >= CLAIM_WEIGHT else None

    def _gated(self, env: GloveboxEnv, base: AssistCommand | None) -> AssistCommand | None:
        """The rule's command with its weight times the gate (which follows the policy's set point)."""
        self.rule_weight = 0.0 if base is None else base.blend_weight
        set_point = min(1.0, max(0.0, 2.0 + 2.0 * float(self.correction[self.gate_index])))
        self.gate = _slew(self.gate, set_point, rise=self._rise, fall=self._fall)
        # A share of the arbiter's weight: its override and its release lead.
        self.weight = weight = self.rule_weight * self.gate
        self._release.watch(env, weight)
        if base is None or weight <= 0.0:
            return None
        if weight == base.blend_weight:
            return base  # ungated: the rule's own command, bit for bit
        return AssistCommand(
            blend_weight=weight,
            target_position_world_m=base.target_position_world_m,
            target_quat_world=base.target_quat_world,
            gripper_closure=base.gripper_closure,
        )


class ResidualAssist(_RuleChannel):
    """The ``residual`` mode (module docstring) on top of a :class:`RuleAssist`."""

    mode = "residual"
    gate_index = 3

    def __init__(self, *, rule: RuleAssist, limits: AssistActionLimits, dt_s: float) -> None:
        super().__init__(rule=rule, limits=limits, dt_s=dt_s, action_size=action_size("residual", 0))

    def reset(self, *, true_task: str | None) -> None:
        super().reset(true_task=true_task)
        self.offset_m = np.zeros(3)

    def command(
        self,
        env: GloveboxEnv,
        *,
        probabilities: NDArray[np.floating],
        operator_action: NDArray[np.floating],
        contact_force_n: float,
        time_s: float,
    ) -> AssistCommand | None:
        """The rule assist's command for the next env step, corrected by the policy's action."""
        wanted = self.correction[:3] * self.limits.max_offset_m
        step = self.limits.max_offset_rate_m_s * self.dt_s
        self.offset_m = self.offset_m + np.clip(wanted - self.offset_m, -step, step)
        base = self.rule.command(
            env,
            probabilities=probabilities,
            operator_action=operator_action,
            contact_force_n=contact_force_n,
            time_s=time_s,
            target_offset_m=self.offset_m if np.any(self.offset_m) else None,
        )
        return self._gated(env, base)


class ArbitrationAssist(_RuleChannel):
    """The ``arbitration`` mode (module docstring): the policy's task preferences and gate on a :class:`RuleAssist`."""

    mode = "arbitration"
    gate_index = 0

    def __init__(self, *, rule: RuleAssist, limits: AssistActionLimits, dt_s: float) -> None:
        super().__init__(
            rule=rule, limits=limits, dt_s=dt_s, action_size=action_size("arbitration", len(rule.task_names))
        )

    def arbitrated(self, probabilities: NDArray[np.floating]) -> NDArray[np.float64]:
        """The probabilities the arbiter reads: the recogniser's, tilted by the held preferences, (K,)."""
        preferences = self.correction[1:] * PREFERENCE_SCALE
        values = np.asarray(probabilities, dtype=float)
        if not np.any(preferences):
            return values  # the zero preference: the recogniser's own, bit for bit
        logits = np.log(np.maximum(values, 1e-9)) + preferences
        weights = np.exp(logits - logits.max())
        return np.asarray(weights / weights.sum())

    def command(
        self,
        env: GloveboxEnv,
        *,
        probabilities: NDArray[np.floating],
        operator_action: NDArray[np.floating],
        contact_force_n: float,
        time_s: float,
    ) -> AssistCommand | None:
        """The rule assist's command for the next env step, on the policy's arbitration."""
        base = self.rule.command(
            env,
            probabilities=self.arbitrated(probabilities),
            operator_action=operator_action,
            contact_force_n=contact_force_n,
            time_s=time_s,
        )
        return self._gated(env, base)
