"""Grid + static duty cycling (paper Sec. IV-A)."""

import numpy as np
import pytest

from aiotlib.config import compose, method_from, scenario_from
from aiotlib.methods.grid import lattice_orientations, lattice_positions, optimize_grid


def configs(**method):
    cfg = compose("optimize", [f"method.{k}={v}" for k, v in method.items()])
    return scenario_from(cfg.scenario), method_from(cfg.method)


@pytest.mark.parametrize("n", [1, 2, 7, 10, 37, 100, 101, 400])
@pytest.mark.parametrize("lattice", ["square", "triangular"])
@pytest.mark.parametrize("fill", ["centered", "row_major"])
def test_lattice_has_n_distinct_points_inside(n, lattice, fill):
    x, y, row, col = lattice_positions(n, 20.0, lattice, fill)
    assert x.shape == (n,) and np.all((x >= 0) & (x <= 20) & (y >= 0) & (y <= 20))
    assert len(set(zip(np.round(x, 9), np.round(y, 9)))) == n


def test_square_lattice_of_a_square_number_is_regular():
    x, y, _, _ = lattice_positions(100, 20.0, "square", "centered")
    assert sorted(set(np.round(x, 9))) == pytest.approx([1 + 2 * i for i in range(10)])
    assert sorted(set(np.round(y, 9))) == pytest.approx([1 + 2 * i for i in range(10)])


def test_triangular_rows_are_offset_by_half_a_spacing():
    x, y, row, _ = lattice_positions(16, 20.0, "triangular", "centered")
    assert x[row == 1].min() - x[row == 0].min() == pytest.approx(2.5)


def test_rotating_orientations_cover_all_directions():
    x, y, row, col = lattice_positions(36, 20.0, "square", "centered")
    o = lattice_orientations(x, y, row, col, 20.0, 60.0, "rotating", np.random.default_rng(0))
    assert sorted(set(np.round(o, 9))) == [0, 60, 120, 180, 240, 300]
    o180 = lattice_orientations(x, y, row, col, 20.0, 180.0, "rotating", np.random.default_rng(0))
    assert sorted(set(o180)) == [0, 180]
    inward = lattice_orientations(x, y, row, col, 20.0, 60.0, "inward", np.random.default_rng(0))
    j = int(np.argmin(x + y))  # bottom-left device looks towards the centre (45 deg)
    assert inward[j] == pytest.approx(45.0)


def test_optimize_grid_uses_energy_neutral_duty_cycle():
    scenario, method = configs(duty_cycle_fraction=0.5)
    res = optimize_grid(scenario, method, np.random.default_rng(0))
    dep = res.deployment
    assert dep.n_devices == scenario.devices
    np.testing.assert_allclose(dep.duty_cycle, 0.5 * scenario.f_max)
    assert dep.energy == scenario.energy and dep.window_tti == 1000
    assert res.runtime_s >= 0.0  # a measurement, recorded; timings are asserted nowhere (make bench)


def test_random_orientation_is_seeded():
    """``orientation=random``: the same generator state, the same orientations; another seed, others;
    each in [0, 360); and the method is marked random, so the figures optimise it once per run."""
    from aiotlib.methods import DETERMINISTIC

    scenario, method = configs(orientation="random")
    a = optimize_grid(scenario, method, np.random.default_rng(5)).deployment
    b = optimize_grid(scenario, method, np.random.default_rng(5)).deployment
    c = optimize_grid(scenario, method, np.random.default_rng(6)).deployment
    np.testing.assert_array_equal(a.orientation_deg, b.orientation_deg)
    assert not np.array_equal(a.orientation_deg, c.orientation_deg)
    np.testing.assert_array_equal(a.x_m, c.x_m)  # only the orientations are drawn
    assert np.all((a.orientation_deg >= 0) & (a.orientation_deg < 360))
    assert np.unique(np.round(a.orientation_deg, 6)).size > scenario.devices // 2  # continuous draws, not a few values
    assert DETERMINISTIC["grid"](method) is False
    assert DETERMINISTIC["grid"](configs()[1]) is True


# Properties a manual mutation audit (2026-12-24) found unasserted: each test below fails on a
# plausible bug (a changed comparison, constant or formula) that the rest of the suite let through.


def test_triangular_lattice_is_centred_in_the_region():
    from aiotlib.methods.grid import lattice_positions

    x, y, _, _ = lattice_positions(16, 20.0, "triangular", "centered")
    assert x.min() == pytest.approx(20.0 - x.max()) and x.mean() == pytest.approx(10.0)


def test_centered_fill_centres_the_last_row_and_row_major_does_not():
    from aiotlib.methods.grid import lattice_positions

    x, y, row, _ = lattice_positions(5, 30.0, "square", "centered")  # 3 columns of 10 m, 2 rows
    assert sorted(x[row == 1]) == pytest.approx([10.0, 20.0])
    x, y, row, _ = lattice_positions(5, 30.0, "square", "row_major")
    assert sorted(x[row == 1]) == pytest.approx([5.0, 15.0])


def test_rotating_orientations_cover_the_circle_when_fov_does_not_divide_360():
    from aiotlib.methods.grid import lattice_orientations, lattice_positions

    x, y, row, col = lattice_positions(36, 20.0, "square", "centered")
    o = lattice_orientations(x, y, row, col, 20.0, 100.0, "rotating", np.random.default_rng(0))
    assert sorted(set(np.round(o, 9))) == [0, 90, 180, 270]  # 4 sectors of 100 deg cover 360 deg


def test_inward_orientation_off_the_diagonal():
    from aiotlib.methods.grid import lattice_orientations

    x, y = np.array([5.0, 10.0]), np.array([10.0, 5.0])  # left of the centre, below the centre
    o = lattice_orientations(x, y, np.zeros(2), np.zeros(2), 20.0, 60.0, "inward", np.random.default_rng(0))
    assert o == pytest.approx([0.0, 90.0])


@pytest.mark.parametrize("n", [1, 2])
def test_a_triangular_lattice_of_one_row_is_centred(n):
    """Review finding: the lone row took the even rows' -dx/4 shift (N = 1 sat at x = 5 m on 20 m)."""
    x, _, row, _ = lattice_positions(n, 20.0, "triangular", "centered")
    assert row.max() == 0 and x.mean() == pytest.approx(10.0) and x.min() == pytest.approx(20.0 - x.max())
