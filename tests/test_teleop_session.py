"""glovebox teleop: a device stream drives the live session headless, with and without assist.

No device and no display: a simulated person's device stream (:mod:`glovebox_env.devices.stream`)
stands in for the hand on the master. The session must give the effort study's episode for the
same stream, record trials in the generated layout that ``glovebox intent train`` reads, keep a
cut-off trial as partial without losing what was written, and show its state on screen.
"""

from __future__ import annotations

import csv
import importlib.util
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
import pytest

from agents.autocomplete.arbiter import load_arbiter_params
from agents.autocomplete.shipped import SHIPPED_ARBITER_PATH, SHIPPED_MODEL_PATH
from agents.cli.main import main
from agents.episode.effort_episode import run_episode
from agents.episode.hooks import RecognizerSource
from agents.teleop.overlay import ARROW_M_PER_N, draw_feedback_arrow, overlay_texts
from agents.teleop.recording import TrialRecorder
from agents.teleop.session import RealTimePacer, TeleopConfig, TeleopSession
from glovebox_env.datasets.manifest import read_manifest
from glovebox_env.devices.protocol import MasterSample
from glovebox_env.devices.stream import StreamDevice, StreamRecorder, read_stream, simulated_stream, write_stream
from glovebox_env.errors import ConfigurationError
from glovebox_env.fidelity import fidelity_named
from glovebox_env.operators import NAMED_PERSONAS
from glovebox_env.sim.physics import JOINT_STATE_CHANNELS
from intent.model import IntentModel
from intent.online import OnlineRecognizer

FAST = fidelity_named("fast").env_kwargs()
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def streams(tmp_path_factory) -> dict[tuple[str, int], Path]:
    """Unassisted device streams of a simulated person (persona steady) at the fast fidelity."""
    folder = tmp_path_factory.mktemp("streams")
    paths = {}
    for task, seed in (("post_in", 2), ("place_floor", 2), ("place_floor", 3), ("post_in", 3)):
        times, samples = simulated_stream(task=task, seed=seed, **FAST)
        paths[task, seed] = folder / f"{task}_{seed}.stream.csv"
        write_stream(paths[task, seed], times, samples)
    return paths


def teleop(*arguments: str) -> int:
    return main(["teleop", "--headless", "--pace", "none", "--fidelity", "fast", *arguments])


