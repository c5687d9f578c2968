"""The job runner: every job's result reaches the driver, failures are named, files travel by value."""

from __future__ import annotations

import math
import multiprocessing
import os
import signal
import sys
import threading
import time

import pytest
from helpers import die_when_marked, exit_if_negative, result_that_will_not_travel, sleep_or_die

from agents.cli.main import main
from scaleout import Backend, FileBundle, JobsFailedError, run_jobs
from scaleout.runner import BackendUnavailableError, import_ray


def _collect(jobs, **kwargs) -> dict[int, float]:
    results: dict[int, float] = {}
    run_jobs(math.sqrt, jobs, results.__setitem__, progress=False, **kwargs)
    return results


@pytest.mark.parametrize("workers", [1, 2])
def test_every_result_reaches_the_driver_under_its_job_index(workers):
    jobs = [float(n * n) for n in range(7)]
    assert _collect(jobs, backend=Backend(workers=workers)) == {n: float(n) for n in range(7)}


@pytest.mark.parametrize("workers", [1, 2])
def test_a_failing_job_is_named_and_the_others_still_finish(workers):
    results: dict[int, float] = {}
    with pytest.raises(JobsFailedError) as caught:
        run_jobs(
            math.sqrt,
            [4.0, -1.0, 9.0, -4.0],
            results.__setitem__,
            backend=Backend(workers=workers),
            progress=False,
            describe=lambda value: f"sqrt of {value}",
        )
    assert results == {0: 2.0, 2: 3.0}
    failures = caught.value.failures
    assert [failure.index for failure in failures] == [1, 3]
    assert failures[0].job == "sqrt of -1.0" and failures[0].error == "ValueError: math domain error"
    assert str(caught.value).startswith("2 of 4 jobs failed:\n  sqrt of -1.0: ValueError: math domain error")


@pytest.mark.parametrize("workers", [1, 2])
def test_a_job_that_calls_sys_exit_fails_alone_and_the_command_goes_on(workers):
    results: dict[int, float] = {}
    with pytest.raises(JobsFailedError) as caught:
        run_jobs(
            exit_if_negative, [1.0, -2.0, 3.0], results.__setitem__, backend=Backend(workers=workers), progress=False
        )
    assert results == {0: 1.0, 2: 3.0}
    assert [(failure.index, failure.error) for failure in caught.value.failures] == [(1, "SystemExit: -2")]


def test_one_local_worker_sets_up_once_before_its_first_job():
    calls: list[str] = []

    def job(value: int) -> int:
        calls.append(f"job {value}")
        return value

    run_jobs(job, [1, 2], lambda *_: None, setup=lambda tag: calls.append(tag), setup_args=("setup",), progress=False)
    assert calls == ["setup", "job 1", "job 2"]


def test_ctrl_c_in_the_driver_stops_the_worker_pool():
    def interrupted(index: int, value: float) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_jobs(math.sqrt, [1.0] * 20, interrupted, backend=Backend(workers=2), progress=False)


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"name": "dask"}, "unknown backend 'dask'"),
        ({"workers": 0}, "workers must be at least 1"),
        ({"address": "10.0.0.1:6379"}, "a Ray address needs --backend ray"),
        ({"name": "ray", "max_retries": -1}, "max_retries must be at least 0"),
    ],
)
def test_bad_backend_settings_are_refused(settings, message):
    with pytest.raises(ValueError, match=message):
        Backend(**settings)


