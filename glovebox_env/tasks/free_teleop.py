"""Free teleoperation: no goal; the arm starts near home and contacts are penalised."""

from __future__ import annotations

import numpy as np

from glovebox_env.sim.contacts import ContactReport
from glovebox_env.sim.physics import GloveboxPhysics
from glovebox_env.tasks.base import Task, TaskStep
from glovebox_env.tasks.scene import start_arm_near_home


class FreeTeleopTask(Task):
    """Drive the arm freely.

    Start: the ``home`` keyframe with each arm joint perturbed by a normal draw of standard
    deviation ``joint_noise_rad``. Reward: ``reward_unsafe_contact`` = -1 for every step with
    an arm/gripper/payload contact on a wall, the panel, a glove port or the posting port.
    Never terminates (the time limit comes from registration).
    """

    name = "free"

    def __init__(self, *, joint_noise_rad: float = 0.02) -> None:
        if not joint_noise_rad >= 0.0:
            raise ValueError(f"joint_noise_rad must be >= 0, got {joint_noise_rad}")
        self.joint_noise_rad = joint_noise_rad

    def initialize_episode(self, physics: GloveboxPhysics, rng: np.random.Generator) -> None:
        physics.reset_to_home()
        start_arm_near_home(physics, rng, joint_noise_rad=self.joint_noise_rad)

    def evaluate(self, physics: GloveboxPhysics, contacts: ContactReport, held: str | None) -> TaskStep:
        return TaskStep(
            reward_terms={"reward_unsafe_contact": -1.0 if contacts.count else 0.0},
            terminated=False,
            info={"success": False, "phase": "free"},
        )
