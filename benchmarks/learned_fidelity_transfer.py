"""Transfer of a learned assist from the ``fast`` fidelity it trained at to the study's ``reference``.

Runs the ``learned`` condition of the effort study (the held-out personas, ``--seeds`` seeds,
the policy's own tasks and operators' level) twice on the same episodes: once at ``fast`` (the
training physics) and once at ``reference`` (the study's); and the rule-based ``intent``
condition likewise, to tell what the fidelity moves by itself. Per condition, task and metric it
prints the mean and 95 % t-interval at each fidelity, whether the reference mean lies inside the
fast interval, and whether the two intervals overlap.

Usage: python benchmarks/learned_fidelity_transfer.py --assist DIR [--seeds 5] [--workers 2]
"""

from __future__ import annotations

import argparse
import time
from multiprocessing import get_context
from pathlib import Path

from tqdm import tqdm

from agents.autocomplete.arbiter import load_arbiter_params
from agents.autocomplete.kinematics import ArmKinematics
from agents.autocomplete.shipped import SHIPPED_ARBITER_PATH, SHIPPED_MODEL_PATH
from agents.episode.effort_episode import EPISODE_LIMIT_S, EpisodeMetrics, run_episode
from agents.episode.hooks import RecognizerSource
from agents.learned.policy import LearnedAssistPolicy, run_learned_episode
from glovebox_env.operators import HELD_OUT_PERSONAS, NAMED_PERSONAS
from glovebox_env.sim.physics import GloveboxPhysics
from intent.metrics import mean_interval
from intent.model import IntentModel
from intent.online import OnlineRecognizer

FIDELITIES = ("fast", "reference")
CONDITIONS = ("learned", "intent")
METRICS = (
    ("master_path_m", "path m", ".3f"),
    ("clutch_count", "clutches", ".1f"),
    ("completion_time_s", "time s", ".1f"),
)
_WORKER: dict[str, object] = {}


def _init(assist: str) -> None:
    import torch

    torch.set_num_threads(1)
    _WORKER["policy"] = LearnedAssistPolicy.load(assist)
    _WORKER["kinematics"] = ArmKinematics(GloveboxPhysics())
    _WORKER["intent"] = RecognizerSource(OnlineRecognizer(IntentModel.load(SHIPPED_MODEL_PATH)))


def _episode(job: tuple[str, str, str, int, str]) -> tuple[str, EpisodeMetrics]:
    condition, task, persona, seed, fidelity = job
    policy = _WORKER["policy"]
    assert isinstance(policy, LearnedAssistPolicy)
    if condition == "learned":
        metrics = run_learned_episode(
            policy=policy, task=task, persona=persona, seed=seed, limit_s=EPISODE_LIMIT_S, fidelity=fidelity
        )
    else:
        metrics = run_episode(
            task=task,
            persona=NAMED_PERSONAS[persona],
            condition="intent",
            seed=seed,
            kinematics=_WORKER["kinematics"],  # type: ignore[arg-type]
            intent=_WORKER["intent"],  # type: ignore[arg-type]
            arbiter_params=load_arbiter_params(SHIPPED_ARBITER_PATH),
            variability=policy.variability,
            fidelity=fidelity,
        )
    return fidelity, metrics


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--assist", required=True, help="a train-assist folder")
    parser.add_argument("--seeds", type=int, default=5, help="episodes per task and persona (default 5)")
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    args = parser.parse_args()
    policy = LearnedAssistPolicy.load(Path(args.assist))
    jobs = [
        (condition, task, persona, seed, fidelity)
        for condition in CONDITIONS
        for task in policy.tasks
        for persona in HELD_OUT_PERSONAS
        for seed in range(args.seeds)
        for fidelity in FIDELITIES
    ]
    start = time.perf_counter()
    with get_context("spawn").Pool(args.workers, _init, (args.assist,)) as pool:
        results = list(tqdm(pool.imap(_episode, jobs), total=len(jobs), desc="fidelity transfer", unit="episode"))
    trained_at = policy.env_kwargs.get("fidelity", "reference")
    print(
        f"{len(jobs)} episodes in {(time.perf_counter() - start) / 60:.1f} min; policy trained at {trained_at}, "
        f"operators at {policy.variability}\n"
    )
    print("| condition | task | metric | fast: mean [95 % CI] | reference: mean [95 % CI] | in fast's CI | overlap |")
    print("|---|---|---|---|---|---|---|")
    inside_count = dict.fromkeys(CONDITIONS, 0)
    for condition in CONDITIONS:
        for task in policy.tasks:
            for name, heading, spec in METRICS:
                fast, reference = (
                    mean_interval(
                        [
                            float(getattr(m, name))
                            for f, m in results
                            if f == fidelity and m.task == task and m.condition == condition
                        ]
                    )
                    for fidelity in FIDELITIES
                )
                inside = fast.low <= reference.mean <= fast.high
                overlap = fast.low <= reference.high and reference.low <= fast.high
                inside_count[condition] += inside
                print(
                    f"| {condition} | {task} | {heading} | {fast.mean:{spec}} [{fast.low:{spec}}, {fast.high:{spec}}] "
                    f"| {reference.mean:{spec}} [{reference.low:{spec}}, {reference.high:{spec}}] "
                    f"| {'yes' if inside else 'no'} | {'yes' if overlap else 'no'} |"
                )
    total = len(policy.tasks) * len(METRICS)
    for condition in CONDITIONS:
        successes = {f: sum(m.success for g, m in results if g == f and m.condition == condition) for f in FIDELITIES}
        print(
            f"\n{condition}: success fast {successes['fast']}, reference {successes['reference']} of "
            f"{len(jobs) // (2 * len(CONDITIONS))}; reference means inside the fast interval: "
            f"{inside_count[condition]}/{total}"
        )


if __name__ == "__main__":
    main()
