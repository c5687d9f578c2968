"""The intent model and arbiter parameters shipped with the package (used by default).

Reproduce them (docs/assist.md; operators at variability ``realistic``, the default)::

    glovebox generate --preset operators --out data/operators --workers 2
    glovebox generate --preset sampled --trials 48 --out data/sampled --workers 2
    glovebox intent train --data data/operators --data data/sampled --exclude-groups stretcher,shaky \
        --min-prefix-s 0.5 --seed 0 --threads 2 --out agents/autocomplete/data/intent_model.pt
    glovebox tune-arbiter --model agents/autocomplete/data/intent_model.pt --out agents/autocomplete/data/arbiter.json
"""

from __future__ import annotations

from pathlib import Path

from agents.autocomplete.arbiter import ArbiterParams, load_arbiter_params

DATA_DIR = Path(__file__).resolve().parent / "data"
#: The intent CNN trained on the training personas and 48 sampled operators at variability
#: ``realistic`` (the held-out personas stretcher and shaky excluded), on timed prefixes from 0.5 s.
SHIPPED_MODEL_PATH = DATA_DIR / "intent_model.pt"
#: Arbiter thresholds chosen for that model on sampled validation operators at ``realistic``.
SHIPPED_ARBITER_PATH = DATA_DIR / "arbiter.json"


def arbiter_params(path: Path | None = None) -> ArbiterParams:
    """The arbiter's parameters from ``path`` (JSON of ``tune-arbiter``); None: the shipped ones, or the defaults without them."""
    if path is not None:
        return load_arbiter_params(path)
    return load_arbiter_params(SHIPPED_ARBITER_PATH) if SHIPPED_ARBITER_PATH.exists() else ArbiterParams()
