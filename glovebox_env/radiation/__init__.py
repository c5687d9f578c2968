"""Radiation: the field and the probe's counting, and the scoring of surveys.

May import :mod:`glovebox_env.sim`.
"""
