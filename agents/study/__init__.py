"""The operator-effort study: conditions x tasks x personas x seeds, threshold tuning, and plots.

May import :mod:`agents.learned` and below.
"""
