"""Assistance: the Pinocchio assist policy, arbitration, learned assists and the effort study.

Top of the package's dependency graph (``agents -> intent``, ``agents -> glovebox_env``), so
the ``glovebox`` command line lives here too (:mod:`agents.cli`). Importing ``agents``
registers ``GloveboxAssist-v0`` (:mod:`agents.learned`).
"""

from agents import learned as _learned  # noqa: F401  (registers GloveboxAssist-v0)