def test_without_ray_the_ray_backend_says_what_to_install(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    with pytest.raises(BackendUnavailableError, match=r"pip install 'glovebox\[ray\]'"):
        import_ray()
    for command in (
        ["generate", "--preset", "data3", "--trials", "1", "--out", str(tmp_path / "g")],
        ["operators", "report", "--variability", "low", "--out", str(tmp_path / "r")],
    ):
        with pytest.raises(SystemExit) as exit_status:
            main([*command, "--backend", "ray"])
        assert exit_status.value.code == 2
        error = capsys.readouterr().err.strip()
        assert error.startswith("glovebox: error: --backend ray needs Ray") and "\n" not in error


def test_a_file_bundle_carries_a_folder_by_value(tmp_path):
    source = tmp_path / "run"
    (source / "checkpoints").mkdir(parents=True)
    (source / "policy.zip").write_bytes(b"\x00weights")
    (source / "settings.json").write_text('{"seed": 3}')
    (source / "checkpoints" / "step_10.zip").write_bytes(b"older")
    bundle = FileBundle.of(source)
    assert [name for name, _ in bundle.files] == ["checkpoints/step_10.zip", "policy.zip", "settings.json"]
    copy = bundle.materialise()
    assert copy != source and FileBundle.of(copy) == bundle and bundle.materialise() == copy
    picked = FileBundle.of(source, only=("settings.json", "policy.zip", "missing.npz"))
    assert [name for name, _ in picked.files] == ["policy.zip", "settings.json"]
    assert picked.digest != bundle.digest


def test_a_file_bundle_of_one_file_materialises_as_that_file(tmp_path):
    model = tmp_path / "model.pt"
    model.write_bytes(b"tensor bytes")
    copy = FileBundle.of(model).materialise()
    assert copy.name == "model.pt" and copy.read_bytes() == b"tensor bytes" and copy.parent != tmp_path
    with pytest.raises(FileNotFoundError, match="no such file or folder"):
        FileBundle.of(tmp_path / "absent.pt")


def test_a_materialised_copy_removed_from_under_its_process_is_written_again(tmp_path):
    import shutil

    model = tmp_path / "model.pt"
    model.write_bytes(b"tensor bytes, again")
    bundle = FileBundle.of(model)
    first = bundle.materialise()
    shutil.rmtree(first.parent.parent)  # a clean-up of the temporary folder took the process's copies
    again = bundle.materialise()
    assert again.read_bytes() == b"tensor bytes, again" and again != first


def test_installing_a_folder_bundle_replaces_the_old_folder_whole(tmp_path):
    target = tmp_path / "out" / "seed0"
    FileBundle((("a.txt", b"first"), ("b.txt", b"first")), is_folder=True).install(target)
    FileBundle((("a.txt", b"second"),), is_folder=True).install(target)
    assert sorted(path.name for path in target.iterdir()) == ["a.txt"]
    assert (target / "a.txt").read_bytes() == b"second"
    assert sorted(path.name for path in target.parent.iterdir()) == ["seed0"]  # no staging left behind


def test_installing_a_folder_bundle_clears_what_a_killed_install_of_it_left(tmp_path):
    target = tmp_path / "out" / "seed0"
    (tmp_path / "out" / ".seed0.0123abcd.tmp" / "checkpoints").mkdir(parents=True)  # staging of a killed install
    (tmp_path / "out" / ".seed1.4567cdef.tmp").mkdir()  # another seed's, left alone
    FileBundle((("a.txt", b"new"),), is_folder=True).install(target)
    assert sorted(path.name for path in target.parent.iterdir()) == [".seed1.4567cdef.tmp", "seed0"]
    assert (target / "a.txt").read_bytes() == b"new"


def test_an_install_killed_between_its_renames_loses_nothing_installed_before(tmp_path):
    out = tmp_path / "out"
    target = out / "seed0"
    FileBundle((("a.txt", b"first"),), is_folder=True).install(target)
    # Killed after moving the old folder aside, before moving the staged one in.
    os.replace(target, out / ".seed0.old")
    (out / ".seed0.89abcdef.tmp").mkdir()
    with pytest.raises(ValueError, match="lies outside"):  # the next install fails before its swap
        FileBundle((("../escape.txt", b"x"),), is_folder=True).install(target)
    assert sorted(path.name for path in out.iterdir()) == ["seed0"]
    assert (target / "a.txt").read_bytes() == b"first"
    os.replace(target, out / ".seed0.old")
    FileBundle((("a.txt", b"second"),), is_folder=True).install(target)
    assert sorted(path.name for path in out.iterdir()) == ["seed0"]
    assert (target / "a.txt").read_bytes() == b"second"


def test_a_bundle_entry_outside_its_folder_is_refused(tmp_path):
    bundle = FileBundle((("../escape.txt", b"x"),), is_folder=True)
    with pytest.raises(ValueError, match="lies outside"):
        bundle.install(tmp_path / "target")
    assert not (tmp_path / "escape.txt").exists()
    assert sorted(path.name for path in tmp_path.iterdir()) == []


def test_jobs_that_always_kill_their_local_worker_fail_after_their_reruns_instead_of_hanging_the_run():
    with pytest.raises(JobsFailedError) as caught:
        run_jobs(os._exit, [3, 3], lambda *_: None, backend=Backend(workers=2, max_retries=1), progress=False)
    assert len(caught.value.failures) == 2
    for failure in caught.value.failures:
        assert failure.error.startswith("BrokenProcessPool") and failure.error.endswith("(its worker died 2 times)")
        assert failure.where == "local worker process"


def test_a_job_that_kills_its_local_worker_fails_alone_and_the_others_finish():
    calls: list[int] = []

    def keep(index: int, value: float) -> None:
        calls.append(index)

    with pytest.raises(JobsFailedError) as caught:
        run_jobs(sleep_or_die, [-1.0] + [0.2] * 5, keep, backend=Backend(workers=2, max_retries=2), progress=False)
    assert [failure.index for failure in caught.value.failures] == [0]
    assert caught.value.failures[0].error.endswith("(its worker died 3 times)")
    assert sorted(calls) == [1, 2, 3, 4, 5]  # each once, though their pools broke under them


def test_only_the_job_whose_worker_died_counts_a_rerun_not_the_one_running_beside_it(tmp_path):
    marker = str(tmp_path / "started")
    results: dict[int, str] = {}
    with pytest.raises(JobsFailedError) as caught:
        # The first job kills its worker once the second has started on the other one.
        run_jobs(die_when_marked, [("die", marker), ("mark", marker)], results.__setitem__,
                 backend=Backend(workers=2, max_retries=0), progress=False)  # fmt: skip
    assert [failure.index for failure in caught.value.failures] == [0]
    assert caught.value.failures[0].error.endswith("(its worker died 1 time)")
    # The death was seen at once: the second job was stopped with the pool, ran again, uncounted.
    assert results == {1: "rerun"}


def test_the_jobs_of_a_killed_local_worker_run_again_on_a_new_pool():
    killed: list[int] = []

    def kill_a_worker() -> None:
        deadline = time.monotonic() + 60.0
        while not killed and time.monotonic() < deadline:
            workers = multiprocessing.active_children()
            if len(workers) == 2:  # the pool is up and busy with the first two sleeps
                time.sleep(0.5)
                os.kill(workers[0].pid, signal.SIGKILL)
                killed.append(workers[0].pid)
            time.sleep(0.05)

    killer = threading.Thread(target=kill_a_worker)
    killer.start()
    calls: list[int] = []
    try:
        run_jobs(
            time.sleep, [1.5] * 4, lambda index, _: calls.append(index), backend=Backend(workers=2), progress=False
        )
    finally:
        killer.join()
    assert killed, "no pool worker appeared to kill"
    assert sorted(calls) == [0, 1, 2, 3]  # every job ran to its end, and reached the driver once


def test_files_written_atomically_get_the_umasks_permissions_not_private_ones(tmp_path):
    from glovebox_env.datasets.manifest import write_atomic

    target = tmp_path / "trial.csv"
    write_atomic(target, lambda stream: stream.write("time_s\n0.0\n"))
    mask = os.umask(0)
    os.umask(mask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~mask
    assert target.read_text() == "time_s\n0.0\n" and sorted(p.name for p in tmp_path.iterdir()) == ["trial.csv"]


def test_a_worker_whose_setup_fails_names_the_setup_error_for_each_of_its_jobs():
    with pytest.raises(JobsFailedError) as caught:
        run_jobs(math.sqrt, [1.0, 4.0], lambda *_: None, backend=Backend(workers=2), setup=math.sqrt,
                 setup_args=(-1.0,), progress=False)  # fmt: skip
    assert [failure.error for failure in caught.value.failures] == ["worker setup: ValueError: math domain error"] * 2


def test_cpus_per_job_must_be_positive():
    with pytest.raises(ValueError, match="cpus_per_job must be at least 1"):
        Backend("ray", cpus_per_job=0)


def test_a_result_that_will_not_travel_back_fails_its_own_job_and_the_pool_goes_on():
    results: dict[int, object] = {}
    with pytest.raises(JobsFailedError) as caught:
        run_jobs(result_that_will_not_travel, [1.0, -1.0, 2.0, -2.0, 3.0], results.__setitem__,
                 backend=Backend(workers=2, max_retries=0), progress=False)  # fmt: skip
    assert results == {0: 1.0, 2: 2.0, 4: 3.0}  # no pool broke: max_retries=0 would have failed them
    unloadable, unpicklable = caught.value.failures
    assert unloadable.index == 1 and unloadable.where == "driver"
    assert unloadable.error == "its result would not unpickle here: RuntimeError: refused to load"
    assert unpicklable.index == 3
    assert unpicklable.error.startswith("its result would not pickle: TypeError: cannot pickle")


def test_a_process_removes_the_bundle_copies_no_process_holds_before_its_first(tmp_path, monkeypatch):
    import fcntl
    import tempfile

    from scaleout import bundles

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    monkeypatch.setattr(bundles, "_MATERIALISED", {})  # as in a process with no copies yet
    monkeypatch.setattr(bundles, "_PROCESS_FOLDER", None)
    monkeypatch.setattr(bundles, "_PROCESS_LOCK", None)
    folders = {
        name: tmp_path / name
        for name in ("glovebox_bundle_123_orphan", "glovebox_bundle_124_held", "glovebox_bundle_125_new",
                     "glovebox_bundle_notapid_x", "glovebox_bundle_99999999999999999999_x")
    }  # fmt: skip
    for folder in folders.values():
        (folder / "inner").mkdir(parents=True)
        (folder / "inner" / "model.pt").write_bytes(b"old")
    for name in folders:
        if name != "glovebox_bundle_125_new":  # changed a minute ago or more
            os.utime(folders[name], (time.time() - 120.0,) * 2)
    held = os.open(folders["glovebox_bundle_124_held"], os.O_RDONLY)
    fcntl.flock(held, fcntl.LOCK_EX)  # as the process using it holds it
    try:
        (tmp_path / "model.pt").write_bytes(b"weights")
        copy = FileBundle.of(tmp_path / "model.pt").materialise()
    finally:
        os.close(held)
    # Removed: the orphan, and the out-of-range id's (the lock decides, not the id).
    assert sorted(name for name, folder in folders.items() if folder.exists()) == [
        "glovebox_bundle_124_held",  # its process runs
        "glovebox_bundle_125_new",  # too fresh to tell: its writer may not have locked it yet
        "glovebox_bundle_notapid_x",  # not a copy's name
    ]
    assert copy.read_bytes() == b"weights"
    own = copy.parent.parent  # this process's folder of copies
    assert own.parent == tmp_path and own.name.startswith(f"glovebox_bundle_{os.getpid()}_")
    # It is held: another process's clean-up leaves it.
    probe = os.open(own, os.O_RDONLY)
    try:
        with pytest.raises(BlockingIOError):
            fcntl.flock(probe, fcntl.LOCK_EX | fcntl.LOCK_NB)
    finally:
        os.close(probe)
    # A second bundle goes into the same folder, under the same lock.
    (tmp_path / "arbiter.json").write_text("{}")
    assert FileBundle.of(tmp_path / "arbiter.json").materialise().parent.parent == own


def test_a_local_pool_hands_its_setup_over_in_a_file_it_removes_after(tmp_path, monkeypatch):
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    with pytest.raises(JobsFailedError) as caught:  # the setup ran in each worker: it raised there
        run_jobs(math.sqrt, [1.0, 4.0, 9.0], lambda *_: None, backend=Backend(workers=2), setup=math.sqrt,
                 setup_args=(-4.0,), progress=False)  # fmt: skip
    assert {failure.error for failure in caught.value.failures} == {"worker setup: ValueError: math domain error"}
    results: dict[int, float] = {}
    run_jobs(math.sqrt, [1.0, 4.0, 9.0], results.__setitem__, backend=Backend(workers=2), setup=math.sqrt,
             setup_args=(4.0,), progress=False)  # fmt: skip
    assert results == {0: 1.0, 1: 2.0, 2: 3.0}
    assert sorted(path.name for path in tmp_path.iterdir()) == []
