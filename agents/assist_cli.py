"""``glovebox evaluate`` (the operator-effort study) and ``glovebox tune-arbiter``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from agents.effort_episode import CONDITIONS
from glovebox_env.operators import HELD_OUT_PERSONAS

SEVEN_TASKS = ("post_in", "place_floor", "grasp_sensor", "radiation_survey", "return_sensor", "post_out", "grid_survey")


def _names(text: str) -> tuple[str, ...]:
    return tuple(name.strip() for name in text.split(",") if name.strip())


def _evaluate(args: argparse.Namespace) -> int:
    from agents.arbiter import ArbiterParams
    from agents.effort_study import StudyPlan, goal_check, markdown_table, run_study, write_results
    from agents.shipped import SHIPPED_ARBITER_PATH, SHIPPED_MODEL_PATH
    from agents.study_plots import plot_effort
    from agents.threshold_tuning import load_arbiter_params

    arbiter_path = Path(args.arbiter) if args.arbiter else SHIPPED_ARBITER_PATH
    arbiter = load_arbiter_params(arbiter_path) if arbiter_path.exists() or args.arbiter else ArbiterParams()
    plan = StudyPlan(
        tasks=_names(args.tasks),
        personas=_names(args.personas),
        conditions=_names(args.conditions),
        seeds=tuple(range(args.seed, args.seed + args.seeds)),
        model_path=Path(args.model) if args.model else SHIPPED_MODEL_PATH,
        arbiter=arbiter,
    )
    results = run_study(plan, workers=args.workers, progress=not args.quiet)
    out = Path(args.out)
    paths = write_results(results, out)
    plot = plot_effort(results, out / "effort.png")
    print(markdown_table(results))
    if "intent" in plan.conditions and "unassisted" in plan.conditions:
        goal = goal_check(results)
        (out / "goal.json").write_text(json.dumps(goal, indent=2) + "\n")
        print(
            f"\nintent + autocompletion vs unassisted, mean over tasks: master path {goal['master_path_m_change_pct']:+.0f} %, "
            f"clutches {goal['clutch_count_change_pct']:+.0f} %; success {goal['success_rate']:.2f} "
            f"(unassisted {goal['unassisted_success_rate']:.2f}); wrong takeovers {goal['wrong_takeover_rate']:.3f} "
            f"per episode; contacts {goal['contact_events']:.2f} (unassisted {goal['unassisted_contact_events']:.2f})"
        )
    print(f"\nwrote {paths['summary_md']}, {paths['summary_csv']}, {paths['episodes']}, {plot}")
    return 0


def _tune(args: argparse.Namespace) -> int:
    from agents.threshold_tuning import save_arbiter_params, sweep_table, tune_thresholds, validation_personas
    from intent.model import IntentModel

    model = IntentModel.load(args.model)
    personas = validation_personas(args.personas)
    params, rows, best = tune_thresholds(
        model=model,
        tasks=tuple(model.label_map.names),
        personas=personas,
        seeds=tuple(range(args.seeds)),
        max_wrong_rate=args.max_wrong_rate,
        progress=not args.quiet,
    )
    provenance = {
        "model": str(args.model),
        "validation_personas": [persona.name for persona in personas],
        "seeds": args.seeds,
        "max_wrong_rate": args.max_wrong_rate,
        "chosen": {
            "wrong_rate": best.wrong_rate,
            "engaged_rate": best.engaged_rate,
            "mean_latency_s": best.mean_latency_s,
        },
    }
    save_arbiter_params(Path(args.out), params, provenance=provenance)
    print(sweep_table(rows, best))
    print(f"\nchosen: {params}\nwrote {args.out}")
    return 0


def add_assist_commands(commands: argparse._SubParsersAction) -> None:
    """Add ``evaluate`` and ``tune-arbiter`` to the ``glovebox`` parser."""
    evaluate = commands.add_parser(
        "evaluate",
        help="the operator-effort study: unassisted vs intent + autocompletion vs oracle",
        description="Run simulated operators on each task under each condition (unassisted teleoperation; "
        "the online intent recogniser driving the arbiter and the autocompleter; the true task given to the "
        "arbiter: the upper bound) and write OUT/summary.md, OUT/summary.csv (means, 95 %% CIs, %% change "
        "against unassisted), OUT/episodes.csv, OUT/effort.png and OUT/goal.json.",
    )
    evaluate.add_argument("--model", help="intent model (.pt) for the intent condition; default: the shipped one")
    evaluate.add_argument("--arbiter", help="arbiter parameters (JSON from tune-arbiter); default: the shipped ones")
    evaluate.add_argument("--tasks", default=",".join(SEVEN_TASKS), help="comma-separated tasks (default: all seven)")
    evaluate.add_argument(
        "--personas", default=",".join(HELD_OUT_PERSONAS), help="comma-separated personas (default: the held-out ones)"
    )
    evaluate.add_argument("--conditions", default=",".join(CONDITIONS), help=f"subset of {','.join(CONDITIONS)}")
    evaluate.add_argument("--seeds", type=int, default=3, help="episodes per task, persona and condition (default 3)")
    evaluate.add_argument("--seed", type=int, default=0, help="first seed (default 0)")
    evaluate.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    evaluate.add_argument("--out", default="effort_study", help="output folder (default: effort_study)")
    evaluate.add_argument("--quiet", action="store_true", help="no progress bar")
    evaluate.set_defaults(handler=_evaluate)

    tune = commands.add_parser(
        "tune-arbiter",
        help="choose the arbiter's engage thresholds on validation operators",
        description="Sampled validation operators (neither training nor held-out personas) do every task "
        "unassisted while the recogniser runs; the engage rule is replayed for each candidate setting and the "
        "fastest within the wrong-engagement budget is written to OUT (JSON).",
    )
    tune.add_argument("--model", required=True, help="intent model (.pt)")
    tune.add_argument("--out", required=True, help="JSON file to write")
    tune.add_argument("--personas", type=int, default=4, help="validation operators (default 4)")
    tune.add_argument("--seeds", type=int, default=1, help="episodes per task and operator (default 1)")
    tune.add_argument("--max-wrong-rate", type=float, default=0.01, help="wrong-engagement budget (default 0.01)")
    tune.add_argument("--quiet", action="store_true", help="no progress bar")
    tune.set_defaults(handler=_tune)
