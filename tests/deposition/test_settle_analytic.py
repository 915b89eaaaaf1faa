"""Small cases whose resting place follows from geometry alone."""

import numpy as np
import pytest

from sedflow.deposition import Box, settle_sequence

BOX = Box(20.0, 20.0, "walls")
TOL = 1e-9  # positions are computed in closed form: round-off only


def test_single_grain_lands_on_the_floor():
    p = settle_sequence([1.0], [10.0], [10.0], BOX)
    assert p.centres[0] == pytest.approx([10.0, 10.0, 1.0], abs=TOL)
    assert p.supports[0, 0] == -1


@pytest.mark.parametrize("tie", [0.1, 0.6])
def test_grain_dropped_on_top_of_one_floor_grain_slides_off_to_the_floor(tie):
    # exactly on top: the tie-break chooses the azimuth; it rolls to the equator, falls,
    # and rests on the floor touching the first grain (centre distance 2R at height R).
    p = settle_sequence([1.0, 1.0], [10.0, 10.0], [10.0, 10.0], BOX, tie=[0.0, tie])
    c = p.centres[1]
    assert c[2] == pytest.approx(1.0, abs=TOL)
    assert np.hypot(c[0] - 10.0, c[1] - 10.0) == pytest.approx(2.0, abs=TOL)
    az = np.arctan2(c[1] - 10.0, c[0] - 10.0) % (2 * np.pi)
    assert az == pytest.approx(2 * np.pi * tie, abs=1e-9)
    # it rests on the floor; the first grain is touched tangentially (reaction zero), so it
    # is a contact at zero gap but not a support
    assert -1 in p.supports[1]


def test_grain_nests_on_three_touching_floor_grains():
    # equilateral triangle of side 2R on the floor; the nest height is R + 2R sqrt(2/3)
    R = 1.0
    cx, cy = 10.0, 10.0
    ang = np.deg2rad([90.0, 210.0, 330.0])
    rc = 2 * R / np.sqrt(3)
    xs = list(cx + rc * np.cos(ang)) + [cx + 0.05]
    ys = list(cy + rc * np.sin(ang)) + [cy - 0.03]
    p = settle_sequence([R] * 4, xs, ys, BOX)
    assert np.allclose(p.centres[:3, 2], R, atol=TOL)
    assert p.centres[3] == pytest.approx([cx, cy, R + 2 * R * np.sqrt(2 / 3)], abs=1e-9)
    assert sorted(p.supports[3]) == [0, 1, 2]


def test_grain_between_two_floor_grains_rolls_down_the_groove_to_the_floor():
    # Two touching floor grains along x. A grain dropped near the middle of the pair, off
    # the axis, touches both, rotates about the horizontal axis through their centres and
    # reaches the floor when its centre comes down to the axis height: (R, sqrt(3) R, R)
    # relative to the first grain.
    R = 1.0
    p = settle_sequence([R, R, R], [9.0, 11.0, 10.0], [10.0, 10.0, 10.4], BOX)
    assert p.centres[2] == pytest.approx([10.0, 10.0 + np.sqrt(3.0) * R, R], abs=1e-9)
    assert -1 in p.supports[2]


def test_grain_slides_off_a_floor_grain_that_touches_a_wall():
    # The first grain touches the wall x = 0; the second, dropped on it from the far side of
    # its top, slides away from the wall and lands on the floor beside it.
    R = 1.0
    p = settle_sequence([R, R], [1.0, 1.3], [10.0, 10.0], BOX)
    c = p.centres[1]
    assert c[2] == pytest.approx(R, abs=TOL)
    assert c[1] == pytest.approx(10.0, abs=TOL)
    assert c[0] == pytest.approx(1.0 + 2 * R, abs=TOL)


def test_wall_is_a_contact_like_any_grain():
    # The floor grain at x = 1.5 leaves a gap of 0.5 < 2R to the wall x = 0. A grain dropped
    # on its wall side slides to the wall, then rolls in the groove of grain and wall (a
    # circle in the plane x = R about the horizontal axis through the floor grain's centre)
    # down to the floor: y = 10 - sqrt((2R)^2 - 0.5^2), x = R, z = R.
    R = 1.0
    p = settle_sequence([R, R], [1.5, 1.2], [10.0, 10.0], BOX)
    assert p.centres[1] == pytest.approx([R, 10.0 - np.sqrt(4.0 - 0.25), R], abs=TOL)
