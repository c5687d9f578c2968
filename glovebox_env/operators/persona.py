"""Operator personas: the parameters that make one simulated person differ from another.

Figures are within the ranges reported for human reaching and teleoperation: simple reaction
times of 0.15-0.35 s, Fitts' law movement times MT = a + b log2(2D/W + 1) with a ~ 0.1-0.3 s and
b ~ 0.1-0.25 s/bit, signal-dependent motor noise of a few percent of the speed, physiological
tremor of 8-12 Hz at well under a millimetre at the hand.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from glovebox_env.errors import ConfigurationError


@dataclass(frozen=True)
class Persona:
    """How one simulated operator moves, clutches and reacts.

    Attributes:
        name: label recorded with the data.
        reaction_delay_s: pause before a new movement starts [s].
        fitts_a_s: Fitts intercept [s].
        fitts_b_s: Fitts slope [s/bit].
        peak_speed_m_s: fastest TCP speed the person asks for [m/s].
        noise_fraction: signal-dependent velocity noise, as a fraction of the speed [-].
        tremor_amplitude_m: hand tremor amplitude [m].
        tremor_frequency_hz: tremor frequency [Hz].
        clutch_threshold: handle offset (fraction of the workspace half-extent or of the
            rotation range) at which the person re-indexes.
        recentre_fraction: the person lets go of the clutch once back within this fraction.
        hesitation_probability: chance of a pause before a movement [-].
        hesitation_s: length of such a pause [s].
        mistake_probability: chance that a movement aims off and needs a correction [-].
        mistake_m: how far off such a movement aims [m].
        yield_force_n: feedback force [N] beyond which the person stops pushing into it.
    """

    name: str
    reaction_delay_s: float = 0.25
    fitts_a_s: float = 0.2
    fitts_b_s: float = 0.18
    peak_speed_m_s: float = 0.22
    noise_fraction: float = 0.04
    tremor_amplitude_m: float = 0.0005
    tremor_frequency_hz: float = 9.0
    clutch_threshold: float = 0.8
    recentre_fraction: float = 0.15
    hesitation_probability: float = 0.1
    hesitation_s: float = 0.5
    mistake_probability: float = 0.05
    mistake_m: float = 0.03
    yield_force_n: float = 6.0

    def __post_init__(self) -> None:
        for field in fields(self):
            if field.name == "name":
                continue
            value = getattr(self, field.name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ConfigurationError(f"Persona {self.name!r}: {field.name} must be >= 0, got {value!r}")
        if not 0.3 <= self.clutch_threshold <= 0.95:
            raise ConfigurationError(f"Persona {self.name!r}: clutch_threshold must lie in [0.3, 0.95]")
        if not self.recentre_fraction < self.clutch_threshold:
            raise ConfigurationError(f"Persona {self.name!r}: recentre_fraction must be below clutch_threshold")
        if self.peak_speed_m_s <= 0.0:
            raise ConfigurationError(f"Persona {self.name!r}: peak_speed_m_s must be positive")


#: The named personas. Training personas may be seen by intent models; held-out ones are kept
#: for testing on operators a model never saw.
NAMED_PERSONAS: dict[str, Persona] = {
    persona.name: persona
    for persona in (
        Persona(name="steady"),
        Persona(
            name="brisk",
            reaction_delay_s=0.18,
            fitts_a_s=0.12,
            fitts_b_s=0.12,
            peak_speed_m_s=0.32,
            noise_fraction=0.05,
            hesitation_probability=0.03,
        ),
        Persona(
            name="cautious",
            reaction_delay_s=0.33,
            fitts_a_s=0.3,
            fitts_b_s=0.24,
            peak_speed_m_s=0.15,
            noise_fraction=0.03,
            hesitation_probability=0.2,
            yield_force_n=4.0,
        ),
        Persona(name="clutch_happy", clutch_threshold=0.45, recentre_fraction=0.1, peak_speed_m_s=0.2),
        Persona(
            name="stretcher", clutch_threshold=0.92, recentre_fraction=0.3, peak_speed_m_s=0.26, reaction_delay_s=0.2
        ),
        Persona(
            name="shaky",
            tremor_amplitude_m=0.0015,
            tremor_frequency_hz=11.0,
            noise_fraction=0.08,
            mistake_probability=0.15,
            peak_speed_m_s=0.2,
        ),
    )
}
TRAINING_PERSONAS: tuple[str, ...] = ("steady", "brisk", "cautious", "clutch_happy")
HELD_OUT_PERSONAS: tuple[str, ...] = ("stretcher", "shaky")


def sample_persona(rng: np.random.Generator, *, name: str = "sampled") -> Persona:
    """A new persona drawn from the ranges the named ones span."""
    return Persona(
        name=name,
        reaction_delay_s=float(rng.uniform(0.15, 0.35)),
        fitts_a_s=float(rng.uniform(0.1, 0.3)),
        fitts_b_s=float(rng.uniform(0.1, 0.25)),
        peak_speed_m_s=float(rng.uniform(0.14, 0.32)),
        noise_fraction=float(rng.uniform(0.02, 0.08)),
        tremor_amplitude_m=float(rng.uniform(0.0002, 0.0015)),
        tremor_frequency_hz=float(rng.uniform(8.0, 12.0)),
        clutch_threshold=float(rng.uniform(0.45, 0.92)),
        recentre_fraction=float(rng.uniform(0.1, 0.3)),
        hesitation_probability=float(rng.uniform(0.0, 0.2)),
        hesitation_s=float(rng.uniform(0.2, 0.8)),
        mistake_probability=float(rng.uniform(0.0, 0.15)),
        mistake_m=float(rng.uniform(0.01, 0.04)),
        yield_force_n=float(rng.uniform(4.0, 8.0)),
    )
