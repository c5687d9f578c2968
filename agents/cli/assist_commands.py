"""The assist's commands: ``evaluate``, ``tune-arbiter`` and ``train-assist``.

``glovebox evaluate`` runs the operator-effort study, ``glovebox tune-arbiter`` chooses the
arbiter's thresholds, ``glovebox train-assist`` trains a learned assist.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from agents.episode.effort_episode import CONDITIONS, STUDY_CONDITIONS
from agents.learned.action import ASSIST_MODES
from glovebox_env.fidelity import FIDELITIES
from glovebox_env.operators import HELD_OUT_PERSONAS
from glovebox_env.operators.variability import DEFAULT_VARIABILITY
from glovebox_env.tasks.registry import PAPER_TASKS
from intent.arguments import add_run_options, at_least, unit_fraction
from intent.output_paths import writable_file, writable_folder
from scaleout import backend_from_args


def _names(text: str) -> tuple[str, ...]:
    return tuple(name.strip() for name in text.split(",") if name.strip())


def _seed_list(text: str) -> tuple[int, ...]:
    """An argparse ``type``: comma-separated seeds (integers >= 0), each once."""
    seeds = tuple(at_least(0)(item.strip()) for item in text.split(",") if item.strip())
    if not seeds:
        raise argparse.ArgumentTypeError(f"expected comma-separated seeds, got {text!r}")
    if len(set(seeds)) < len(seeds):
        raise argparse.ArgumentTypeError(f"a seed is given more than once in {text!r}")
    return seeds


def _evaluate(args: argparse.Namespace) -> int:
    writable_folder(args.out)
    from agents.autocomplete.shipped import SHIPPED_MODEL_PATH, arbiter_params
    from agents.study.effort_study import (
        EPISODE_CACHE,
        StudyPlan,
        goal_check,
        markdown_table,
        run_study,
        write_results,
    )
    from agents.study.plots import plot_effort

    arbiter = arbiter_params(Path(args.arbiter) if args.arbiter else None)
    tasks, conditions = args.tasks, args.conditions
    if args.assist:
        from agents.learned.policy import LearnedAssistPolicy

        policy = LearnedAssistPolicy.load(args.assist)
        # With a learned assist the study defaults to the tasks and the operators' level it was
        # trained on, and all conditions.
        tasks = tasks or ",".join(policy.tasks)
        conditions = conditions or ",".join(CONDITIONS)
        print(
            f"learned assist: {policy.algo.upper()} {policy.mode} on {','.join(policy.tasks)} "
            f"(operators at {policy.variability}) from {args.assist}"
        )
    plan = StudyPlan(
        tasks=_names(tasks or ",".join(PAPER_TASKS)),
        personas=_names(args.personas),
        conditions=_names(conditions or ",".join(STUDY_CONDITIONS)),
        seeds=tuple(range(args.seed, args.seed + args.seeds)),
        model_path=Path(args.model) if args.model else SHIPPED_MODEL_PATH,
        arbiter=arbiter,
        assist_path=Path(args.assist) if args.assist else None,
        variability=args.variability or (policy.variability if args.assist else DEFAULT_VARIABILITY),
    )
    backend_from_args(args).check_available()  # before --fresh forgets anything
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cache = out / EPISODE_CACHE
    if args.fresh:
        cache.unlink(missing_ok=True)
    results = run_study(
        plan,
        workers=args.workers,
        progress=not args.quiet,
        cache=cache,
        backend=args.backend,
        ray_address=args.ray_address,
    )
    paths = write_results(results, out)
    plot = plot_effort(results, out / "effort.png")
    print(markdown_table(results))
    goals = {
        condition: goal_check(results, condition=condition)
        for condition in ("intent", "belief", "learned")
        if condition in plan.conditions and "unassisted" in plan.conditions
    }
    # A goal file left by an earlier run into the same folder would read as this run's.
    for name in ("goal.json", "goal_belief.json", "goal_learned.json"):
        (out / name).unlink(missing_ok=True)
    if goals:
        first = next(iter(goals.values()))
        (out / "goal.json").write_text(json.dumps(goals.get("intent", first), indent=2) + "\n")
    for condition in ("belief", "learned"):
        if condition in goals:
            (out / f"goal_{condition}.json").write_text(json.dumps(goals[condition], indent=2) + "\n")
    names = {"intent": "intent + autocompletion", "belief": "belief + autocompletion", "learned": "learned assist"}
    for condition, goal in goals.items():
        print(
            f"\n{names[condition]} vs unassisted, mean over tasks: master path {goal['master_path_m_change_pct']:+.0f} %, "
            f"clutches {goal['clutch_count_change_pct']:+.0f} %; success {goal['success_rate']:.2f} "
            f"(unassisted {goal['unassisted_success_rate']:.2f}); wrong takeovers {goal['wrong_takeover_rate']:.3f} "
            f"per episode; contacts {goal['contact_events']:.2f} (unassisted {goal['unassisted_contact_events']:.2f})"
        )
    print(f"\nwrote {paths['summary_md']}, {paths['summary_csv']}, {paths['episodes']}, {plot}")
    return 0


def _tune(args: argparse.Namespace) -> int:
    writable_file(args.out)
    from agents.autocomplete.arbiter import save_arbiter_params
    from agents.study.threshold_tuning import sweep_table, tune_thresholds, validation_personas
    from intent.model import IntentModel

    model = IntentModel.load(args.model)
    personas = validation_personas(args.personas)
    params, rows, best = tune_thresholds(
        model_path=args.model,
        tasks=tuple(model.label_map.names),
        personas=personas,
        seeds=tuple(range(args.seeds)),
        max_wrong_rate=args.max_wrong_rate,
        variability=args.variability,
        progress=not args.quiet,
        workers=args.workers,
        backend=args.backend,
        ray_address=args.ray_address,
    )
    provenance = {
        "model": str(args.model),
        "validation_personas": [persona.name for persona in personas],
        "variability": args.variability,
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


def _train(args: argparse.Namespace) -> int:
    from agents.learned.curves import evaluations
    from agents.learned.training import SEEDS_TABLE, AssistTrainingConfig, train_assist, train_seeds
    from glovebox_env.errors import ConfigurationError

    if args.seeds is None and (args.workers != 1 or args.backend != "local" or args.ray_address):
        raise ConfigurationError("--workers, --backend and --ray-address apply to --seeds runs (a job per seed)")

    config = AssistTrainingConfig(
        algo=args.algo,
        task=args.task,
        tasks=None if args.tasks is None else _names(args.tasks),
        mode=args.mode,
        variability=args.variability,
        steps=args.steps,
        n_envs=args.n_envs,
        seed=0 if args.seed is None else args.seed,
        eval_every_steps=args.eval_every,
        checkpoint_every_steps=args.checkpoint_every,
        decision_period_steps=args.decision_period,
        fidelity=args.fidelity,
        model_path=args.model,
        arbiter_path=args.arbiter,
        threads=args.threads,
    )
    if args.seeds is not None:
        runs = train_seeds(
            config,
            args.seeds,
            Path(args.out),
            overwrite=args.overwrite,
            workers=args.workers,
            backend=args.backend,
            ray_address=args.ray_address,
            progress=not args.quiet,
        )
        for run in runs:
            kept = "" if run.trained else " (already trained, kept)"
            if run.steps is None:
                print(f"seed {run.seed}: no held-out evaluation{kept}: {run.folder}")
            else:
                print(
                    f"seed {run.seed}: held-out evaluation at {run.steps} steps: mean return {run.final_return:.2f}, "
                    f"success {run.final_success:.2f}{kept}: {run.folder}"
                )
        print(f"wrote {Path(args.out) / SEEDS_TABLE}")
        return 0
    out = train_assist(config, Path(args.out), progress=not args.quiet, overwrite=args.overwrite)
    steps, returns, success = evaluations(out)
    if len(steps):
        print(
            f"held-out evaluation at {int(steps[-1])} steps: mean return {returns[-1]:.2f}, success {success[-1]:.2f}"
        )
    print(
        f"wrote {out}/policy.zip, settings.json, normalization.npz, learning_curve.png; TensorBoard: {out}/tensorboard"
    )
    return 0


def add_assist_commands(commands: argparse._SubParsersAction) -> None:
    """Add ``evaluate``, ``tune-arbiter`` and ``train-assist`` to the ``glovebox`` parser."""
    evaluate = commands.add_parser(
        "evaluate",
        help="the operator-effort study: unassisted vs intent + autocompletion vs oracle",
        description="Run simulated operators on each task under each condition (unassisted teleoperation; "
        "the online intent recogniser driving the arbiter and the autocompleter; the true task given to the "
        "arbiter: the upper bound) and write OUT/summary.md, OUT/summary.csv (means, 95 % CIs, % change "
        "against unassisted), OUT/episodes.csv and OUT/effort.png; with unassisted and an assisted condition among them also "
        "OUT/goal.json (the intent condition's goal check, else the learned one's) and, for a learned assist, "
        "OUT/goal_learned.json. Each finished episode is kept in OUT/.episodes_cache.jsonl, so a rerun into the "
        "same OUT (after Ctrl-C, or with more seeds) runs only the episodes not yet done.",
    )
    evaluate.add_argument(
        "--fresh", action="store_true", help="forget the episodes kept in OUT from an earlier run (after a code change)"
    )
    evaluate.add_argument("--model", help="intent model (.pt) for the intent condition; default: the shipped one")
    evaluate.add_argument("--arbiter", help="arbiter parameters (JSON from tune-arbiter); default: the shipped ones")
    evaluate.add_argument(
        "--tasks", help="comma-separated tasks (default: all seven; with --assist, the task it was trained on)"
    )
    evaluate.add_argument(
        "--personas", default=",".join(HELD_OUT_PERSONAS), help="comma-separated personas (default: the held-out ones)"
    )
    evaluate.add_argument(
        "--conditions",
        help=f"subset of {','.join(CONDITIONS)} (default: {','.join(STUDY_CONDITIONS)}, and learned with --assist)",
    )
    evaluate.add_argument(
        "--assist", help="a train-assist folder: adds the learned assist as the study's 'learned' condition"
    )
    evaluate.add_argument(
        "--seeds", type=at_least(1), default=3, help="episodes per task, persona and condition (default 3)"
    )
    evaluate.add_argument(
        "--variability",
        metavar="LEVEL",
        help="how much the operators vary, as for generate (docs/operators.md): low, realistic (the default, the "
        "level the shipped model and thresholds were tuned at), high or a number; with --assist the default is "
        "the level the learned assist was trained at",
    )
    add_run_options(evaluate, out_default="effort_study", seed_help="first seed", workers_default=1, backend=True)
    evaluate.set_defaults(handler=_evaluate)

    tune = commands.add_parser(
        "tune-arbiter",
        help="choose the arbiter's engage thresholds on validation operators",
        description="Sampled validation operators (neither training nor held-out personas) do every task "
        "unassisted while the recogniser runs (one job per task, operator and seed, on --workers processes or "
        "Ray); the engage rule is replayed for each candidate setting and the fastest within the "
        "wrong-engagement budget is written to OUT (JSON).",
    )
    tune.add_argument("--model", required=True, help="intent model (.pt)")
    tune.add_argument("--personas", type=at_least(1), default=4, help="validation operators (default 4)")
    tune.add_argument("--seeds", type=at_least(1), default=1, help="episodes per task and operator (default 1)")
    tune.add_argument(
        "--max-wrong-rate", type=unit_fraction, default=0.01, help="wrong-engagement budget (default 0.01)"
    )
    tune.add_argument(
        "--variability",
        default=DEFAULT_VARIABILITY,
        metavar="LEVEL",
        help=f"how much the validation operators vary, as for generate (default {DEFAULT_VARIABILITY})",
    )
    add_run_options(tune, out_default=None, out_help="JSON file to write", workers_default=1, backend=True)
    tune.set_defaults(handler=_tune)

    train = commands.add_parser(
        "train-assist",
        help="train a learned assist on GloveboxAssist-v0 with PPO or SAC",
        description="A simulated operator (a training persona per episode) does TASK while the policy acts on the "
        "assist channel: directly, or as a residual correction of the rule-based assist. Writes OUT/policy.zip, "
        "OUT/normalization.npz, OUT/settings.json, checkpoints, the held-out evaluations, TensorBoard logs and "
        "OUT/learning_curve.png; run the result with `glovebox evaluate --assist OUT`. With --seeds A,B,... each "
        "seed is a job (--workers at once, locally or on Ray) and its run goes to OUT/seedA, OUT/seedB, ... "
        "(installed whole once it finished; a seed whose folder holds a finished run is kept unless --overwrite), "
        "and OUT/seeds.csv lists each seed's final held-out evaluation.",
    )
    train.add_argument("--algo", choices=("ppo", "sac"), default="ppo", help="algorithm (default ppo)")
    train.add_argument("--task", default="grid_survey", help="the operator's task (default grid_survey)")
    train.add_argument(
        "--tasks",
        help="comma-separated tasks drawn per episode (default: --task alone; all seven for --mode arbitration)",
    )
    train.add_argument(
        "--mode",
        choices=ASSIST_MODES,
        default="residual",
        help="residual (a correction of the rule-based assist, the default), direct (the policy drives), or "
        "arbitration (the policy sets the arbiter's weight and task from the recogniser and the scene; the "
        "completers move)",
    )
    train.add_argument(
        "--variability",
        metavar="LEVEL",
        default=DEFAULT_VARIABILITY,
        help=f"how much the training and held-out operators vary, as for generate (docs/operators.md; default "
        f"{DEFAULT_VARIABILITY})",
    )
    train.add_argument("--steps", type=int, default=100_000, help="env steps (assist decisions; default 100000)")
    train.add_argument(
        "--n-envs",
        type=int,
        default=1,
        help="parallel envs, SubprocVecEnv above 1 (default 1); with --seeds per seed: --workers x --n-envs "
        "env processes run",
    )
    train.add_argument(
        "--eval-every", type=int, default=5_000, help="env steps between held-out evaluations (default 5000)"
    )
    train.add_argument(
        "--checkpoint-every", type=int, default=20_000, help="env steps between checkpoints (default 20000)"
    )
    train.add_argument(
        "--decision-period", type=int, default=10, help="control steps (10 ms) per decision (default 10)"
    )
    train.add_argument(
        "--fidelity",
        choices=list(FIDELITIES),
        default="reference",
        help="simulation fidelity while training: reference (0.5 ms physics, the default) or fast (2 ms physics, "
        "resting objects asleep until touched, "
        "1.3-2.1x the env steps per second); the effort study judges the policy at reference either way",
    )
    train.add_argument("--model", help="intent model (.pt); default: the shipped one")
    train.add_argument("--arbiter", help="arbiter parameters (JSON); default: the shipped ones")
    train.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    train.add_argument(
        "--overwrite",
        action="store_true",
        help="replace a run already in OUT (its outputs wait in OUT/.replaced_run until the new policy is saved); "
        "with --seeds, train every seed again, each OUT/seedS replaced whole once its new run is complete",
    )
    seeds = train.add_mutually_exclusive_group()
    # None by default, so that --seed 0 --seeds ... is refused too (argparse sees a default value as not given).
    seeds.add_argument("--seed", type=at_least(0), default=None, help="seed (default: 0)")
    seeds.add_argument(
        "--seeds",
        type=_seed_list,
        metavar="A,B,...",
        help="train one run per seed into OUT/seedA, OUT/seedB, ... and write OUT/seeds.csv (instead of --seed)",
    )
    add_run_options(train, out_default=None, workers_default=1, backend=True)
    train.set_defaults(handler=_train)
