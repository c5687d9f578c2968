"""Autocompletion: plan the rest of the recognised task and drive it on the assist channel.

The Pinocchio arm model, differential IK, trajectories, scene state, completion plans, the
completer, the arbiter, the rule-based assist, handover, and the shipped model.

May import :mod:`glovebox_env` and :mod:`intent`.
"""
