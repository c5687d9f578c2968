"""``--backend ray`` writes what ``local`` writes, byte for byte, and survives a killed worker and Ctrl-C.

The tests start a local Ray instance of 2 CPUs themselves and shut it down after; without the
``[ray]`` extra they skip, saying so.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

ray = pytest.importorskip("ray", reason="the [ray] extra is not installed (pip install 'glovebox[ray]')")
psutil = pytest.importorskip("psutil", reason="psutil (installed with Ray) finds the Ray workers to kill")

from agents.cli.main import main  # noqa: E402
from glovebox_env.datasets.generation import generate, run_trial, trial_specs  # noqa: E402
from glovebox_env.datasets.manifest import read_manifest  # noqa: E402
from scaleout import Backend, JobsFailedError, run_jobs  # noqa: E402

pytestmark = pytest.mark.integration

#: A small generation: data 3, one trial of each persona, at the fast fidelity.
GENERATION = {"preset": "data3", "trials": 1, "seed": 21, "fidelity": "fast"}
TRIALS = len(trial_specs(**GENERATION))
#: Ray names a worker process after the task it is running.
JOB_PROCESS = "ray::_ray_job"


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    # The workers import the tests' helpers (jobs of the runner's own tests) as the driver does.
    tests = str(Path(__file__).resolve().parent)
    path = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = tests if not path else f"{tests}{os.pathsep}{path}"
    try:
        ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    finally:
        if path is None:
            del os.environ["PYTHONPATH"]
        else:
            os.environ["PYTHONPATH"] = path
    yield
    ray.shutdown()


@pytest.fixture(scope="module")
def local_generation(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("local")
    generate(out=out, workers=2, progress=False, **GENERATION)
    return out


def _files(folder: Path) -> dict[str, bytes]:
    return {path.name: path.read_bytes() for path in sorted(folder.iterdir()) if path.is_file()}


def _busy_job_workers() -> list[psutil.Process]:
    """This test's Ray workers running a job now (Ray's processes descend from the process that started it)."""
    found = []
    for process in psutil.Process().children(recursive=True):
        try:
            cmdline = process.cmdline()
        except psutil.Error:  # ended meanwhile
            continue
        if cmdline and cmdline[0] == JOB_PROCESS:
            found.append(process)
    return found


def test_generate_on_ray_writes_the_local_files_byte_for_byte(local_generation, tmp_path):
    rows = generate(out=tmp_path, workers=2, backend="ray", progress=False, **GENERATION)
    assert len(rows) == TRIALS
    assert _files(tmp_path) == _files(local_generation)


def test_a_worker_killed_mid_trial_is_retried_and_nothing_is_lost_or_duplicated(local_generation, tmp_path):
    killed: list[int] = []
    errors: list[BaseException] = []

    def driver() -> None:
        try:
            generate(out=tmp_path, workers=2, backend="ray", progress=False, **GENERATION)
        except BaseException as error:
            errors.append(error)

    thread = threading.Thread(target=driver)
    thread.start()
    deadline = time.monotonic() + 60.0
    while not killed and thread.is_alive() and time.monotonic() < deadline:
        for process in _busy_job_workers():  # a worker is titled after its task only while it runs one
            process.kill()
            killed.append(process.pid)
            break
        time.sleep(0.2)
    thread.join(timeout=300)
    assert killed, "no Ray worker was seen running a trial"
    assert not thread.is_alive() and errors == []
    # Every trial once, each file and the manifest byte for byte as the run without a kill wrote them.
    assert _files(tmp_path) == _files(local_generation)


def test_failed_trials_on_ray_are_summarised_and_the_others_kept(tmp_path):
    specs = trial_specs("data3", trials=1, seed=21, fidelity="fast", variability="low")[:2]
    broken = dataclasses.replace(specs[1], task="no_such_task")
    finished: dict[int, object] = {}
    with pytest.raises(JobsFailedError) as caught:
        run_jobs(
            run_trial,
            [specs[0], broken],
            finished.__setitem__,
            backend=Backend("ray"),
            progress=False,
            describe=lambda spec: f"trial {spec.task}",
        )
    assert list(finished) == [0]
    (failure,) = caught.value.failures
    assert failure.index == 1 and failure.job == "trial no_such_task" and "no_such_task" in failure.error


def test_evaluate_on_ray_writes_the_local_episodes_csv(tmp_path):
    study = ["evaluate", "--tasks", "post_in", "--personas", "steady", "--conditions", "unassisted,intent"]
    study += ["--seeds", "1", "--quiet"]
    assert main([*study, "--out", str(tmp_path / "local"), "--workers", "2"]) == 0
    assert main([*study, "--out", str(tmp_path / "ray"), "--workers", "2", "--backend", "ray"]) == 0
    local, on_ray = ((tmp_path / side / "episodes.csv").read_bytes() for side in ("local", "ray"))
    assert on_ray == local and len(local.splitlines()) == 3


def test_ctrl_c_on_ray_leaves_only_complete_files_and_a_rerun_finishes(local_generation, tmp_path):
    command = [sys.executable, "-m", "agents.cli.main", "generate", "--backend", "ray", "--workers", "2", "--quiet"]
    command += [f"--{name}={value}" for name, value in GENERATION.items()] + ["--out", str(tmp_path)]
    child = subprocess.Popen(
        command,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "RAY_ADDRESS": ""},
        # A test runner's worker may ignore SIGINT, and a child would inherit that: restore the default.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.monotonic() + 120.0
    while not (tmp_path / "manifest.csv").exists() and time.monotonic() < deadline and child.poll() is None:
        time.sleep(0.05)
    assert child.poll() is None, f"the run ended before it could be interrupted: {child.stderr.read()}"
    child.send_signal(signal.SIGINT)
    _, errors = child.communicate(timeout=60)
    assert child.returncode == 130 and "glovebox: interrupted; what was written is complete" in errors, errors[-4000:]
    written = read_manifest(tmp_path)
    assert 1 <= len(written) < TRIALS
    assert sorted(path.name for path in tmp_path.iterdir()) == sorted(["manifest.csv", *(r["file"] for r in written)])
    for row in written:  # every file it kept is whole: the same bytes as the uninterrupted run's
        assert (tmp_path / row["file"]).read_bytes() == (local_generation / row["file"]).read_bytes()
    generate(out=tmp_path, workers=2, backend="ray", progress=False, **GENERATION)
    assert _files(tmp_path) == _files(local_generation)


def test_jobs_that_need_two_cpus_each_are_scheduled_on_a_two_cpu_instance():
    import math

    results: dict[int, float] = {}
    run_jobs(math.sqrt, [1.0, 4.0, 9.0], results.__setitem__, backend=Backend("ray", cpus_per_job=2), progress=False)
    assert results == {0: 1.0, 1: 2.0, 2: 3.0}


def test_a_result_that_will_not_travel_back_from_ray_fails_its_own_job_with_a_plain_message():
    from helpers import result_that_will_not_travel

    results: dict[int, object] = {}
    with pytest.raises(JobsFailedError) as caught:
        run_jobs(result_that_will_not_travel, [1.0, -1.0, -2.0, 2.0], results.__setitem__,
                 backend=Backend("ray", workers=2), progress=False)  # fmt: skip
    assert results == {0: 1.0, 3: 2.0}
    unloadable, unpicklable = caught.value.failures
    assert (unloadable.index, unloadable.where) == (1, "driver")
    assert unloadable.error == "its result would not unpickle here: RuntimeError: refused to load"
    assert (unpicklable.index, unpicklable.where) == (2, "worker")
    assert unpicklable.error.startswith("its result would not pickle: TypeError: cannot pickle")


def test_a_job_that_calls_sys_exit_on_ray_fails_alone():
    from helpers import exit_if_negative

    results: dict[int, float] = {}
    with pytest.raises(JobsFailedError) as caught:
        run_jobs(
            exit_if_negative, [1.0, -2.0, 3.0], results.__setitem__, backend=Backend("ray", workers=2), progress=False
        )
    assert results == {0: 1.0, 2: 3.0}
    assert [(failure.index, failure.error) for failure in caught.value.failures] == [(1, "SystemExit: -2")]


def test_a_run_stopped_on_a_cluster_it_joined_cancels_its_jobs_before_it_returns():
    from helpers import sleep_or_die

    def stop(index: int, _: float) -> None:
        raise KeyboardInterrupt  # Ctrl-C as the first result arrives

    started = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        # One quick job, then jobs that would hold both CPUs for a minute.
        run_jobs(sleep_or_die, [0.1] + [60.0] * 5, stop, backend=Backend("ray", workers=2), progress=False)
    assert time.monotonic() - started < 40.0  # the long jobs were cancelled, not waited for
    deadline = time.monotonic() + 20.0
    while ray.available_resources().get("CPU", 0.0) < 2.0 and time.monotonic() < deadline:
        time.sleep(0.1)
    assert ray.available_resources().get("CPU", 0.0) == 2.0  # the cluster is free for the next run
