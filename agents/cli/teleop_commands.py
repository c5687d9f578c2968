"""``glovebox teleop``: a person drives a task through a device, with the recogniser and assist live."""

from __future__ import annotations

import argparse
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from glovebox_env.devices.registry import DEVICES
from glovebox_env.fidelity import FIDELITIES
from intent.arguments import at_least

if TYPE_CHECKING:
    from agents.teleop.session import TeleopSession, TrialResult

#: The UDP bridge's port unless another is asked for (glovebox_env.devices.udp.DEFAULT_PORT; not
#: imported here, so that the command line starts without the bridge's module).
DEFAULT_UDP_PORT = 47200


def _positive_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f"the session's length must be positive, got {text!r}")
    return value


def _device_options(args: argparse.Namespace) -> dict[str, object]:
    if args.device == "replay":
        if not args.stream:
            raise ValueError("--device replay needs --stream FILE (a device stream, e.g. one --record kept)")
        return {"stream": args.stream}
    if args.stream:
        raise ValueError(f"--stream is for --device replay, not {args.device}")
    if args.device == "udp":
        options: dict[str, object] = {"host": args.udp_host, "port": args.udp_port, "sync": args.udp_sync}
        if args.udp_key_file:
            from glovebox_env.devices.udp import read_key_file

            options["key"] = read_key_file(Path(args.udp_key_file))
        return options
    return {}


def _teleop(args: argparse.Namespace) -> int:
    from agents.teleop.recording import MinariRecorder, TrialRecorder, check_operator_name
    from agents.teleop.session import TeleopConfig, TeleopSession, TrialSink
    from glovebox_env.devices.registry import open_device

    config = TeleopConfig(
        task=args.task,
        assist=args.assist,
        seed=args.seed,
        fidelity=args.fidelity,
        model_path=Path(args.model) if args.model else None,
        arbiter_path=Path(args.arbiter) if args.arbiter else None,
    )
    check_operator_name(args.operator)
    if args.device == "keyboard" and args.headless:
        raise ValueError("the keyboard is read through the viewer's window: drop --headless, or choose another device")
    if args.screenshot and args.headless:
        raise ValueError("--screenshot shows the viewer: drop --headless")
    # Every sink checks its folder or name before the device opens and a trial is spent.
    sinks: list[TrialSink] = []
    if args.record:
        sinks.append(TrialRecorder(Path(args.record), operator=args.operator))
    if args.record_minari:
        sinks.append(MinariRecorder(args.record_minari, operator=args.operator))
    device = open_device(args.device, **_device_options(args))
    if args.device == "udp":
        host, port = device.address  # type: ignore[attr-defined]
        print(f"UDP bridge listening on {host}:{port} (the protocol: docs/teleop.md)")

    def report(result: TrialResult) -> None:
        kept = f", kept in {result.file}" if result.file else ""
        mark = " (partial)" if result.partial else ""
        print(
            f"trial {result.trial} (seed {result.seed}): {result.reason}{mark}; "
            f"{'success' if result.success else 'not done'} in {result.duration_s:.1f} s, "
            f"{result.clutch_count} clutches, master path {result.master_path_m:.2f} m{kept}"
        )

    try:
        session = TeleopSession(config, device, sinks=tuple(sinks))
    except BaseException:
        device.close()  # a model that does not load, say: the device's socket or thread goes too
        raise
    print(
        f"teleop: {config.task} with assist {config.assist} on {args.device}, fidelity {config.fidelity}"
        + (f", recording as {args.operator}" if sinks else "")
    )
    results: list[TrialResult] = []
    # SIGTERM (a closed terminal, a job manager) ends the session as Ctrl-C does: the open trial is kept.
    previous_sigterm = signal.signal(signal.SIGTERM, signal.default_int_handler)
    interrupted = False
    try:
        with session:
            try:
                results = _run_trials(session, args, report)
            except KeyboardInterrupt:
                interrupted = True
                if session.last_result is not None and session.last_result not in results:
                    report(session.last_result)
                print("interrupted: the session ended", file=sys.stderr)
    finally:
        signal.signal(signal.SIGTERM, previous_sigterm)
        counters = getattr(device, "counters", None)
        if counters is not None:
            shown = ", ".join(f"{name} {count}" for name, count in counters.items() if count)
            print(f"UDP bridge packets: {shown or 'none'}")
    if interrupted:
        return 130
    return 0 if results and all(result.success or result.partial for result in results) else 1


