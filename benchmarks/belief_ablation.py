"""Ablations of the belief-space assist: without haptic guidance, and with the rule's thresholds.

Every (task, held-out persona, seed) episode runs unassisted and under each belief variant, the
operators at ``--variability`` (default realistic), with the shipped intent model and arbiter
thresholds; the table gives, per variant, the mean over tasks of the per-task % change against
unassisted of master path and clutches, successes, wrong takeovers and overrides per episode
and glovebox contacts (the effort study's measures, docs/assist.md).

* ``belief``: the study's condition (default ``BeliefParams``).
* ``belief, no guidance``: the same, the guidance spring on the master set to zero.
* ``belief, rule thresholds``: the shared motion starts on the rule's on-threshold, off-threshold
  and confirmation count instead of its own.

Usage: python benchmarks/belief_ablation.py [--seeds 5] [--workers 2] [--variability realistic]
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace
from multiprocessing import get_context

from tqdm import tqdm

from agents.autocomplete.arbiter import load_arbiter_params
from agents.autocomplete.belief_assist import BeliefParams
from agents.autocomplete.kinematics import ArmKinematics
from agents.autocomplete.shipped import SHIPPED_ARBITER_PATH, SHIPPED_MODEL_PATH
from agents.episode.effort_episode import EpisodeMetrics, run_episode
from agents.episode.hooks import RecognizerSource
from glovebox_env.haptics.force_rendering import FeedbackGains
from glovebox_env.operators import NAMED_PERSONAS
from glovebox_env.sim.physics import GloveboxPhysics
from glovebox_env.tasks.registry import PAPER_TASKS
from intent.model import IntentModel
from intent.online import OnlineRecognizer

PERSONAS = ("stretcher", "shaky")
VARIANTS = ("unassisted", "belief", "belief, no guidance", "belief, rule thresholds")
_WORKER: dict[str, object] = {}


def _init() -> None:
    import torch

    torch.set_num_threads(1)
    _WORKER["kinematics"] = ArmKinematics(GloveboxPhysics())
    _WORKER["intent"] = RecognizerSource(OnlineRecognizer(IntentModel.load(SHIPPED_MODEL_PATH)))


def episode(job: tuple[str, str, int, str, str]) -> tuple[str, EpisodeMetrics]:
    task, persona, seed, variant, variability = job
    rule = load_arbiter_params(SHIPPED_ARBITER_PATH)
    belief = BeliefParams()
    gains = None
    if variant == "belief, no guidance":
        gains = replace(FeedbackGains(), guidance_stiffness_n_per_m=0.0, guidance_max_force_n=0.0)
    elif variant == "belief, rule thresholds":
        belief = replace(belief, on_mass=rule.on_threshold, off_mass=rule.off_threshold, consecutive=rule.consecutive)
    metrics = run_episode(
        task=task,
        persona=NAMED_PERSONAS[persona],
        condition="unassisted" if variant == "unassisted" else "belief",
        seed=seed,
        kinematics=_WORKER["kinematics"],  # type: ignore[arg-type]
        intent=_WORKER["intent"],  # type: ignore[arg-type]
        arbiter_params=rule,
        variability=variability,
        belief_params=belief,
        feedback_gains=gains,
    )
    return variant, metrics


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=5, help="episodes per task, persona and variant (default 5)")
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    parser.add_argument("--variability", default="realistic", help="the operators' level (default realistic)")
    args = parser.parse_args()
    jobs = [
        (task, persona, seed, variant, args.variability)
        for task in PAPER_TASKS
        for persona in PERSONAS
        for seed in range(args.seeds)
        for variant in VARIANTS
    ]
    start = time.perf_counter()
    with get_context("spawn").Pool(args.workers, _init) as pool:
        results = list(tqdm(pool.imap(episode, jobs), total=len(jobs), desc="belief ablation", unit="episode"))
    by = {variant: [m for v, m in results if v == variant] for variant in VARIANTS}

    def task_mean(variant: str, task: str, name: str) -> float:
        return statistics.mean(float(getattr(m, name)) for m in by[variant] if m.task == task)

    print(f"{len(jobs)} episodes in {(time.perf_counter() - start) / 60:.1f} min, variability {args.variability}\n")
    print("| variant | master path | clutches | success | wrong takeovers | overrides per episode | contacts |")
    print("|---|---|---|---|---|---|---|")
    for variant in VARIANTS[1:]:
        changes = []
        for name in ("master_path_m", "clutch_count"):
            per_task = []
            for task in PAPER_TASKS:
                alone = task_mean("unassisted", task, name)
                if alone > 0.0:
                    per_task.append(100.0 * (task_mean(variant, task, name) - alone) / alone)
            changes.append(f"{statistics.mean(per_task):+.0f} %")
        rows = by[variant]
        print(
            f"| {variant} | {changes[0]} | {changes[1]} | {sum(m.success for m in rows)}/{len(rows)} "
            f"(unassisted {sum(m.success for m in by['unassisted'])}) | {sum(m.wrong_takeovers for m in rows)}/{len(rows)} | "
            f"{statistics.mean(m.overrides for m in rows):.2f} | {sum(m.contact_events for m in rows)} |"
        )


if __name__ == "__main__":
    main()
