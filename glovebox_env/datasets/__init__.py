"""Datasets: generation of recorded trials and the manifest schema.

May import all of :mod:`glovebox_env`.
"""