def _run_trials(session: TeleopSession, args: argparse.Namespace, report: Callable[[TrialResult], None]) -> list:
    """The session's trials, headless or in the viewer; each reported as it ends."""
    if not args.headless:
        from agents.teleop.viewer import run_viewer

        return run_viewer(
            session,
            trials=args.trials,
            seconds=args.seconds,
            screenshot=Path(args.screenshot) if args.screenshot else None,
            report=report,
        )
    from agents.teleop.session import RealTimePacer

    results = []
    pacer = RealTimePacer(session.dt_s) if args.pace == "realtime" else None
    began = time.monotonic()

    def within_time() -> bool:
        return args.seconds is None or time.monotonic() - began < args.seconds

    for _ in range(args.trials or 1):
        result = session.run_trial(pacer=pacer, between=within_time)
        results.append(result)
        report(result)
        if result.reason == "interrupted":
            break
    if pacer is not None and pacer.timing.compute_s:
        factor = pacer.timing.real_time_factor(session.dt_s)
        print(f"loop: {factor:.1f}x faster than real time, {pacer.timing.late_ticks} late ticks")
    return results


def add_teleop_commands(commands: argparse._SubParsersAction) -> None:
    """Register ``glovebox teleop``."""
    from agents.teleop.session import ASSISTS, tasks_a_person_can_do

    teleop = commands.add_parser(
        "teleop",
        help="drive a task yourself through a device, with the recogniser and the assist live",
        description="Open the MuJoCo viewer on the glovebox and drive TASK through a device in real time, with "
        "the recogniser and the assist running as in the effort study, their state on screen (the recogniser's "
        "top tasks, the assist's weight and task, clutch, dead-man, the feedback force as a number and an arrow "
        "at the TCP). F8 switches the assist off and on, F10 ends the trial (kept as partial) and starts the next "
        "(the next seed); closing the window ends the "
        "session. With --record each trial is written in the generated layout (CSV per trial + manifest.csv) "
        "for `glovebox intent train --data DIR`. Exit status 1 if a whole trial failed.",
    )
    teleop.add_argument("--task", required=True, choices=tasks_a_person_can_do(), help="the task to do")
    teleop.add_argument("--assist", choices=ASSISTS, default="intent", help="the assist (default: intent)")
    teleop.add_argument(
        "--device",
        choices=DEVICES,
        default="keyboard",
        help="keyboard (in the viewer's window, the default), spacemouse, gamepad (the teleop extra), udp (a "
        "lab's haptic master through the UDP bridge) or replay (a recorded device stream, --stream)",
    )
    teleop.add_argument("--stream", help="device stream file for --device replay (CSV, docs/teleop.md)")
    teleop.add_argument("--udp-host", default="127.0.0.1", help="address the UDP bridge binds (default 127.0.0.1)")
    teleop.add_argument(
        "--udp-port", type=int, default=DEFAULT_UDP_PORT, help=f"UDP bridge port (default {DEFAULT_UDP_PORT})"
    )
    teleop.add_argument(
        "--udp-key-file", help="file holding the shared HMAC key (needed to bind beyond 127.0.0.1; >= 16 bytes)"
    )
    teleop.add_argument(
        "--udp-sync",
        action="store_true",
        help="step on the stream's own clock (replaying a recorded stream deterministically), not the newest packet",
    )
    teleop.add_argument("--record", metavar="DIR", help="write each trial into DIR (CSV per trial + manifest.csv)")
    teleop.add_argument(
        "--record-minari", metavar="NAME", help="also keep the trials as the Minari dataset NAME (namespace/name-v0)"
    )
    teleop.add_argument("--operator", default="operator", help="your name in the recordings (default: operator)")
    teleop.add_argument("--seed", type=int, default=0, help="first trial's start-state seed (default 0)")
    teleop.add_argument(
        "--fidelity", choices=list(FIDELITIES), default="reference", help="simulation fidelity (default reference)"
    )
    teleop.add_argument("--model", help="intent model (.pt); default: the shipped one")
    teleop.add_argument("--arbiter", help="arbiter parameters (JSON); default: the shipped ones")
    teleop.add_argument("--headless", action="store_true", help="no viewer (a scripted, UDP or replayed device)")
    teleop.add_argument(
        "--pace",
        choices=("realtime", "none"),
        default="realtime",
        help="headless: hold each step to the wall clock (realtime, the default) or run as fast as possible",
    )
    teleop.add_argument(
        "--trials", type=at_least(1), default=None, help="stop after this many trials (headless default 1)"
    )
    teleop.add_argument(
        "--seconds",
        type=_positive_seconds,
        default=None,
        help="end the session after this long [s] (the trial then open is kept as partial)",
    )
    teleop.add_argument("--screenshot", help="save the screen after 1 s of the first trial, then stop (checks)")
    teleop.set_defaults(handler=_teleop)
