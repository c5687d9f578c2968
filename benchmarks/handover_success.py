"""Autonomous success of the completers from operator handover states.

Every named persona does each task for ``h`` seconds (h in --handover, default 1, 4, 8 and 12)
and hands over; the completer finishes alone (:func:`agents.autocomplete.handover.run_handover`). Prints
success per task, the failures and the peak glovebox contact force after the handover.

Usage: python benchmarks/handover_success.py [--seeds 2] [--workers 2] [--fidelity reference|fast]
"""

from __future__ import annotations

import argparse
from multiprocessing import get_context

from agents.autocomplete.handover import HandoverResult, run_handover
from glovebox_env.fidelity import FIDELITIES
from glovebox_env.operators import NAMED_PERSONAS
from glovebox_env.tasks.registry import TASK_PLANNERS


def trial(job: tuple[str, str, float, int, str]) -> tuple[str, str, float, int, HandoverResult]:
    task, persona, handover_s, seed, fidelity = job
    result = run_handover(
        task=task, persona=NAMED_PERSONAS[persona], handover_s=handover_s, seed=seed, fidelity=fidelity
    )
    return task, persona, handover_s, seed, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=2, help="episodes per task, persona and handover time")
    parser.add_argument("--handover", default="1,4,8,12", help="handover times [s], comma-separated")
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    parser.add_argument("--fidelity", choices=list(FIDELITIES), default="reference", help="simulation fidelity")
    args = parser.parse_args()
    times = [float(value) for value in args.handover.split(",")]
    jobs = [
        (task, persona, handover_s, 100 * index + seed, args.fidelity)
        for task in TASK_PLANNERS
        for persona in sorted(NAMED_PERSONAS)
        for index, handover_s in enumerate(times)
        for seed in range(args.seeds)
    ]
    with get_context("spawn").Pool(args.workers) as pool:
        results = pool.map(trial, jobs)
    print("| task | handed over | autonomous success | peak contact N after handover |")
    print("|---|---|---|---|")
    for task in TASK_PLANNERS:
        rows = [r[4] for r in results if r[0] == task and r[4].handed_over]
        ok = sum(r.success for r in rows)
        peak = max((r.peak_contact_force_n for r in rows), default=0.0)
        print(f"| {task} | {len(rows)} | {ok}/{len(rows)} ({100 * ok / max(1, len(rows)):.0f} %) | {peak:.1f} |")
    for task, persona, handover_s, seed, result in results:
        if result.handed_over and not result.success:
            print(f"failed: {task} {persona} handover {handover_s} s seed {seed}: {result.failure}")


if __name__ == "__main__":
    main()
