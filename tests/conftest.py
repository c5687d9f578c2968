"""Shared fixtures for the glovebox tests (helper functions are in helpers.py).

Markers (registered in pyproject.toml): ``slow`` tests run only with ``-m slow``; ``integration``
tests run the simulation for many steps, train networks or policies, export them (torch.export,
ONNX) or spawn processes. The default run takes every test but the slow ones;
``-m "not integration"`` is the quick check (a slow test counts as integration too, so that
expression leaves it out as well).
"""

from __future__ import annotations

import gymnasium as gym
import pytest
import torch

import glovebox_env  # noqa: F401  (registers Glovebox-v0)

# The suite's networks are small: intra-op threads only contend on a shared machine (a 16-frame
# convolution took 25x as long on 2 busy cores with 2 threads as with 1).
torch.set_num_threads(1)


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Every slow test is an integration test too, before ``-m`` selects (``not integration`` skips it)."""
    for item in items:
        if item.get_closest_marker("slow") is not None and item.get_closest_marker("integration") is None:
            item.add_marker(pytest.mark.integration)


@pytest.fixture
def env():
    environment = gym.make("Glovebox-v0")
    yield environment
    environment.close()


@pytest.fixture(scope="session")
def small_data2(tmp_path_factory):
    """A small generated data 2 (one operator, tasks 1-6 in succession, 4 trials) and its recordings.

    At variability ``low``, the regular operator, so that every trial holds all six tasks (the
    tests split it by trial); the varied operators' success is measured in docs/operators.md.
    """
    from glovebox_env.datasets.generation import generate
    from intent.recordings import load_recordings

    folder = tmp_path_factory.mktemp("data2")
    generate(preset="data2", out=folder, trials=4, seed=11, workers=2, variability="low", progress=False)
    return folder, load_recordings(folder, successful_only=True)
