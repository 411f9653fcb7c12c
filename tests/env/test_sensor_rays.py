"""The sensor's ray geometry: exact cells against an independent rational-arithmetic check."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from components.env.sensor.rays import SensorRays, footprint, ray_cells, ray_path

HALF = Fraction(1, 2)


def _open_interval(d: int, centre: int) -> tuple[Fraction, Fraction] | None:
    """The ``t`` in [0, 1] with ``|t * d - centre| < 1/2`` as an open interval (None: empty)."""
    if d == 0:
        return (Fraction(0), Fraction(1)) if abs(centre) < HALF else None
    lo, hi = sorted(((centre - HALF) / d, (centre + HALF) / d))
    return (max(lo, Fraction(0)), min(hi, Fraction(1)))


def reference_cells(dr: int, dc: int) -> tuple[set, set]:
    """Cells whose open inside the segment ``(0,0) -> (dr,dc)`` crosses, and cells it touches
    at a single corner point only, by intersecting parameter intervals (no walk)."""
    crossed, grazed = set(), set()
    for i in range(min(0, dr) - 1, max(0, dr) + 2):
        for j in range(min(0, dc) - 1, max(0, dc) + 2):
            if (i, j) in ((0, 0), (dr, dc)):
                continue
            a, b = _open_interval(dr, i), _open_interval(dc, j)
            if a is None or b is None:
                continue
            lo, hi = max(a[0], b[0]), min(a[1], b[1])
            if lo < hi:
                crossed.add((i, j))
            elif lo == hi and 0 < lo < 1:
                grazed.add((i, j))  # the closed boxes meet the segment in one point
    return crossed, grazed


@settings(max_examples=300, deadline=None)
@given(dr=st.integers(-9, 9), dc=st.integers(-9, 9))
def test_rays__cells_match_an_interval_reference(dr, dc):
    crossed, grazed = ray_cells(dr, dc)
    want_crossed, want_grazed = reference_cells(dr, dc)
    assert set(crossed) == want_crossed and len(crossed) == len(want_crossed)
    assert set(grazed) == want_grazed


def test_rays__slope_one_third_crosses_two_cells_and_grazes_a_corner():
    # (0,0) -> (1,3) passes the corner point (0.5, 1.5) between (0,2) and (1,1).
    assert ray_cells(1, 3) == ([(0, 1), (1, 2)], [(1, 1), (0, 2)])
    assert ray_cells(2, 2) == ([(1, 1)], [(1, 0), (0, 1), (2, 1), (1, 2)])
    assert ray_cells(0, -3) == ([(0, -1), (0, -2)], [])
    assert ray_cells(1, 1) == ([], [(1, 0), (0, 1)])


@pytest.mark.parametrize("metric, radius, size", [("euclidean", 1, 5), ("euclidean", 2, 13), ("euclidean", 4, 49),
                                                  ("chebyshev", 1, 9), ("chebyshev", 4, 81)])
def test_rays__footprint_holds_the_disc_or_the_square(metric, radius, size):
    off = footprint(radius, metric)
    assert off.shape == (size, 2) and tuple(off[0]) == (0, 0)
    d2 = (off ** 2).sum(axis=1)
    assert (np.diff(d2) >= 0).all()
    if metric == "euclidean":
        assert d2.max() == radius * radius
    else:
        assert np.abs(off).max() == radius


@pytest.mark.parametrize("radius, size", [(1, 9), (2, 21), (4, 69), (8, 241)])
def test_rays__lidar_footprint_holds_every_tile_the_disc_reaches_into(radius, size):
    off = footprint(radius, "lidar")
    assert off.shape == (size, 2) and tuple(off[0]) == (0, 0)
    near = np.maximum(np.abs(off) - 0.5, 0.0)
    assert ((near ** 2).sum(axis=1) <= radius ** 2).all()
    assert radius == 1 or (radius, radius) not in {tuple(o) for o in off}  # past radius 1 the corner lies beyond
    assert {(1, 1), (-1, 1), (0, 1)} <= {tuple(o) for o in footprint(1, "lidar")}  # radius 1: every tile a move enters


def test_rays__radius_boundary_euclidean_two_sees_the_diagonal_not_the_knight_move():
    off = {tuple(o) for o in footprint(2, "euclidean")}
    assert (1, 1) in off and (0, 2) in off and (-2, 0) in off
    assert (1, 2) not in off and (2, 2) not in off
    assert (1, 1) not in {tuple(o) for o in footprint(1, "euclidean")}


def test_rays__path_meets_the_corner_tiles_together_only_without_corner_cutting():
    assert ray_path(1, 3) == [((0, 1),), ((1, 2),)]
    assert ray_path(1, 3, True) == [((0, 1),), ((1, 1), (0, 2)), ((1, 2),)]
    assert ray_path(1, 1, True) == [((1, 0), (0, 1))] and ray_path(1, 1) == []


def lidar_view(offsets: np.ndarray, wall: np.ndarray, strict: bool) -> np.ndarray:
    """Which footprint tiles some ray shows: walk every ray, showing what it meets up to and
    including the first obstacle (``wall[k]``: offset ``k`` is an obstacle)."""
    index = {tuple(o): k for k, o in enumerate(offsets.tolist())}
    shown = np.zeros(len(offsets), dtype=bool)
    for target in offsets.tolist():
        for step in ray_path(*target, strict) + [(tuple(target),)]:
            ks = [index[cell] for cell in step]
            shown[ks] = True
            if wall[ks].any():
                break
    return shown


@settings(max_examples=200, deadline=None)
@given(radius=st.integers(1, 6), metric=st.sampled_from(["lidar", "euclidean", "chebyshev"]), strict=st.booleans(),
       seed=st.integers(0, 2**31 - 1))
def test_rays__minimal_sets_and_their_bits_show_what_the_rays_show(radius, metric, strict, seed):
    rays = SensorRays.build(radius, metric)
    wall = np.random.default_rng(seed).random(rays.size) < 0.3
    wall[0] = False
    want = lidar_view(rays.offsets, wall, strict)
    sets = rays.sets[strict]
    assert [any(not wall[sorted(s)].any() for s in tile) for tile in sets] == want.tolist()
    start, bits = rays.bits(strict)
    decoded = [[{j for j in range(rays.n_bits) if int(bits[row, j // 64]) >> (j % 64) & 1}
                for row in range(start[k], start[k + 1])] for k in range(rays.size)]
    assert decoded == [[set(s) for s in tile] for tile in sets]
    tiles, owner = rays.matrices(strict)
    counts = torch.from_numpy(wall[: rays.n_bits]).float() @ tiles
    assert (((counts < 0.5).float() @ owner) > 0.5).tolist() == want.tolist()


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "4"])
def test_rays__bad_radius_says_what_is_expected(bad):
    with pytest.raises(ValueError, match="sensor_radius: expected an integer >= 1"):
        SensorRays.build(bad)


def test_rays__unknown_metric_names_the_options():
    with pytest.raises(ValueError, match=r"sensor_metric: expected one of \['lidar', 'euclidean', 'chebyshev'\]"):
        SensorRays.build(2, "manhattan")
