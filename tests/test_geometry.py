"""Geometry and detection probability (paper eqs. 1-3) against hand-computed points."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from aiotlib.errors import ConfigError
from aiotlib.model.geometry import (
    EvaluationGrid,
    Sensor,
    detection_probability,
    in_sector,
    sector_bounding_box,
    whole_cells,
    wrap_angle_deg,
)


def polar(r, deg):
    return r * math.cos(math.radians(deg)), r * math.sin(math.radians(deg))


def reference_in_sector(dx, dy, orientation_deg, fov_deg, r_max):
    """Independent reading of MODEL.md: arctan2 bearing, wrapped difference."""
    r = math.hypot(dx, dy)
    if r > r_max:
        return False
    if fov_deg >= 360 or r == 0:
        return True
    bearing = math.degrees(math.atan2(dy, dx))
    diff = (bearing - orientation_deg + 180.0) % 360.0 - 180.0
    return abs(diff) <= fov_deg / 2


S60 = Sensor(60.0, 3.0, 1.0)


@pytest.mark.parametrize(
    "r,deg,orient,expected",
    [
        (1.0, 0.0, 0.0, True),
        (1.0, 30.0, 0.0, True),  # boundary of a 60 deg FoV is inclusive
        (1.0, -30.0, 0.0, True),
        (1.0, 30.01, 0.0, False),
        (1.0, 180.0, 0.0, False),
        (3.0, 0.0, 0.0, True),  # r = r_max inclusive
        (3.0001, 0.0, 0.0, False),
        (1.0, -170.0, 170.0, True),  # wrap-around: 190 - 170 = 20 deg
        (1.0, 170.0, -170.0, True),
        (1.0, -150.0, 170.0, False),  # 40 deg away
        (1.0, 180.0, -180.0, True),
        (2.0, 200.0, 170.0, True),  # exactly on the boundary across +-180
    ],
)
def test_in_sector_hand_points(r, deg, orient, expected):
    dx, dy = polar(r, deg)
    assert bool(in_sector(np.array(dx), np.array(dy), orient, S60)) is expected


def test_fov_180_and_360_boundaries():
    s180, s360 = Sensor(180.0, 3.0, 1.0), Sensor(360.0, 3.0, 1.0)
    assert bool(in_sector(*map(np.array, polar(1.0, 90.0)), 0.0, s180))
    assert bool(in_sector(*map(np.array, polar(1.0, -90.0)), 0.0, s180))
    assert not bool(in_sector(*map(np.array, polar(1.0, 91.0)), 0.0, s180))
    for deg in (0, 90, 179, 180, 270):
        assert bool(in_sector(*map(np.array, polar(2.9, deg)), 123.0, s360))
    assert not bool(in_sector(*map(np.array, polar(3.1, 0)), 0.0, s360))
    # the device's own position is inside for every FoV
    assert bool(in_sector(np.array(0.0), np.array(0.0), 45.0, S60))


def test_detection_probability_values():
    dx, dy = polar(2.0, 10.0)
    p = detection_probability(np.array(dx), np.array(dy), 0.0, S60)
    assert p == pytest.approx(math.exp(-2.0), rel=1e-12)
    assert detection_probability(np.array(0.0), np.array(0.0), 0.0, S60) == 1.0
    assert detection_probability(*map(np.array, polar(2.0, 90.0)), 0.0, S60) == 0.0
    s = Sensor(60.0, 3.0, 0.5)
    assert detection_probability(*map(np.array, polar(2.5, 0.0)), 0.0, s) == pytest.approx(math.exp(-1.25))


@given(
    st.floats(-4, 4), st.floats(-4, 4), st.floats(-720, 720), st.sampled_from([30.0, 60.0, 90.0, 180.0, 270.0, 360.0])
)
def test_in_sector_matches_arctan2_reference(dx, dy, orient, fov):
    s = Sensor(fov, 3.0, 1.0)
    if 0 < math.hypot(dx, dy) < 1e-6:  # bearing undefined at the apex
        return
    got = bool(in_sector(np.array(dx), np.array(dy), orient, s))
    ref = reference_in_sector(dx, dy, orient, fov, 3.0)
    if got != ref:  # only allowed within rounding of a boundary
        r = math.hypot(dx, dy)
        diff = abs((math.degrees(math.atan2(dy, dx)) - orient + 180) % 360 - 180)
        assert abs(r - 3.0) < 1e-8 or abs(diff - fov / 2) < 1e-6


@given(st.floats(0, 20), st.floats(0, 20), st.floats(-360, 360), st.sampled_from([10.0, 60.0, 180.0, 300.0, 360.0]))
def test_bounding_box_contains_sector(x, y, orient, fov):
    s = Sensor(fov, 3.0, 1.0)
    x_lo, x_hi, y_lo, y_hi = sector_bounding_box(x, y, orient, s)
    g = np.random.default_rng(0)
    r = 3.0 * np.sqrt(g.random(4000))
    a = g.random(4000) * 2 * np.pi
    dx, dy = r * np.cos(a), r * np.sin(a)
    inside = in_sector(dx, dy, orient, s)
    assert np.all(x + dx[inside] >= x_lo - 1e-9) and np.all(x + dx[inside] <= x_hi + 1e-9)
    assert np.all(y + dy[inside] >= y_lo - 1e-9) and np.all(y + dy[inside] <= y_hi + 1e-9)
    # and it is tight for narrow sectors: not the whole disc box
    if fov <= 60:
        assert (x_hi - x_lo) * (y_hi - y_lo) < 36.0 * 0.76


def test_wrap_angle():
    assert wrap_angle_deg(190.0) == pytest.approx(-170.0)
    assert wrap_angle_deg(-190.0) == pytest.approx(170.0)
    assert wrap_angle_deg(180.0) == pytest.approx(-180.0)


def test_grid_points_and_errors():
    g = EvaluationGrid(20.0, 0.5)
    assert g.n_side == 40 and g.n_points == 1600
    assert g.axis_m()[0] == 0.25 and g.axis_m()[-1] == 19.75
    with pytest.raises(ConfigError, match=r"resolution_m=0.3 does not divide the region \(20.0 m into 66.6667 cells\); "
                                          r"use 0.298507 \(67 cells\) or 0.30303 \(66 cells\)"):
        EvaluationGrid(20.0, 0.3)
    assert whole_cells(20.0, 0.1, "h") == 200  # 20 / 0.1 = 199.99999999999997 in floating point
    with pytest.raises(ConfigError, match=r"h=30.0 does not divide the region \(20.0 m into 0.666667 cells\); "
                                          r"use 20 \(1 cell\)$"):
        whole_cells(20.0, 30.0, "h")
    with pytest.raises(ConfigError, match="resolution_m"):
        EvaluationGrid(20.0, -1.0)
    i0, i1 = g.index_range(1.0, 2.0)
    assert list(g.axis_m()[i0:i1]) == [1.25, 1.75]


@pytest.mark.parametrize("fov", [0.0, -10.0, 400.0, float("nan")])
def test_sensor_rejects_bad_fov(fov):
    with pytest.raises(ConfigError, match="fov_deg"):
        Sensor(fov, 3.0, 1.0)


def test_sensor_rejects_bad_range_and_decay():
    with pytest.raises(ConfigError, match="r_max_m"):
        Sensor(60.0, 0.0, 1.0)
    with pytest.raises(ConfigError, match="eta_per_m"):
        Sensor(60.0, 3.0, -1.0)
    assert Sensor(60.0, 3.0, 1.0).sector_area_m2 == pytest.approx(0.5 * math.pi / 3 * 9.0)


@pytest.mark.parametrize("fov", [0.001, 0.01, 1.0, 60.0, 180.0, 359.9])
def test_the_fov_boundary_tolerance_is_an_angle_of_1e_9_rad_at_every_fov(fov):
    """Review finding: ``cos(FoV/2) - 1e-9`` is about sqrt(2e-9) = 4.5e-5 rad of slack whatever the
    FoV, so a FoV of 0.001 deg took points at 5 half-widths. The slack is now 1e-9 rad: a point
    1e-10 rad outside the edge is in, one 1e-7 rad outside (or at twice the half-width, or halfway to the back) is out."""
    s = Sensor(fov, 3.0, 1.0)
    half = math.radians(fov) / 2
    for beyond, inside in ((-1e-7, True), (1e-10, True), (1e-7, False), (min(half, (math.pi - half) / 2), False)):
        a = half + beyond
        for sign in (1.0, -1.0):
            got = bool(in_sector(np.array(2.0 * math.cos(sign * a)), np.array(2.0 * math.sin(sign * a)), 0.0, s))
            assert got == inside, (fov, beyond, sign)
