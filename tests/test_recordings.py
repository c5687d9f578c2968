"""Loading recordings back: the generated layout, CSV folders, ROS 1 / ROS 2 bags, bad files."""

import numpy as np
import pytest
from recording_files import write_bag, write_csv

from glovebox_env.datasets.generation import generate
from glovebox_env.sim.physics import JOINT_STATE_CHANNELS
from intent.recording import JOINT_CHANNELS, RecordingError, group_from_name, label_from_name
from intent.recordings import load_recordings

T = 250


def _signals(seed=0):
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.normal(0, 0.01, size=(T, 24)), axis=0)


def test_the_channel_layout_is_the_one_the_env_records():
    assert JOINT_CHANNELS == JOINT_STATE_CHANNELS


@pytest.mark.integration
def test_generated_folders_load_with_labels_and_groups(tmp_path):
    generate(preset="data3", out=tmp_path, trials=1, seed=4, progress=False)
    recordings = load_recordings(tmp_path)
    assert len(recordings) == 6
    assert {r.label for r in recordings} == {7} and len({r.group for r in recordings}) == 6
    assert all(r.data.shape[1] == 24 and r.data.dtype == np.float32 for r in recordings)


@pytest.mark.parametrize(
    ("name", "group"),
    [
        ("task3_trial02.csv", "trial02"),
        ("task7_shaky_trial01.csv", "shaky"),
        ("task2_alice.csv", "alice"),
        ("Task4-Trial5.bag", "trial05"),
        ("task1.csv", "task1"),
    ],
)
def test_the_group_comes_from_the_name(name, group):
    assert group_from_name(name) == group


