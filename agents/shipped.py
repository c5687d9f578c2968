"""The intent model and arbiter parameters shipped with the package (used by default).

Reproduce them (docs/assist.md): ``glovebox generate --preset operators --out data/operators
--workers 2``; ``glovebox intent train --data data/operators --exclude-groups stretcher,shaky
--out agents/data/intent_model.pt --seed 0``; ``glovebox tune-arbiter --model
agents/data/intent_model.pt --out agents/data/arbiter.json``.
"""

from __future__ import annotations

from pathlib import Path

DATA_DIR = Path(__file__).resolve().parent / "data"
#: The intent CNN trained on the training personas (stretcher and shaky held out).
SHIPPED_MODEL_PATH = DATA_DIR / "intent_model.pt"
#: Arbiter thresholds chosen for that model on sampled validation operators.
SHIPPED_ARBITER_PATH = DATA_DIR / "arbiter.json"
