"""Learned assists: ``GloveboxAssist-v0``, its SB3 training, saved policies and learning curves.

Importing this package (or anything under :mod:`agents`) registers ``GloveboxAssist-v0``; the
env's module loads only on ``gym.make``. May import :mod:`agents.episode` and below.
"""

from gymnasium.envs.registration import register, registry

import glovebox_env  # noqa: F401  (registers Glovebox-v0, which GloveboxAssist-v0 wraps)

if "GloveboxAssist-v0" not in registry:
    # The env truncates at its own limit_s.
    register(id="GloveboxAssist-v0", entry_point="agents.learned.assist_env:GloveboxAssistEnv")
