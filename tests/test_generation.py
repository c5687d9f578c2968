"""Dataset generation: file layout, manifest, round trip, atomic writes and resuming."""

import csv
import itertools

import numpy as np
import pytest

from agents.cli.main import main
from glovebox_env import ConfigurationError
from glovebox_env.datasets.generation import generate, trial_specs
from glovebox_env.datasets.manifest import MANIFEST_COLUMNS, read_manifest
from glovebox_env.sim.physics import JOINT_STATE_CHANNELS


def _read(path):
    with path.open(newline="") as stream:
        rows = list(csv.reader(stream))
    return rows[0], np.array(rows[1:], dtype=float)


@pytest.mark.integration
def test_data3_writes_a_file_per_operator_trial_with_the_24_channels(tmp_path):
    rows = generate(preset="data3", out=tmp_path, trials=1, seed=3, workers=2, progress=False)
    assert len(rows) == 6 and {row["persona"] for row in rows} == {
        "brisk",
        "cautious",
        "clutch_happy",
        "shaky",
        "steady",
        "stretcher",
    }
    for row in rows:
        header, data = _read(tmp_path / row["file"])
        assert header == ["time_s", *JOINT_STATE_CHANNELS]
        assert row["file"].startswith("task7_") and row["label"] == "7" and row["success"] == "True"
        assert np.all(np.diff(data[:, 0]) > 0) and np.allclose(np.diff(data[:, 0]), 0.01, atol=1e-6)
        assert float(row["duration_s"]) == pytest.approx(data[-1, 0] - data[0, 0], abs=1e-3)
    assert not list(tmp_path.glob(".*.tmp"))


@pytest.mark.integration
def test_data2_splits_the_sequence_into_one_file_per_task(tmp_path):
    rows = generate(preset="data2", out=tmp_path, trials=1, seed=1, progress=False)
    assert [row["file"] for row in rows] == [f"task{label}_trial01.csv" for label in range(1, 7)]
    assert all(row["success"] == "True" for row in rows)
    ends = [_read(tmp_path / row["file"])[1][[0, -1], 0] for row in rows]
    for previous, following in itertools.pairwise(ends):
        assert following[0] == pytest.approx(previous[1] + 0.01, abs=1e-6)  # each starts where the last ended


@pytest.mark.integration
def test_data1_records_the_autonomous_channels(tmp_path):
    rows = generate(preset="data1", out=tmp_path, trials=1, seed=2, progress=False)
    assert len(rows) == 6 and all(row["persona"] == "none" for row in rows)
    header, data = _read(tmp_path / "task1_trial01.csv")
    assert header[:4] == ["time_s", "ee_x", "ee_y", "ee_z"] and "wrist_fz" in header and data.shape[1] == len(header)


@pytest.mark.integration
def test_an_interrupted_run_resumes_without_duplicates(tmp_path, monkeypatch):
    import glovebox_env.datasets.generation as generation

    calls = []
    real = generation.run_trial

    def failing_after_one(spec):
        calls.append(spec)
        if len(calls) == 2:
            raise KeyboardInterrupt  # the run is cut off mid-way
        return real(spec)

    monkeypatch.setattr(generation, "run_trial", failing_after_one)
    with pytest.raises(KeyboardInterrupt):
        generate(preset="data3", out=tmp_path, trials=1, seed=0, progress=False)
    first = read_manifest(tmp_path)
    assert len(first) == 1 and not list(tmp_path.glob(".*.tmp"))
    monkeypatch.setattr(generation, "run_trial", real)
    rows = generate(preset="data3", out=tmp_path, trials=1, seed=0, progress=False)
    assert len(rows) == 6 and len({row["file"] for row in rows}) == 6
    assert first[0] in rows  # the completed trial was kept, not redone


def test_bad_arguments_and_foreign_manifests_are_rejected(tmp_path):
    with pytest.raises(ConfigurationError, match="unknown preset 'data9'"):
        trial_specs("data9", trials=1, seed=0)
    with pytest.raises(ConfigurationError, match="trials must be at least 1"):
        trial_specs("data2", trials=0, seed=0)
    (tmp_path / "manifest.csv").write_text("name,value\na,1\n")
    with pytest.raises(ConfigurationError, match="not a glovebox manifest"):
        read_manifest(tmp_path)
    assert MANIFEST_COLUMNS[0] == "file"


