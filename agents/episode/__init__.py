"""The assisted episode: a simulated operator beside an assist, its effort meter and metrics.

Sits below :mod:`agents.study` and :mod:`agents.learned`; may import :mod:`agents.autocomplete`.
"""
