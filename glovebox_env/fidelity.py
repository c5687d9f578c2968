"""Named simulation fidelities: the clocks and physics options a run simulates with.

``reference`` is Glovebox-v0's default: 0.5 ms physics (four MuJoCo steps per 2 ms haptic
tick), every body simulated every step. ``fast`` is for generating data and training where
throughput counts: 2 ms physics (one step per haptic tick; the haptic and control rates are
unchanged, so the operator, the master and the recorded 100 Hz signals run on the same
clocks), and free bodies at rest (the canister on its tray, the probe in its holder) sleep
until something touches them, which skips their collision tests and dofs. MuJoCo never puts
the actuated arm to sleep. ``fast`` generates data at 2.5-4.3x the simulated seconds per wall
second of ``reference`` and keeps success, durations, clutching, contacts and the intent
model's scores (validated against ``reference`` on every task and persona:
docs/benchmarks.md, "Fidelities").

Layers that take a fidelity by name (``glovebox generate --fidelity``, ``GloveboxAssist-v0``,
``glovebox train-assist``) pass :meth:`Fidelity.env_kwargs` to Glovebox-v0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from glovebox_env.clocks import Clocks
from glovebox_env.errors import ConfigurationError


@dataclass(frozen=True)
class Fidelity:
    """A named simulation setting.

    Attributes:
        clocks: physics, haptic and control clocks.
        sleep_resting_bodies: let free bodies at rest sleep (MuJoCo's sleeping islands).
    """

    clocks: Clocks
    sleep_resting_bodies: bool

    def env_kwargs(self) -> dict[str, Any]:
        """Glovebox-v0 keyword arguments of this fidelity."""
        return {"clocks": self.clocks, "sleep_resting_bodies": self.sleep_resting_bodies}


FIDELITIES: dict[str, Fidelity] = {
    "reference": Fidelity(clocks=Clocks(), sleep_resting_bodies=False),
    "fast": Fidelity(clocks=Clocks(physics_timestep_s=0.002), sleep_resting_bodies=True),
}


def fidelity_named(name: str) -> Fidelity:
    """The fidelity called ``name`` (a key of :data:`FIDELITIES`)."""
    if name not in FIDELITIES:
        raise ConfigurationError(f"unknown fidelity {name!r}; fidelities: {list(FIDELITIES)}")
    return FIDELITIES[name]
