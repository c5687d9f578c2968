"""Render one camera frame of the start state to a PNG: ``python -m agents.cli.snapshot OUT``.

Run as its own process by ``glovebox demo``: without a usable OpenGL backend MuJoCo may end the
process it renders in, and the demo's results must not go down with it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np

import glovebox_env  # noqa: F401  (registers Glovebox-v0)


def save_snapshot(path: Path, *, seed: int = 0, camera: str = "front_camera") -> Path:
    """Reset ``Glovebox-v0`` with ``seed`` and write the ``camera`` frame to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    env = gym.make("Glovebox-v0", render_mode="rgb_array", camera=camera)
    env.reset(seed=seed)
    frame = env.render()
    env.close()
    if not isinstance(frame, np.ndarray):
        raise RuntimeError(f"the renderer returned {type(frame).__name__}, not a frame")
    path.parent.mkdir(parents=True, exist_ok=True)
    plt.imsave(path, frame)
    return path


def main() -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("out", type=Path, help="PNG to write")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--camera", default="front_camera", help="front_camera, top_camera or wrist_camera")
    args = parser.parse_args()
    print(save_snapshot(args.out, seed=args.seed, camera=args.camera))


if __name__ == "__main__":
    main()