def test_a_stream_drives_teleop_headless_through_a_task_and_the_trial_is_recorded(streams, tmp_path, capsys):
    record = tmp_path / "lab"
    stream = streams["post_in", 2]
    args = ["--task", "post_in", "--assist", "none", "--device", "replay", "--stream", str(stream), "--seed", "2"]
    assert teleop(*args, "--record", str(record), "--operator", "alice") == 0
    assert "terminated; success" in capsys.readouterr().out
    (row,) = read_manifest(record)
    assert row["file"] == "task1_alice_trial01.csv"
    assert (row["task"], row["persona"], row["variability"]) == ("post_in", "alice", "person")
    assert (row["success"], row["partial"], row["fidelity"]) == ("True", "False", "fast")
    with (record / row["file"]).open() as handle:
        rows = list(csv.reader(handle))
    assert tuple(rows[0]) == ("time_s", *JOINT_STATE_CHANNELS)
    frames = np.asarray(rows[1:], dtype=float)
    # The start state's frame, then one per 10 ms step, to the trial's end.
    np.testing.assert_allclose(np.diff(frames[:, 0]), 0.01, atol=1e-6)
    assert frames[-1, 0] == pytest.approx(float(row["duration_s"]), abs=1e-3)
    # The trial's own device stream is kept beside it, and replays to the same trial.
    kept = record / "streams" / "task1_alice_trial01.stream.csv"
    _, samples = read_stream(kept)
    _, original = read_stream(stream)
    assert len(samples) == len(frames) - 1
    assert samples == original[: len(samples)]
    assert teleop("--task", "post_in", "--assist", "none", "--device", "replay", "--stream", str(kept), "--seed", "2",
                  "--record", str(record), "--operator", "alice") == 0  # fmt: skip
    rows = read_manifest(record)
    assert [row["file"] for row in rows] == ["task1_alice_trial01.csv", "task1_alice_trial02.csv"]
    again = np.loadtxt(record / "task1_alice_trial02.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(again, frames)


@pytest.mark.parametrize("condition", ["intent", "belief"])
def test_the_assisted_session_is_the_effort_studys_episode(condition):
    """The recogniser, arbiter and completer run live exactly as in the study: the same stream, the same episode."""
    recorder = StreamRecorder()
    study = run_episode(
        task="post_in",
        persona=NAMED_PERSONAS["steady"],
        condition=condition,
        seed=4,
        intent=RecognizerSource(OnlineRecognizer(IntentModel.load(SHIPPED_MODEL_PATH))),
        arbiter_params=load_arbiter_params(SHIPPED_ARBITER_PATH),
        fidelity="fast",
        watchers=[recorder],
    )
    assert study.success and study.engagements >= 1
    device = StreamDevice(np.asarray(recorder.times_s), recorder.samples)
    with TeleopSession(TeleopConfig(task="post_in", assist=condition, seed=4, fidelity="fast"), device) as session:
        result = session.run_trial()
        assert session.assist is not None
        assert (session.assist.engagements, session.assist.wrong_takeovers) == (
            study.engagements,
            study.wrong_takeovers,
        )
        assert session.assist.takeover_latency_s == study.takeover_latency_s
    assert (result.reason, result.success) == ("terminated", True)
    assert result.duration_s == pytest.approx(study.completion_time_s, abs=1e-9)
    assert result.clutch_count == study.clutch_count
    assert result.master_path_m == study.master_path_m


def test_teleop_headless_with_and_without_assist_completes_and_the_assist_saves_effort(tmp_path, capsys):
    """A simulated person's streams, alone and beside the assist, driven through the command line."""
    intent = RecognizerSource(OnlineRecognizer(IntentModel.load(SHIPPED_MODEL_PATH)))
    paths = {}
    for condition in ("unassisted", "intent"):
        recorder = StreamRecorder()
        run_episode(task="post_in", persona=NAMED_PERSONAS["steady"], condition=condition, seed=5, intent=intent,
                    arbiter_params=load_arbiter_params(SHIPPED_ARBITER_PATH), fidelity="fast", watchers=[recorder])  # fmt: skip
        paths[condition] = tmp_path / f"{condition}.stream.csv"
        write_stream(paths[condition], recorder.times_s, recorder.samples)
    lines = {}
    for condition, assist in (("unassisted", "none"), ("intent", "intent")):
        args = ["--task", "post_in", "--assist", assist, "--device", "replay", "--stream", str(paths[condition])]
        assert teleop(*args, "--seed", "5") == 0
        lines[condition] = capsys.readouterr().out

    def path_m(text: str) -> float:
        return float(text.split("master path ")[1].split(" m")[0])

    assert "terminated; success" in lines["unassisted"] and "terminated; success" in lines["intent"]
    assert path_m(lines["intent"]) < 0.6 * path_m(lines["unassisted"])


def test_recordings_train_the_intent_model(streams, tmp_path, capsys):
    record = tmp_path / "lab"
    for (task, seed), stream in sorted(streams.items()):
        args = ["--task", task, "--assist", "none", "--device", "replay", "--stream", str(stream), "--seed", str(seed)]
        assert teleop(*args, "--record", str(record), "--operator", "bob") == 0
    assert len(read_manifest(record)) == 4
    model_path = tmp_path / "model.pt"
    assert main(["intent", "train", "--data", str(record), "--epochs", "2", "--threads", "1", "--quiet",
                 "--out", str(model_path)]) == 0  # fmt: skip
    model = IntentModel.load(model_path)
    assert tuple(model.label_map.names) == ("post_in", "place_floor")


def _stream_device(path: Path) -> StreamDevice:
    return StreamDevice(*read_stream(path))


def test_an_interrupted_trial_is_kept_as_partial_and_nothing_written_is_lost(streams, tmp_path):
    record = tmp_path / "lab"
    config = TeleopConfig(task="place_floor", assist="intent", seed=2, fidelity="fast")
    with TeleopSession(config, _stream_device(streams["place_floor", 2]), sinks=(TrialRecorder(record, operator="cy"),)) as session:  # fmt: skip
        first = session.run_trial()
        assert first.success and not first.partial
        before = (record / "task2_cy_trial01.csv").read_bytes()
        steps = [0]

        def window_open() -> bool:  # the window closes after 50 steps
            steps[0] += 1
            return steps[0] < 50

        cut = session.run_trial(between=window_open)
    assert (cut.reason, cut.partial, cut.success) == ("interrupted", True, False)
    rows = {row["file"]: row for row in read_manifest(record)}
    assert rows["task2_cy_trial01.csv"]["partial"] == "False"
    assert rows["task2_cy_trial02.csv"]["partial"] == "True"
    assert (record / "task2_cy_trial01.csv").read_bytes() == before
    partial = np.loadtxt(record / "task2_cy_trial02.csv", delimiter=",", skiprows=1)
    assert partial.shape == (51, 25)  # the start frame and 50 steps
    assert int(rows["task2_cy_trial02.csv"]["seed"]) == 3  # trial 2 runs seed + 1


class _CtrlC:
    """A device whose person presses Ctrl-C after ``steps`` polls."""

    name = "ctrl-c"

    def __init__(self, steps: int) -> None:
        self.steps = steps

    def poll(self, time_s: float) -> MasterSample:
        self.steps -= 1
        if self.steps < 0:
            raise KeyboardInterrupt
        return MasterSample.resting()

    def feedback(self, wrench_master: np.ndarray) -> None:
        pass

    def close(self) -> None:
        pass


def test_ctrl_c_keeps_the_open_trial_as_partial_and_is_raised_again(tmp_path):
    record = tmp_path / "lab"
    config = TeleopConfig(task="post_in", assist="none", fidelity="fast")
    session = TeleopSession(config, _CtrlC(30), sinks=(TrialRecorder(record, operator="dee"),))
    with session, pytest.raises(KeyboardInterrupt):
        session.run_trial()
    (row,) = read_manifest(record)
    assert (row["partial"], row["success"]) == ("True", "False")
    assert np.loadtxt(record / row["file"], delimiter=",", skiprows=1).shape == (31, 25)


def test_the_keys_switch_the_assist_off_and_reset_the_trial(streams):
    config = TeleopConfig(task="place_floor", assist="intent", seed=2, fidelity="fast")
    with TeleopSession(config, _stream_device(streams["place_floor", 2])) as session:
        session.start_trial()
        session.toggle_assist()
        assert not session.assist_enabled
        weights = []
        for _ in range(300):  # 3 s: the recogniser is sure of place_floor early, the assist stays off
            assert session.step() is None
            weights.append(session.display_state().assist_weight)
        assert max(weights) == 0.0
        session.toggle_assist()
        for _ in range(100):
            session.step()
        assert session.display_state().assist_weight > 0.0  # on again, it engages
        session.request_reset()
        assert session.step() == "reset"
        result = session.finish_trial("reset")
    assert result.partial and not result.success


def test_the_pacer_holds_ticks_to_the_wall_clock_and_counts_late_ones():
    now = [0.0]
    slept = []

    def sleep(seconds: float) -> None:
        slept.append(seconds)
        now[0] += seconds

    pacer = RealTimePacer(0.01, clock=lambda: now[0], sleep=sleep)
    pacer.wait()  # tick 0 is due at once
    now[0] += 0.004  # the tick's work
    pacer.wait()  # tick 1 is due at 10 ms
    assert slept == [pytest.approx(0.006)]
    now[0] += 0.025  # a slow tick: 25 ms
    pacer.wait()  # due at 20 ms, now at 35 ms: late by more than a step, run at once
    assert pacer.timing.late_ticks == 1 and len(slept) == 1
    pacer.wait()  # due at 30 ms: still behind, caught up without a tick dropped
    assert pacer.timing.late_ticks == 1 and len(slept) == 1


def _display(session: TeleopSession, **changes):
    from dataclasses import replace

    return replace(session.display_state(), **changes)


def test_the_overlay_shows_the_recogniser_the_assist_the_master_and_the_force(streams):
    config = TeleopConfig(task="place_floor", assist="intent", seed=2, fidelity="fast")
    with TeleopSession(config, _stream_device(streams["place_floor", 2])) as session:
        session.start_trial()
        state = session.display_state()
        names = state.task_names
        unsure = np.full(len(names), 1.0 / len(names))
        unsure[names.index("grasp_sensor")] = 0.3
        texts = overlay_texts(_display(session, probabilities=unsure / unsure.sum()), keys="F8 F10")
        corners = {text[1]: text for text in texts}
        recogniser = corners[int(mujoco.mjtGridPos.mjGRID_TOPLEFT)]
        assert recogniser[2].splitlines()[1] == "grasp_sensor"  # the most probable first
        assert recogniser[3].splitlines()[0] == "not sure"
        sure = np.zeros(len(names))
        sure[names.index("place_floor")] = 1.0
        texts = overlay_texts(_display(session, probabilities=sure, assist_task="place_floor", assist_weight=0.5))
        corners = {text[1]: text for text in texts}
        assert corners[int(mujoco.mjtGridPos.mjGRID_TOPLEFT)][3].splitlines()[0] == "place_floor"
        assert corners[int(mujoco.mjtGridPos.mjGRID_TOPRIGHT)][3].splitlines() == ["intent on", "0.50", "place_floor"]
        master = corners[int(mujoco.mjtGridPos.mjGRID_BOTTOMLEFT)]
        assert "clutch" in master[2] and "dead-man" in master[2] and "coupled" in master[3]
        wrench = np.array([0.0, 3.0, -4.0, 0.0, 0.0, 0.0])
        texts = overlay_texts(_display(session, feedback_wrench=wrench))
        assert "5.0 N" in {text[1]: text for text in texts}[int(mujoco.mjtGridPos.mjGRID_BOTTOMRIGHT)][3]
        scene = mujoco.MjvScene(session.core.physics.model, maxgeom=10)
        assert draw_feedback_arrow(scene, _display(session, feedback_wrench=wrench))
        assert scene.ngeom == 1 and scene.geoms[0].type == mujoco.mjtGeom.mjGEOM_ARROW
        # The arrow runs from the TCP along the force, 1 cm per newton.
        assert scene.geoms[0].size[2] == pytest.approx(5.0 * ARROW_M_PER_N, rel=1e-6)
        np.testing.assert_allclose(scene.geoms[0].pos, state.tcp_position_world_m, atol=1e-9)
        np.testing.assert_allclose(np.reshape(scene.geoms[0].mat, (3, 3))[:, 2], [0.0, 0.6, -0.8], atol=1e-6)
        assert not draw_feedback_arrow(scene, _display(session, feedback_wrench=np.zeros(6)))
        assert scene.ngeom == 0


def test_bad_input_is_one_clear_line(streams, tmp_path, capsys):
    stream = str(streams["post_in", 2])
    replay = ["--device", "replay", "--stream", stream]
    with pytest.raises(SystemExit):
        teleop("--task", "sequence", *replay)
    assert "invalid choice" in capsys.readouterr().err
    for args, message in (
        (["--task", "post_in", "--device", "replay"], "needs --stream FILE"),
        (["--task", "post_in", *replay, "--operator", "a b"], "operator name 'a b'"),
        (["--task", "post_in", "--device", "keyboard"], "drop --headless"),
        (["--task", "post_in", "--device", "replay", "--stream", str(tmp_path / "none.csv")], "no such stream file"),
    ):
        with pytest.raises(SystemExit) as exit_info:
            teleop(*args)
        assert exit_info.value.code == 2
        error = capsys.readouterr().err.strip()
        assert message in error and len(error.splitlines()) == 1
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "manifest.csv").write_text("not,a,manifest\n1,2,3\n")
    with pytest.raises(SystemExit):
        teleop("--task", "post_in", *replay, "--record", str(broken))
    assert "is not a glovebox manifest" in capsys.readouterr().err
    assert (broken / "manifest.csv").read_text() == "not,a,manifest\n1,2,3\n"
    with pytest.raises(ConfigurationError, match="unknown assist"):
        TeleopConfig(task="post_in", assist="autopilot")