@pytest.mark.integration
def test_cli_generate(tmp_path, capsys):
    assert main(["generate", "--preset", "data1", "--out", str(tmp_path), "--trials", "1", "--quiet"]) == 0
    assert "6 files in" in capsys.readouterr().out
    fast = tmp_path / "fast"
    command = ["generate", "--preset", "data1", "--out", str(fast), "--trials", "1", "--fidelity", "fast", "--quiet"]
    assert main(command) == 0
    assert {row["fidelity"] for row in read_manifest(fast)} == {"fast"}
    with pytest.raises(SystemExit):  # argparse names the choices
        main(["generate", "--preset", "data1", "--out", str(fast), "--fidelity", "coarse"])
    assert "invalid choice: 'coarse'" in capsys.readouterr().err


def test_the_sampled_preset_draws_fixed_new_operators_for_every_task():
    from glovebox_env.datasets.generation import persona_named
    from glovebox_env.operators import NAMED_PERSONAS

    specs = trial_specs("sampled", trials=2, seed=0)
    assert len(specs) == 14 and {spec.persona for spec in specs} == {"sampled01", "sampled02"}
    assert len({spec.seed for spec in specs}) == 14
    first, again, second = persona_named("sampled01"), persona_named("sampled01"), persona_named("sampled02")
    assert first == again and first != second and first.name == "sampled01"
    assert all(first != persona for persona in NAMED_PERSONAS.values())
    with pytest.raises(ConfigurationError, match="unknown persona"):
        persona_named("nobody")


@pytest.mark.integration
def test_the_manifest_records_the_fidelity_and_a_folder_keeps_one(tmp_path):
    rows = generate(preset="data3", out=tmp_path, trials=1, seed=5, fidelity="fast", progress=False)
    assert len(rows) == 6 and {row["fidelity"] for row in rows} == {"fast"}
    assert all(row["success"] == "True" for row in rows)
    before = {path.name: path.read_bytes() for path in tmp_path.iterdir()}
    with pytest.raises(ConfigurationError, match=r"fidelity \['fast'\].*another folder"):
        generate(preset="data3", out=tmp_path, trials=2, seed=5, fidelity="reference", progress=False)
    assert {path.name: path.read_bytes() for path in tmp_path.iterdir()} == before  # nothing written
    with pytest.raises(ConfigurationError, match="unknown fidelity 'coarse'"):
        trial_specs("data3", trials=1, seed=0, fidelity="coarse")


