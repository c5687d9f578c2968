"""Unassisted success of the simulated operators: every named persona on every task.

Each (task, persona, seed) episode runs the task's nominal plan through the master with a
:class:`~glovebox_env.operators.HumanOperator`; the table gives success rate, mean and range of
durations, mean clutch count, and episodes with unsafe contacts. ``--variability`` sets the
operators' level (docs/operators.md; each episode is the person's first trial of the task).

Usage: python benchmarks/operator_success.py [--seeds 5] [--workers 2] [--fidelity reference|fast]
       [--variability low|realistic|high|X]
"""

from __future__ import annotations

import argparse
import statistics
from multiprocessing import get_context

import gymnasium as gym

import glovebox_env  # noqa: F401  (registers Glovebox-v0)
from glovebox_env.episode import Episode, EpisodeHook
from glovebox_env.fidelity import FIDELITIES, fidelity_named
from glovebox_env.operators import NAMED_PERSONAS, HumanOperator
from glovebox_env.tasks.registry import PAPER_TASKS

TASKS = PAPER_TASKS


class UnsafeContacts(EpisodeHook):
    """Whether any step had an unsafe glovebox contact."""

    def __init__(self) -> None:
        self.seen = False

    def after_step(self, episode: Episode) -> None:
        self.seen |= bool(episode.info["unsafe_contact_count"])


def episode(job: tuple[str, str, int, str, str]) -> tuple[str, str, bool, float, int, bool]:
    task, persona, seed, fidelity, variability = job
    env = gym.make("Glovebox-v0", task=task, **fidelity_named(fidelity).env_kwargs())
    observation, info = env.reset(seed=seed)
    core = env.unwrapped
    operator = HumanOperator.first_trial(core, persona=NAMED_PERSONAS[persona], seed=seed, variability=variability)
    contacts = UnsafeContacts()
    info = Episode(env, observation=observation, info=info, driver=operator.act, hooks=[contacts]).run().info
    env.close()
    unsafe = contacts.seen
    return task, persona, bool(info["success"]), float(info["time_s"]), int(info["clutch_count"]), unsafe


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=5, help="episodes per task and persona (default 5)")
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    parser.add_argument("--fidelity", choices=list(FIDELITIES), default="reference", help="simulation fidelity")
    parser.add_argument("--variability", default="low", help="the operators' variability level (default low)")
    args = parser.parse_args()
    jobs = [
        (task, persona, seed, args.fidelity, args.variability)
        for task in TASKS
        for persona in sorted(NAMED_PERSONAS)
        for seed in range(args.seeds)
    ]
    with get_context("spawn").Pool(args.workers) as pool:
        results = pool.map(episode, jobs)
    print("| task | persona | success | duration s (mean, min-max) | clutches (mean) | episodes with unsafe contact |")
    print("|---|---|---|---|---|---|")
    for task in TASKS:
        for persona in sorted(NAMED_PERSONAS):
            rows = [r for r in results if r[0] == task and r[1] == persona]
            durations = [r[3] for r in rows]
            print(
                f"| {task} | {persona} | {sum(r[2] for r in rows)}/{len(rows)} | "
                f"{statistics.mean(durations):.1f} ({min(durations):.1f}-{max(durations):.1f}) | "
                f"{statistics.mean(r[4] for r in rows):.1f} | {sum(r[5] for r in rows)} |"
            )
    total = sum(r[2] for r in results)
    print(f"\noverall: {total}/{len(results)} successful")


if __name__ == "__main__":
    main()