def test_the_command_line_knows_the_bridges_port():
    from agents.cli.teleop_commands import DEFAULT_UDP_PORT
    from glovebox_env.devices.udp import DEFAULT_PORT

    assert DEFAULT_UDP_PORT == DEFAULT_PORT


@pytest.mark.skipif(importlib.util.find_spec("minari") is None, reason="the minari extra is not installed")
def test_trials_are_kept_as_a_minari_dataset(streams, tmp_path, monkeypatch):
    import minari

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    stream = str(streams["place_floor", 2])
    args = ["--task", "place_floor", "--assist", "none", "--device", "replay", "--stream", stream, "--seed", "2"]
    assert teleop(*args, "--record-minari", "glovebox/place_floor-test-v0", "--operator", "eve") == 0
    dataset = minari.load_dataset("glovebox/place_floor-test-v0")
    (episode,) = list(dataset.iterate_episodes())
    assert episode.terminations[-1] and not episode.truncations[-1]
    steps = len(episode.actions)
    assert episode.observations["joint_state"].shape == (steps + 1, 24)
    assert episode.actions.shape == (steps, 9)
    with pytest.raises(SystemExit):  # the same name again is refused before a trial is spent
        teleop(*args, "--record-minari", "glovebox/place_floor-test-v0")


XVFB = shutil.which("Xvfb")


