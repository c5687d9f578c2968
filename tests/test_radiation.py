"""Radiation field, probe counting statistics, and survey scoring."""

import math

import numpy as np
import pytest

from glovebox_env import ConfigurationError
from glovebox_env.radiation.field import PointSource, RadiationField
from glovebox_env.radiation.survey import CylinderSurfaceCoverage, GridSurvey

SOURCE = PointSource(position_world_m=(0.0, 0.0, 0.0), strength_cps_at_1m=50.0, name="canister")


def test_field_falls_off_with_the_inverse_square_above_background():
    field = RadiationField(sources=[SOURCE], background_cps=2.0)
    near = field.expected_rate_cps((0.1, 0.0, 0.0)) - 2.0
    far = field.expected_rate_cps((0.2, 0.0, 0.0)) - 2.0
    assert near == pytest.approx(50.0 / 0.01)
    assert near / far == pytest.approx(4.0)
    assert field.expected_rate_cps((100.0, 0.0, 0.0)) == pytest.approx(2.0, abs=0.01)
    # Inside the detector head the rate saturates instead of diverging.
    assert field.expected_rate_cps((0.0, 0.0, 0.0)) == field.expected_rate_cps((0.01, 0.0, 0.0))


def test_sources_add_and_shielding_scales_a_source():
    buried = PointSource(position_world_m=(0.5, 0.0, -0.05), strength_cps_at_1m=80.0, transmission=0.25, name="hotspot")
    field = RadiationField(sources=[SOURCE, buried], background_cps=0.0)
    point = np.array([0.3, 0.1, 0.1])
    alone = RadiationField(sources=[SOURCE], background_cps=0.0).expected_rate_cps(point)
    shielded = 0.25 * 80.0 / float(np.sum((point - np.array([0.5, 0.0, -0.05])) ** 2))
    assert field.expected_rate_cps(point) == pytest.approx(alone + shielded)


def test_counts_are_poisson_at_the_integration_time_and_reproducible():
    field = RadiationField(sources=[SOURCE], background_cps=2.0)
    point = (0.3, 0.0, 0.0)
    rate = field.expected_rate_cps(point)
    rng = np.random.default_rng(0)
    counts = np.array([field.read_counts(point, integration_time_s=0.1, rng=rng) for _ in range(20000)])
    assert counts.mean() == pytest.approx(rate * 0.1, rel=0.02)
    assert counts.var() == pytest.approx(rate * 0.1, rel=0.05)  # Poisson: variance = mean
    first = [field.read_counts(point, integration_time_s=0.1, rng=np.random.default_rng(5)) for _ in range(3)]
    again = [field.read_counts(point, integration_time_s=0.1, rng=np.random.default_rng(5)) for _ in range(3)]
    assert first == again


def test_bad_sources_and_positions_are_rejected():
    with pytest.raises(ConfigurationError, match="strength_cps_at_1m"):
        PointSource(position_world_m=(0, 0, 0), strength_cps_at_1m=-1.0)
    with pytest.raises(ConfigurationError, match="transmission"):
        PointSource(position_world_m=(0, 0, 0), strength_cps_at_1m=1.0, transmission=0.0)
    with pytest.raises(ConfigurationError, match="position must be finite"):
        PointSource(position_world_m=(0, math.nan, 0), strength_cps_at_1m=1.0)
    field = RadiationField(sources=[SOURCE])
    with pytest.raises(ValueError, match="NaN or inf"):
        field.expected_rate_cps((0.0, math.inf, 0.0))
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        field.expected_rates_cps(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="3 coordinates, got 2"):
        field.expected_rate_cps((0.0, 0.1))
    with pytest.raises(ValueError, match="source positions must have shape"):
        field.expected_rate_cps((0.0, 0.1, 0.0), source_positions_world_m=np.zeros((2, 3)))


def test_the_single_point_rate_is_the_many_point_rate():
    field = RadiationField(sources=[SOURCE, PointSource(position_world_m=(0.3, -0.1, 0.05), strength_cps_at_1m=7.0)])
    points = np.random.default_rng(0).uniform(-0.5, 0.5, size=(50, 3))
    moved = np.array([(0.1, 0.1, 0.0), (0.3, -0.1, 0.05)])
    for sources in (None, moved):
        many = field.expected_rates_cps(points, source_positions_world_m=sources)
        one = [field.expected_rate_cps(point, source_positions_world_m=sources) for point in points]
        np.testing.assert_array_equal(one, many)  # the same arithmetic, to the last bit
    # The env's unchecked per-step path gives the same rates.
    unchecked = [field.rate_at_cps(*point.tolist(), moved.tolist()) for point in points]
    np.testing.assert_array_equal(unchecked, field.expected_rates_cps(points, source_positions_world_m=moved))


