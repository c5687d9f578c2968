"""Operator intention detection from the arm's 24 joint signals (position, velocity, effort).

Depends on numpy and torch only; never imports ``agents``.
"""