@pytest.mark.integration
@pytest.mark.skipif(XVFB is None, reason="Xvfb is not installed (Debian package xvfb): no virtual display")
def test_the_viewer_opens_with_the_overlay_under_xvfb(streams, tmp_path):
    display = f":{90 + os.getpid() % 9}"
    server = subprocess.Popen([XVFB, display, "-screen", "0", "1280x800x24"], stderr=subprocess.DEVNULL)
    try:
        time.sleep(1.0)
        shot = tmp_path / "viewer.png"
        environment = {**os.environ, "DISPLAY": display, "MUJOCO_GL": "glfw"}
        # A child process: the viewer's GL context must not live in the test process.
        command = [sys.executable, "-m", "agents.cli.main", "teleop", "--task", "place_floor", "--fidelity", "fast"]
        command += ["--device", "replay", "--stream", str(streams["place_floor", 2]), "--seed", "2"]
        completed = subprocess.run(
            [*command, "--screenshot", str(shot)],
            env=environment,
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=240,
        )
    finally:
        server.terminate()
        server.wait(timeout=10)
    assert completed.returncode == 0, completed.stderr[-2000:]
    from PIL import Image

    pixels = np.asarray(Image.open(shot).convert("RGB"), dtype=float)
    assert pixels.std() > 20.0  # not blank: the scene is drawn
    # The overlay's text (near-white) in the top-left corner, where the recogniser's block is.
    corner = pixels[:100, :250]
    assert (corner.min(axis=2) > 200).sum() > 200


