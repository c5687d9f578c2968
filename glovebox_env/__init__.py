"""The glovebox world: MuJoCo physics, the Gen3 arm, the haptic master and ``Glovebox-v0``.

``import glovebox_env`` registers ``Glovebox-v0`` with Gymnasium (``GloveboxAssist-v0``, the
copilot's view for learning assist policies, is registered by :mod:`agents.learned`).
"""

from gymnasium.envs.registration import register, registry

from glovebox_env.clocks import Clocks
from glovebox_env.errors import ConfigurationError, GloveboxError, InvalidActionError
from glovebox_env.haptics.assist_channel import AssistCommand
from glovebox_env.haptics.force_rendering import FeedbackGains
from glovebox_env.haptics.master_handle import HandParams
from glovebox_env.haptics.master_params import IndexingMode, MasterParams
from glovebox_env.haptics.slave_controller import SlaveControllerParams

__version__ = "0.1.0"

#: Episode length of ``Glovebox-v0`` in env steps (120 s at 100 Hz: long enough for tasks 1-6
#: in sequence; single tasks end on success well before).
MAX_EPISODE_STEPS = 12000

if "Glovebox-v0" not in registry:
    register(id="Glovebox-v0", entry_point="glovebox_env.env:GloveboxEnv", max_episode_steps=MAX_EPISODE_STEPS)

__all__ = [
    "MAX_EPISODE_STEPS",
    "AssistCommand",
    "Clocks",
    "ConfigurationError",
    "FeedbackGains",
    "GloveboxError",
    "HandParams",
    "IndexingMode",
    "InvalidActionError",
    "MasterParams",
    "SlaveControllerParams",
    "__version__",
]
