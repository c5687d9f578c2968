"""Write a short GIF of an assisted episode (run as ``python -m agents.cli.video OUT``).

A child process of ``glovebox demo``: OpenGL may be missing, and a failed context must not take
the demo down with it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from PIL import Image

from agents.autocomplete.arbiter import load_arbiter_params
from agents.autocomplete.shipped import SHIPPED_ARBITER_PATH, SHIPPED_MODEL_PATH
from agents.episode.effort_episode import run_episode
from agents.episode.hooks import RecognizerSource
from glovebox_env.operators import NAMED_PERSONAS
from intent.model import IntentModel
from intent.online import OnlineRecognizer


def main() -> None:
    """Run the intent condition with the shipped model and write its frames as a GIF."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("out", help="GIF to write")
    parser.add_argument("--task", default="place_floor")
    parser.add_argument("--persona", default="stretcher")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    frames: list = []
    source = RecognizerSource(OnlineRecognizer(IntentModel.load(SHIPPED_MODEL_PATH)))
    run_episode(
        task=args.task,
        persona=NAMED_PERSONAS[args.persona],
        condition="intent",
        seed=args.seed,
        intent=source,
        arbiter_params=load_arbiter_params(SHIPPED_ARBITER_PATH),
        frames_out=frames,
        frame_every=10,
    )
    images = [Image.fromarray(frame) for frame in frames]
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    # 10 frames per simulated second, played at that rate: real time.
    images[0].save(path, save_all=True, append_images=images[1:], duration=100, loop=0)


if __name__ == "__main__":
    main()