@pytest.mark.integration
def test_a_haptic_masters_stream_over_udp_gives_the_same_trial_as_in_process(tmp_path):
    """The bridge on loopback, in sync mode, against the same pose stream fed in-process: the same recording."""
    import runpy
    import threading

    from glovebox_env.devices.udp import UdpDevice

    times, samples = simulated_stream(task="post_in", seed=2, kind="pose", **FAST)
    path = tmp_path / "master.stream.csv"
    write_stream(path, times, samples)
    config = TeleopConfig(task="post_in", assist="none", seed=2, fidelity="fast")
    with TeleopSession(config, _stream_device(path), sinks=(TrialRecorder(tmp_path / "a", operator="lab"),)) as session:
        in_process = session.run_trial()
    client = runpy.run_path(str(ROOT / "examples" / "udp_replay_client.py"))["main"]
    exits: list[int] = []
    device = UdpDevice(port=0, sync=True)
    arguments = [str(path), "--port", str(device.address[1]), "--speed", "20", "--first-sequence", "1"]
    sender = threading.Thread(target=lambda: exits.append(client(arguments)), daemon=True)
    with TeleopSession(config, device, sinks=(TrialRecorder(tmp_path / "b", operator="lab"),)) as session:
        sender.start()
        over_udp = session.run_trial()
        counters = device.counters
    sender.join(timeout=60)
    assert exits == [0] and counters["accepted"] == counters["received"] == len(samples)
    assert in_process.success and in_process.reason == "terminated"
    assert (over_udp.success, over_udp.duration_s, over_udp.master_path_m) == (
        in_process.success,
        in_process.duration_s,
        in_process.master_path_m,
    )
    name = "task1_lab_trial01.csv"
    assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_without_a_display_the_viewer_is_one_clear_line(streams, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    if not sys.platform.startswith("linux"):
        pytest.skip("the display check is Linux's (X11 or Wayland)")
    stream = str(streams["post_in", 2])
    with pytest.raises(SystemExit) as exit_info:
        main(["teleop", "--task", "post_in", "--fidelity", "fast", "--device", "replay", "--stream", stream])
    assert exit_info.value.code == 2
    error = capsys.readouterr().err.strip()
    assert "the viewer needs a display" in error and len(error.splitlines()) == 1


def test_every_trial_replays_the_stream_from_its_start(streams, tmp_path):
    """A stream shorter than the task ends each trial the same way, not just the first."""
    times, samples = read_stream(streams["post_in", 2])
    device = StreamDevice(times[:300], samples[:300])  # 3 s of the person, then the hand still
    config = TeleopConfig(task="post_in", assist="none", seed=2, fidelity="fast")
    with TeleopSession(config, device, sinks=(TrialRecorder(tmp_path, operator="fay"),)) as session:
        first, second = session.run_trial(), session.run_trial()
    assert first.reason == second.reason == "stream ended"
    assert first.duration_s == pytest.approx(3.0 + 1.0, abs=0.02)  # the stream, then STREAM_TAIL_S
    assert second.duration_s == first.duration_s
    assert [row["file"] for row in read_manifest(tmp_path)] == ["task1_fay_trial01.csv", "task1_fay_trial02.csv"]


def test_a_reset_before_the_first_step_keeps_no_empty_trial(streams, tmp_path):
    config = TeleopConfig(task="post_in", assist="none", seed=2, fidelity="fast")
    with TeleopSession(config, _stream_device(streams["post_in", 2]), sinks=(TrialRecorder(tmp_path, operator="gil"),)) as session:  # fmt: skip
        session.start_trial()
        session.request_reset()  # F10 twice: the new trial is reset before it moved
        assert session.step() == "reset"
        result = session.finish_trial("reset")
    assert result.file is None and read_manifest(tmp_path) == []


class _Failing(_CtrlC):
    """A device that breaks (unplugged, a driver crash) after ``steps`` polls."""

    def poll(self, time_s: float) -> MasterSample:
        self.steps -= 1
        if self.steps < 0:
            raise OSError("the device went away")
        return MasterSample.resting()


def test_an_error_mid_trial_keeps_the_trial_as_partial_and_is_raised_again(tmp_path):
    config = TeleopConfig(task="post_in", assist="intent", fidelity="fast")
    session = TeleopSession(config, _Failing(40), sinks=(TrialRecorder(tmp_path, operator="hal"),))
    with session, pytest.raises(OSError, match="went away"):
        session.run_trial()
    assert session.last_result is not None and session.last_result.partial
    (row,) = read_manifest(tmp_path)
    assert row["partial"] == "True"
    assert np.loadtxt(tmp_path / row["file"], delimiter=",", skiprows=1).shape == (41, 25)


def test_the_viewers_keys_reach_the_session_and_the_keyboard(streams):
    from agents.teleop.viewer import key_router
    from glovebox_env.devices.keyboard import ASSIST_TOGGLE_KEY, RESET_KEY, KeyboardDevice

    now = [0.0]
    keyboard = KeyboardDevice(clock=lambda: now[0])
    config = TeleopConfig(task="place_floor", assist="intent", seed=2, fidelity="fast")
    with TeleopSession(config, keyboard) as session:
        session.start_trial()
        on_key = key_router(session)
        on_key(ASSIST_TOGGLE_KEY)  # from the viewer's thread: applied at the next step
        assert not session.assist_enabled
        session.step()
        assert session._switch is not None and not session._switch.enabled
        on_key(ord("D"))  # the keyboard's: hand right
        assert keyboard.poll(0.0).motion[0] > 0.0
        session.step()
        assert session.episode is not None and session.episode.action[0] > 0.0
        on_key(RESET_KEY)
        assert session.step() == "reset"
