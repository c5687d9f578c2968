"""``glovebox intent train | evaluate | experiments``: the intent model from the command line."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import torch

from intent.arguments import add_run_options, at_least, unit_fraction
from intent.channels import parse_channel_selection
from intent.errors import IntentError
from intent.output_paths import writable_file, writable_folder
from intent.recording import Recording
from intent.recordings import load_recordings


def _groups(text: str | None) -> list[str]:
    return [item.strip() for item in text.split(",") if item.strip()] if text else []


def _checked_groups(option: str, text: str | None, recordings: list[Recording]) -> set[str]:
    """The comma-separated groups of an option; every one must occur in the data."""
    names = set(_groups(text))
    present = {r.group for r in recordings}
    if names - present:
        raise IntentError(f"{option} {sorted(names - present)} are not in the data; groups: {sorted(present)}")
    return names


def _load(paths: list[str], args: argparse.Namespace, channels: tuple[str, ...] | None = None) -> list[Recording]:
    """The recordings of every ``--data``, with the channels selected (None: the 24 joint channels)."""
    recordings: list[Recording] = []
    for path in paths:
        recordings += load_recordings(
            path, topic=args.topic, successful_only=not args.include_unsuccessful, channels=channels
        )
    layouts = {recording.channels for recording in recordings}
    if len(layouts) > 1:
        first = recordings[0]
        other = next(r for r in recordings if r.channels != first.channels)
        raise IntentError(
            f"the --data folders hold different channels: {first.name} has {len(first.channels)} "
            f"({', '.join(first.channels[:3])}, ...), {other.name} {len(other.channels)} "
            f"({', '.join(other.channels[:3])}, ...); select the same ones with --channels"
        )
    return recordings


def _selection(args: argparse.Namespace) -> tuple[str, ...] | None:
    """``--channels`` as its items (names or glob patterns), None when not given."""
    return None if args.channels is None else parse_channel_selection(args.channels)


def _train(args: argparse.Namespace) -> int:
    writable_file(args.out)
    from intent.calibration import PREFIX_TIMES_S, calibrate
    from intent.metrics import score
    from intent.network import IntentNetConfig
    from intent.splits import grouped_split, leave_groups_out, random_split
    from intent.training import TrainingConfig, label_map_for, targets_of, train_intent_model

    if args.threads:
        torch.set_num_threads(args.threads)
    recordings = _load(args.data, args, _selection(args))
    excluded = _checked_groups("--exclude-groups", args.exclude_groups, recordings)
    recordings = [r for r in recordings if r.group not in excluded]
    if not recordings:
        raise IntentError(f"--exclude-groups {args.exclude_groups} leaves no recordings to train on")
    labels, groups = [r.label for r in recordings], [r.group for r in recordings]
    if args.validation_groups:
        split = leave_groups_out(groups, test_groups=[], validation_groups=_groups(args.validation_groups))
        how = f"validation groups {args.validation_groups}"
    elif len(set(groups)) >= 3:
        split = grouped_split(labels, groups, (0.8, 0.2, 0.0), seed=args.seed)
        how = "a grouped 80/20 split of the groups"
    else:
        split = random_split(labels, (0.8, 0.2, 0.0), seed=args.seed)
        how = "a random 80/20 split (fewer than 3 groups)"
    train, validation, _ = split.take(recordings)
    label_map = label_map_for(recordings)
    net_config = IntentNetConfig(
        num_classes=len(label_map.labels),
        in_channels=len(recordings[0].channels),
        head=args.head,
        length_frames=0 if args.head == "flatten" else 1000,
    )
    model, history = train_intent_model(
        train,
        validation,
        net_config=net_config,
        training=TrainingConfig(
            epochs=args.epochs, seed=args.seed, min_prefix_fraction=args.min_prefix, min_prefix_s=args.min_prefix_s
        ),
        label_map=label_map,
        progress=not args.quiet,
    )
    calibrate(model, validation, times_s=PREFIX_TIMES_S if args.min_prefix_s is not None else None)
    validation_scores = score(
        targets_of(model, validation), model.predict_proba(validation).argmax(axis=1), label_map.names
    )
    path = model.save(args.out)
    print(
        f"intent model {path}: {len(label_map.labels)} classes {list(label_map.names)}, {len(model.channels)} channels"
    )
    print(f"  trained on {len(train)} trials, validated on {len(validation)} ({how})")
    print(
        f"  best epoch {history.best_epoch + 1} of {len(history.train_loss)}, validation macro-F1 {validation_scores.macro_f1:.3f}"
    )
    fitted_on = "prefixes of the validation trials" if args.head == "average" else "the validation trials"
    print(f"  temperature {model.temperature:.3f} (fitted on {fitted_on})")
    if args.export:
        print(f"  exported program {model.export(args.export)} (torch.export.load(path).module())")
    if args.onnx:
        print(f"  ONNX model {model.export_onnx(args.onnx)} (input 'frames', raw (B, C, L))")
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    writable_folder(args.out)
    from intent.early import evaluate_early
    from intent.metrics import expected_calibration_error, score
    from intent.model import IntentModel
    from intent.plots import plot_confusion, plot_early

    if args.threads:
        torch.set_num_threads(args.threads)
    model = IntentModel.load(args.model)
    # The model file names its channels: the data are read with those unless --channels says
    # otherwise, and then the selection must be the model's, in its order.
    selection = _selection(args)
    recordings = _load(args.data, args, model.channels if selection is None else selection)
    model.check_channels(
        recordings[0].channels, source="the data" if selection is None else f"--channels {args.channels!r}"
    )
    wanted = _checked_groups("--groups", args.groups, recordings)
    if wanted:
        recordings = [r for r in recordings if r.group in wanted]
        if not recordings:
            raise IntentError(f"no recordings in groups {sorted(wanted)}")
    unknown = sorted({r.label for r in recordings} - set(model.label_map.labels))
    if unknown:
        raise IntentError(
            f"the data has labels {unknown} the model does not know (its classes: {model.label_map.labels})"
        )
    true = np.array([model.label_map.index_of(r.label) for r in recordings])
    probabilities = model.predict_proba(recordings)
    scores = score(true, probabilities.argmax(axis=1), model.label_map.names)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    report: dict[str, object] = {"model": str(args.model), "trials": len(recordings), **scores.to_dict()}
    report["ece"] = expected_calibration_error(probabilities, true)
    plot = plot_confusion(scores, out / "confusion.png", title=f"{Path(args.model).name} on {len(recordings)} trials")
    print(
        f"{len(recordings)} trials: macro-F1 {scores.macro_f1:.3f}, accuracy {scores.accuracy:.3f}, ECE {report['ece']:.3f}"
    )
    for name, value in zip(scores.class_names, scores.per_class_f1, strict=True):
        print(f"  F1 {name:<18} {value:.3f}")
    if model.config.head == "average":
        early = evaluate_early(model, recordings, confidence=args.confidence)
        report["early"] = early.to_dict()
        plot_early(early, out / "early.png", title=f"Online recognition, {len(recordings)} trials")
        row = ", ".join(f"{100 * f:.0f}%: {a:.2f}" for f, a in zip(early.fractions, early.accuracy, strict=True))
        print(f"  accuracy by fraction observed: {row}")
        print(
            f"  earliness {early.earliness:.3f}, decision accuracy {early.decision_accuracy:.3f}, "
            f"harmonic mean {early.harmonic_mean:.3f}, never sure {100 * early.unsure_fraction:.0f} %"
        )
    (out / "scores.json").write_text(json.dumps(_finite(report), indent=1, allow_nan=False))
    print(f"  wrote {out / 'scores.json'}, {plot}" + (f", {out / 'early.png'}" if "early" in report else ""))
    return 0


def _finite(value: object) -> object:
    """JSON-ready: NaN and inf become null (JSON has no NaN), tuples lists."""
    if isinstance(value, dict):
        return {str(key): _finite(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _experiments(args: argparse.Namespace) -> int:
    writable_folder(args.out)
    from intent.experiments import EXPERIMENTS, METHODS, PROTOCOLS, run_experiments, write_results
    from intent.plots import plot_confusion, plot_f1_by_experiment
    from intent.training import TrainingConfig

    if args.threads:
        torch.set_num_threads(args.threads)
    root = Path(args.data)
    names = _groups(args.experiments) or list(EXPERIMENTS)
    needed = (
        {source for name in names for _, members in EXPERIMENTS[name].classes for source, _ in members}
        if set(names) <= set(EXPERIMENTS)
        else set()
    )
    sources = {}
    for source in sorted(needed):
        folder = root / source
        if not folder.is_dir():
            raise IntentError(
                f"{folder}: missing; generate it with `glovebox generate --preset {source} --out {folder}`"
            )
        sources[source] = load_recordings(folder, successful_only=not args.include_unsuccessful)
    methods = [m for m in METHODS if not (m == "minirocket" and args.no_minirocket)]
    results = run_experiments(
        sources,
        names=names,
        seeds=tuple(range(args.seed, args.seed + args.seeds)),
        protocols=PROTOCOLS,
        training=TrainingConfig(epochs=args.epochs),
        methods=methods,
        show_progress=not args.quiet,
        workers=args.workers,
        backend=args.backend,
        ray_address=args.ray_address,
    )
    out = Path(args.out)
    paths = write_results(results, out)
    plot_f1_by_experiment(results, out / "f1_by_experiment.png")
    for result in results:
        if result.method == "cnn" and result.seed == args.seed and result.protocol in ("paper 80/10/10", "grouped"):
            tag = result.protocol.replace(" ", "_").replace("/", "-")
            plot_confusion(
                result.scores,
                out / f"confusion_{result.experiment}_{tag}.png",
                title=f"{result.experiment}, {result.protocol}, seed {result.seed}",
            )
    print(paths["table"].read_text())
    print(f"wrote {', '.join(str(p) for p in paths.values())}, {out / 'f1_by_experiment.png'} and confusion matrices")
    return 0


def _add_source_options(parser: argparse.ArgumentParser) -> None:
    """Options every intent command takes: threads, ROS topic, unsuccessful trials."""
    parser.add_argument("--threads", type=at_least(0), default=0, help="torch threads (default: torch's own choice)")
    parser.add_argument("--topic", default="/joint_states", help="JointState topic in ROS bags (default /joint_states)")
    parser.add_argument("--include-unsuccessful", action="store_true", help="keep trials a manifest marks unsuccessful")


def _add_channels_option(parser: argparse.ArgumentParser, default: str) -> None:
    parser.add_argument(
        "--channels",
        default=None,
        metavar="LIST",
        help="the channels to read, in model input order: comma-separated column names and shell-style glob "
        "patterns (fnmatch, case-sensitive: * ? [seq]; not regular expressions), a pattern taking every matching "
        "column in the file's order; e.g. 'ur5_*_position,ur5_*_velocity' or 'fx,fy,fz'. Every file must have "
        f"them (an error names the missing ones). Default: {default}",
    )


_SOURCES = (
    "DIR is a generated folder (manifest.csv), a folder of CSV files labelled by name (task<N>_...csv, "
    "time_s plus the 24 joint channels, or the columns --channels names), a ROS 1 .bag / ROS 2 bag folder, "
    "or a folder of bags"
)


def _add_train(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    train = sub.add_parser(
        "train",
        help="train an intent model on recordings",
        description=f"Train the intent CNN and write one model file (weights, standardiser, labels, channels, rate, "
        f"calibrated temperature). {_SOURCES}. Validation: --validation-groups, else 20 % of the groups "
        f"(operators or recording blocks), else 20 % of the trials.",
    )
    train.add_argument(
        "--data", required=True, action="append", metavar="DIR", help="recordings (repeat to combine folders)"
    )
    train.add_argument(
        "--head",
        choices=["average", "flatten"],
        default="average",
        help="average: any length, online-capable (default); flatten: the paper's fixed-length head",
    )
    train.add_argument("--epochs", type=int, default=80, help="most epochs (early stopping on validation; default 80)")
    train.add_argument(
        "--min-prefix",
        type=float,
        default=0.2,
        help="train on causal prefixes of at least this fraction (average head; default 0.2; 1 = full trials)",
    )
    train.add_argument(
        "--min-prefix-s",
        type=float,
        default=None,
        help="train (and calibrate) on the first L seconds of each trial instead, L from this to the longest trial: "
        "what an online recogniser sees, whatever the task (average head; replaces --min-prefix)",
    )
    train.add_argument("--validation-groups", default=None, help="comma-separated groups to validate on")
    train.add_argument(
        "--exclude-groups",
        default=None,
        help="comma-separated groups to leave out entirely (e.g. held-out operators: stretcher,shaky)",
    )
    train.add_argument(
        "--export",
        default=None,
        help="also write a torch.export program (.pt2) taking raw (B, C, L) frames to probabilities",
    )
    train.add_argument("--onnx", default=None, help="also write the same as an ONNX model (needs the 'onnx' extra)")
    _add_channels_option(train, "the Gen3's 24 joint channels (a generated folder without them: all its columns)")
    add_run_options(train, out_default=None, out_help="model file to write (e.g. model.pt)", seed_help="seed")
    _add_source_options(train)
    train.set_defaults(handler=_train)


def _add_evaluate(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    evaluate = sub.add_parser(
        "evaluate",
        help="score a model on recordings",
        description=f"Macro-F1, per-class F1, confusion matrix and calibration error; for average-head models also "
        f"online early-classification (accuracy vs fraction observed, earliness, harmonic mean). {_SOURCES}. "
        f"Writes OUT/scores.json, OUT/confusion.png and OUT/early.png.",
    )
    evaluate.add_argument("--model", required=True, help="model file from `glovebox intent train`")
    evaluate.add_argument(
        "--data", required=True, action="append", metavar="DIR", help="recordings (repeat to combine folders)"
    )
    evaluate.add_argument(
        "--groups", default=None, help="comma-separated groups to evaluate on only (e.g. stretcher,shaky)"
    )
    evaluate.add_argument(
        "--confidence",
        type=unit_fraction,
        default=0.8,
        help="online 'sure' threshold on the top probability (default 0.8)",
    )
    _add_channels_option(
        evaluate, "the model's own channels (the model file names them); given, they must be the model's"
    )
    add_run_options(evaluate, out_default="intent_evaluation")
    _add_source_options(evaluate)
    evaluate.set_defaults(handler=_evaluate)


def _add_experiments(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    experiments = sub.add_parser(
        "experiments",
        help="the paper's E1-E8 (and D1) under its protocol and a grouped one",
        description="Run the paper's experiments on DIR/data1, DIR/data2, DIR/data3 (as `glovebox generate` writes "
        "them): the paper's random 80/10/10, 70/15/15, 60/20/20 splits and grouped splits, over --seeds seeds, for "
        "the CNN, the duration-only control and MiniRocket (if aeon is installed). Writes OUT/summary.md (the table, "
        "beside the paper's F1), OUT/summary.csv, OUT/results.csv, OUT/results.json, OUT/f1_by_experiment.png and "
        "confusion matrices. Each (experiment, protocol, seed) split is one job: one worker runs them in this process "
        "(on --threads torch threads); more --workers, or --backend ray, run them in worker processes of one torch "
        "thread each; this process writes the results, the same for any --workers or --backend.",
    )
    experiments.add_argument("--data", required=True, help="folder holding data1/, data2/, data3/")
    experiments.add_argument("--experiments", default=None, help="comma-separated subset, e.g. E1,E5 (default all)")
    experiments.add_argument("--seeds", type=at_least(1), default=5, help="seeds per protocol (default 5)")
    experiments.add_argument("--epochs", type=int, default=80, help="most epochs per training (default 80)")
    experiments.add_argument("--no-minirocket", action="store_true", help="skip MiniRocket even if aeon is installed")
    add_run_options(experiments, out_default=None, seed_help="first seed", workers_default=1, backend=True)
    _add_source_options(experiments)
    experiments.set_defaults(handler=_experiments)


def add_intent_commands(commands: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``intent train | evaluate | experiments`` under a parent parser's subcommands."""
    intent = commands.add_parser(
        "intent", help="train, evaluate and study the intent CNN", description="Operator intention detection."
    )
    sub = intent.add_subparsers(dest="intent_command", required=True)
    _add_train(sub)
    _add_evaluate(sub)
    _add_experiments(sub)