@pytest.mark.integration
def test_manifests_from_before_the_fidelity_column_read_as_reference(tmp_path):
    generate(preset="data1", out=tmp_path, trials=1, seed=2, progress=False)
    path = tmp_path / "manifest.csv"
    with path.open(newline="") as stream:
        rows = list(csv.DictReader(stream))
    with path.open("w", newline="") as stream:  # the manifest as it was written before
        writer = csv.DictWriter(stream, fieldnames=MANIFEST_COLUMNS[:-4], extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    assert {(row["fidelity"], row["variability"]) for row in read_manifest(tmp_path)} == {("reference", "low")}
    with pytest.raises(ConfigurationError, match=r"fidelity \['reference'\]"):
        generate(preset="data1", out=tmp_path, trials=1, seed=2, fidelity="fast", progress=False)
    # Resuming at the reference fidelity finds every trial done.
    resumed = generate(preset="data1", out=tmp_path, trials=1, seed=2, progress=False)
    assert len(resumed) == 6 and {row["fidelity"] for row in resumed} == {"reference"}


@pytest.mark.integration
def test_resuming_with_another_preset_or_seed_is_refused_and_writes_nothing(tmp_path):
    generate(preset="data1", out=tmp_path, trials=1, seed=2, fidelity="fast", progress=False)
    before = {path.name: path.read_bytes() for path in tmp_path.iterdir()}
    # data 2 writes the same file names as data 1; another seed, the same names again.
    with pytest.raises(
        ConfigurationError, match=r"task1_trial01\.csv as task post_in, persona none, seed 103.*persona steady"
    ):
        generate(preset="data2", out=tmp_path, trials=1, seed=2, fidelity="fast", progress=False)
    with pytest.raises(ConfigurationError, match=r"seed 103, but this data1 run would write it as .* seed 108"):
        generate(preset="data1", out=tmp_path, trials=1, seed=7, fidelity="fast", progress=False)
    assert {path.name: path.read_bytes() for path in tmp_path.iterdir()} == before
    # The same run again finds every trial done.
    assert len(generate(preset="data1", out=tmp_path, trials=1, seed=2, fidelity="fast", progress=False)) == 6


@pytest.mark.integration
@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (lambda lines: [*lines[:-1], lines[-1][:30]], r"line 7: no value for \[.*\] \(a cut-off row\?\)"),
        (lambda lines: [*lines[:-1], lines[-1] + ",extra"], "line 7: more fields than the header's 12"),
        (
            lambda lines: [
                *lines[:2],
                ",".join([*lines[2].split(",")[:6], "maybe", *lines[2].split(",")[7:]]),
                *lines[3:],
            ],
            r"line 3: success 'maybe' is neither True nor False",
        ),
    ],
)
def test_a_damaged_manifest_names_its_line_before_anything_runs(tmp_path, damage, message):
    generate(preset="data3", out=tmp_path, trials=1, seed=3, progress=False)
    manifest = tmp_path / "manifest.csv"
    lines = manifest.read_text().splitlines()
    manifest.write_text("\n".join(damage(lines)) + "\n")
    with pytest.raises(ConfigurationError, match=message):
        generate(preset="data3", out=tmp_path, trials=2, seed=3, progress=False)
    assert not list(tmp_path.glob("*trial02.csv"))  # refused before simulating
    fields = lines[2].split(",")
    fields[5] = "abc"
    manifest.write_text("\n".join([*lines[:2], ",".join(fields), *lines[3:]]) + "\n")
    with pytest.raises(ConfigurationError, match=r"line 3: duration_s 'abc' is not a number"):
        read_manifest(tmp_path)
    manifest.write_bytes(b"\xff\xfe")
    with pytest.raises(ConfigurationError, match="is not UTF-8 text"):
        read_manifest(tmp_path)


@pytest.mark.integration
def test_a_folder_holds_one_variability_and_old_manifests_read_as_low(tmp_path):
    rows = generate(preset="data3", out=tmp_path, trials=1, seed=5, fidelity="fast", progress=False)
    assert {row["variability"] for row in rows} == {"realistic"}  # the default
    assert all(int(row["recoveries"]) >= 0 for row in rows)
    with pytest.raises(ConfigurationError, match=r"variability \['realistic'\].*another folder"):
        generate(preset="data3", out=tmp_path, trials=1, seed=5, fidelity="fast", variability="low", progress=False)
    path = tmp_path / "manifest.csv"
    with path.open(newline="") as stream:
        old = list(csv.DictReader(stream))
    with path.open("w", newline="") as stream:  # as written before the variability columns
        writer = csv.DictWriter(stream, fieldnames=MANIFEST_COLUMNS[:-3], extrasaction="ignore")
        writer.writeheader()
        writer.writerows(old)
    assert {(row["variability"], row["recoveries"]) for row in read_manifest(tmp_path)} == {("low", "0")}


def test_unknown_variability_is_refused_before_anything_runs(tmp_path, capsys):
    with pytest.raises(ConfigurationError, match="unknown variability 'medium'"):
        trial_specs("data3", trials=1, seed=0, variability="medium")
    with pytest.raises(SystemExit) as stopped:
        main(["generate", "--preset", "data3", "--out", str(tmp_path / "x"), "--variability", "-2"])
    assert stopped.value.code == 2 and "variability must lie in" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
    # Data 1 has no operator to vary.
    assert {spec.variability for spec in trial_specs("data1", trials=1, seed=0, variability="high")} == {"low"}