def _grid():
    return GridSurvey(x_range_m=(-0.35, 0.10), y_range_m=(-0.25, 0.05), cells=(9, 6), survey_height_m=0.10)


def test_raster_at_survey_height_covers_every_cell_and_off_height_readings_do_not_count():
    survey = _grid()
    assert not survey.record((0.0, 0.0, 0.30), 5.0)  # too high
    assert not survey.record((0.5, 0.0, 0.10), 5.0)  # outside the region
    xs, ys = survey.cell_centers_m()
    for row, y in enumerate(ys):
        if row == 3:
            assert survey.coverage == pytest.approx(0.5)
        for x in xs if row % 2 == 0 else xs[::-1]:
            assert survey.record((x, y, 0.11), 3.0)
    assert survey.coverage == 1.0
    assert np.all(np.isfinite(survey.dose_map()))


def test_the_next_cell_to_survey_goes_row_by_row():
    survey = _grid()
    xs, ys = survey.cell_centers_m()
    assert survey.first_unvisited_center_m() == pytest.approx((xs[0], ys[0]))
    survey.record((xs[0], ys[0], 0.10), 1.0)
    assert survey.first_unvisited_center_m() == pytest.approx((xs[1], ys[0]))
    for x in xs:
        survey.visit(survey.cell_of((x, ys[0], 0.10)))
    assert survey.first_unvisited_center_m() == pytest.approx((xs[0], ys[1]))  # the next row
    for x in xs:
        for y in ys:
            survey.visit(survey.cell_of((x, y, 0.10)))
    assert survey.first_unvisited_center_m() == pytest.approx((xs[-1], ys[-1]))  # all done: the last cell


def test_hotspot_is_localised_from_a_noisy_raster():
    hotspot = PointSource(position_world_m=(-0.12, -0.08, -0.05), strength_cps_at_1m=40.0, transmission=0.5)
    field = RadiationField(sources=[hotspot], background_cps=3.0)
    survey = _grid()
    rng = np.random.default_rng(1)
    for y in np.linspace(-0.24, 0.04, 8):
        for x in np.linspace(-0.34, 0.09, 15):
            position = (x, y, 0.10)
            survey.record(position, field.read_rate_cps(position, integration_time_s=0.5, rng=rng))
    estimate = survey.estimate_hotspot()
    assert estimate is not None and estimate.readings == 120
    assert estimate.error_m(hotspot.position_world_m) < 0.02
    assert estimate.strength_cps_at_1m == pytest.approx(20.0, rel=0.3)
    # Under a strong hotspot the background is loosely constrained, but the fitted model must
    # reproduce the noise-free field where it was surveyed.
    probe = np.array([(x, y, 0.10) for x in (-0.3, -0.12, 0.05) for y in (-0.2, -0.08, 0.0)])
    fitted = estimate.background_cps + estimate.strength_cps_at_1m / np.sum(
        (probe - np.array(estimate.position_world_m)) ** 2, axis=1
    )
    np.testing.assert_allclose(fitted, field.expected_rates_cps(probe), rtol=0.08)
    dose = survey.dose_map()
    row, column = np.unravel_index(np.nanargmax(dose), dose.shape)
    xs, ys = survey.cell_centers_m()
    assert math.hypot(xs[column] + 0.12, ys[row] + 0.08) < 0.06


def test_too_few_readings_give_no_estimate_and_bad_readings_are_rejected():
    survey = _grid()
    survey.record((0.0, 0.0, 0.1), 1.0)
    assert survey.estimate_hotspot() is None
    with pytest.raises(ValueError, match="rate_cps"):
        survey.record((0.0, 0.0, 0.1), math.nan)


def test_orbiting_the_canister_covers_its_surface():
    coverage = CylinderSurfaceCoverage(radius_m=0.035, height_m=0.12, standoff_m=0.06)
    for z in (0.02, 0.06, 0.10):  # side orbits at 4 cm stand-off
        for angle in np.linspace(0, 2 * np.pi, 36, endpoint=False):
            coverage.record((0.075 * np.cos(angle), 0.075 * np.sin(angle), z))
    side_only = coverage.coverage
    assert side_only == pytest.approx(36 / 40)
    coverage.record((0.0, 0.0, 0.16))  # over the top
    assert coverage.coverage == 1.0
    coverage.reset()
    assert coverage.record((1.0, 1.0, 1.0)) == 0 and coverage.coverage == 0.0