def test_csv_folder_is_labelled_by_file_name_and_resampled_to_100_hz(tmp_path):
    write_csv(tmp_path / "task3_trial01.csv", _signals(1))
    write_csv(tmp_path / "task5_trial01.csv", _signals(2)[::2], time_step=0.02)  # recorded at 50 Hz
    first, second = load_recordings(tmp_path)
    assert (first.label, second.label) == (3, 5)
    np.testing.assert_allclose(first.data, _signals(1), atol=1e-6)
    assert second.data.shape[0] == 2 * (T // 2) - 1  # 0.02 s steps re-gridded at 0.01 s


@pytest.mark.parametrize("ros1", [True, False])
def test_a_ros_bag_loads_to_the_same_array(tmp_path, ros1):
    data = _signals(3)
    path = tmp_path / ("task4_block02.bag" if ros1 else "task4_block02")
    write_bag(path, data, ros1=ros1)
    (recording,) = load_recordings(path)
    assert recording.label == 4
    np.testing.assert_allclose(recording.data, data, atol=1e-5)


def test_bag_errors_name_the_problem(tmp_path):
    write_bag(tmp_path / "task2_a", _signals()[:5], ros1=False, topic="/other")
    with pytest.raises(RecordingError, match=r"no topic '/joint_states'; topics in the bag: \['/other'\]"):
        load_recordings(tmp_path / "task2_a")
    write_bag(tmp_path / "task2_b", _signals()[:5], ros1=False, joint_names=[f"j{i}" for i in range(8)])
    with pytest.raises(RecordingError, match="no joint 'joint_1'"):
        load_recordings(tmp_path / "task2_b")


def test_corrupt_or_misnamed_csv_files_raise_clear_errors(tmp_path):
    write_csv(tmp_path / "trial01.csv", _signals())
    with pytest.raises(RecordingError, match=r"cannot tell the task label from the name 'trial01\.csv'"):
        load_recordings(tmp_path)
    (tmp_path / "trial01.csv").unlink()
    write_csv(tmp_path / "task1_x.csv", _signals()[:, :20], channels=JOINT_CHANNELS[:20])
    with pytest.raises(RecordingError, match="missing channels"):
        load_recordings(tmp_path)
    (tmp_path / "task1_x.csv").write_text("time_s," + ",".join(JOINT_CHANNELS) + "\n0.0," + ",".join(["x"] * 24) + "\n")
    with pytest.raises(RecordingError, match=r"task1_x.csv:2: not a number"):
        load_recordings(tmp_path)
    with pytest.raises(RecordingError, match="no such file"):
        load_recordings(tmp_path / "missing")
    assert label_from_name("TASK7_steady_trial01.csv") == 7


def test_gaps_and_time_stamps_not_in_seconds_are_refused_not_closed_up(tmp_path):
    data = _signals(4)
    time = np.arange(T) * 0.01
    time[150:] += 1000.0  # the recording stopped for 1000 s
    header = "time_s," + ",".join(JOINT_CHANNELS)
    np.savetxt(tmp_path / "task2_gap.csv", np.column_stack((time, data)), delimiter=",", header=header, comments="")
    with pytest.raises(
        RecordingError, match=r"task2_gap\.csv: 1000.* s between the samples 1\.49 s and 1001\.5 s into the recording"
    ):
        load_recordings(tmp_path / "task2_gap.csv")
    write_csv(tmp_path / "task2_ms.csv", data, time_step=10.0)  # milliseconds
    with pytest.raises(RecordingError, match="time stamps not in seconds"):
        load_recordings(tmp_path / "task2_ms.csv")
    # A few dropped samples are bridged onto the 100 Hz grid, the others kept as they are.
    kept = np.delete(np.arange(T), [100, 101, 102])
    np.savetxt(
        tmp_path / "task2_drop.csv",
        np.column_stack((np.arange(T)[kept] * 0.01, data[kept])),
        delimiter=",",
        header=header,
        comments="",
        fmt="%.9f",
    )
    (recording,) = load_recordings(tmp_path / "task2_drop.csv")
    assert recording.data.shape == (T, 24)
    np.testing.assert_allclose(recording.data[kept], data[kept], atol=1e-6)
    bridged = data[99] + (data[103] - data[99]) * np.arange(1, 4)[:, None] / 4  # on the line from 99 to 103
    np.testing.assert_allclose(recording.data[100:103], bridged, atol=1e-5)
    # Timing jitter on the grid keeps the samples as they are.
    jittered = np.arange(T) * 0.01 + np.random.default_rng(0).uniform(-2e-4, 2e-4, T)
    np.savetxt(tmp_path / "task2_jit.csv", np.column_stack((jittered, data)), delimiter=",", header=header, comments="")
    np.testing.assert_allclose(load_recordings(tmp_path / "task2_jit.csv")[0].data, data, atol=1e-6)


def test_csv_text_details_a_user_may_meet(tmp_path):
    path = tmp_path / "task3_a.csv"
    write_csv(path, _signals(5))
    text = path.read_text()
    path.write_text("\ufeff" + text + "\n\n")  # a byte-order mark, blank lines at the end
    (recording,) = load_recordings(path)
    np.testing.assert_allclose(recording.data, _signals(5), atol=1e-6)
    lines = text.splitlines()
    path.write_text("\n".join([lines[0], lines[1], "", *lines[2:]]) + "\n")
    with pytest.raises(RecordingError, match=r"task3_a\.csv:3: a blank line before more samples"):
        load_recordings(path)
    path.write_text(lines[0] + ",joint_1_position\n" + "\n".join(line + ",9" for line in lines[1:]) + "\n")
    with pytest.raises(RecordingError, match=r"columns \['joint_1_position'\] appear more than once"):
        load_recordings(path)
    folder = tmp_path / "upper"
    folder.mkdir()
    write_csv(folder / "task4_b.CSV", _signals(6))  # as some recorders name them
    assert [recording.label for recording in load_recordings(folder)] == [4]
    path.write_bytes(b"time_s,\xff\xfe\n")
    with pytest.raises(RecordingError, match=r"task3_a\.csv: not UTF-8 text"):
        load_recordings(path)


@pytest.mark.integration
def test_a_damaged_manifest_names_its_line(tmp_path):
    generate(preset="data3", out=tmp_path, trials=1, seed=4, progress=False)
    manifest = tmp_path / "manifest.csv"
    lines = manifest.read_text().splitlines()
    fields = lines[2].split(",")
    fields[1] = "x"
    manifest.write_text("\n".join([*lines[:2], ",".join(fields), *lines[3:]]) + "\n")
    with pytest.raises(RecordingError, match=r"manifest\.csv, line 3: label 'x' is not an integer"):
        load_recordings(tmp_path)
    manifest.write_text("\n".join([*lines[:2], ",".join(fields[:3])]) + "\n")
    with pytest.raises(RecordingError, match=r"manifest\.csv, line 3: 3 fields for 12 columns"):
        load_recordings(tmp_path)