def test_dose_map_plot_is_written(tmp_path):
    from agents.cli.teleop_plots import plot_dose_map

    field = RadiationField(sources=[PointSource(position_world_m=(-0.1, -0.1, -0.05), strength_cps_at_1m=30.0)])
    survey = _grid()
    rng = np.random.default_rng(2)
    for y in np.linspace(-0.24, 0.04, 6):
        for x in np.linspace(-0.34, 0.09, 9):
            survey.record((x, y, 0.1), field.read_rate_cps((x, y, 0.1), integration_time_s=0.5, rng=rng))
    path = plot_dose_map(survey, tmp_path / "dose.png", true_sources_world_m=[(-0.1, -0.1, -0.05)])
    assert path.stat().st_size > 10_000


def test_probe_counter_reports_a_poisson_rate_per_window_and_forgets_when_let_go():
    from glovebox_env.radiation.field import ProbeCounter

    counter = ProbeCounter(integration_time_s=0.1, step_s=0.01)
    rng = np.random.default_rng(3)
    assert counter.advance(400.0, rng) is None  # the first window is still open
    readings = []
    for step in range(1, 20000):
        reading = counter.advance(400.0, rng)
        if step % 10 == 9:
            readings.append(reading)
    assert np.mean(readings) == pytest.approx(400.0, rel=0.01)
    assert np.var(np.array(readings) * 0.1) == pytest.approx(40.0, rel=0.1)  # counts: var = mean
    assert counter.advance(None, rng) is None
    with pytest.raises(ConfigurationError, match="whole number"):
        ProbeCounter(integration_time_s=0.015, step_s=0.01)


@pytest.mark.integration
def test_env_reports_the_held_probe_and_its_readings():
    import gymnasium as gym
    from helpers import operator_action

    from glovebox_env import AssistCommand

    env = gym.make("Glovebox-v0")
    env.reset(seed=0)
    core = env.unwrapped
    down = np.array([0.0, 1.0, 0.0, 0.0])

    def go(position, closure, steps):
        core.set_assist(
            AssistCommand(
                blend_weight=1.0,
                target_position_world_m=np.array(position),
                target_quat_world=down,
                gripper_closure=closure,
            )
        )
        for _ in range(steps):
            _, _, _, _, info = env.step(operator_action())
        return info

    info = go((-0.40, 0.10, 0.42), 0.0, 150)
    assert info["held_object"] is None and info["probe_reading_cps"] is None
    go((-0.45, 0.15, 0.42), 0.0, 100)
    go((-0.45, 0.15, 0.325), 0.0, 100)  # pads on the handle, palm clear of its top
    go((-0.45, 0.15, 0.325), 1.0, 60)
    info = go((-0.30, 0.05, 0.42), 1.0, 100)
    assert info["held_object"] == "probe"
    readings = []
    for _ in range(300):
        _, _, _, _, info = env.step(operator_action())
        readings.append(info["probe_reading_cps"])
    detector = core.physics.data.site("probe_detector").xpos
    source = core.physics.data.site("canister_source").xpos
    expected = core.radiation.expected_rate_cps(detector, source_positions_world_m=source.reshape(1, 3))
    assert expected > 2.0 * 2.0  # well above the 2 counts/s background
    assert np.mean(readings[::10]) == pytest.approx(expected, rel=0.25)
    env.close()


def test_the_fits_small_solver_solves_like_lapack():
    from glovebox_env.radiation.survey import _solve_in_place

    rng = np.random.default_rng(4)
    for _ in range(200):
        jacobian = rng.normal(size=(30, 4)) * rng.uniform(0.01, 100.0, size=4)
        matrix = jacobian.T @ jacobian + 1e-3 * np.eye(4)
        rhs = rng.normal(size=4)
        expected = np.linalg.solve(matrix, rhs)
        solved = rhs.copy()
        _solve_in_place(matrix.copy(), solved)
        np.testing.assert_allclose(solved, expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())
    # A zero on the diagonal needs the pivoting.
    swapped = np.array([[0.0, 2.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 3.0, 1.0], [0.0, 0.0, 1.0, 2.0]])
    solved = np.array([4.0, 1.0, 5.0, 5.0])
    _solve_in_place(swapped.copy(), solved)
    np.testing.assert_allclose(swapped @ solved, [4.0, 1.0, 5.0, 5.0])
