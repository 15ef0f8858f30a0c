"""A one-point torque range whose LP ends come back crossed by round-off is that point (solved_range)."""

import numpy as np
import pytest

from ilcframe.wholearm.mechanics.statics import POINT_RANGE_TOL_NM, solved_range


def test_round_off_crossing_is_the_point_and_a_real_one_is_kept_as_solved():
    f = np.zeros(2)
    r = solved_range(0.5 + 1.8e-15, 0.5, f, f, "Solved")  # what Clarabel returned on the roll plan at 4.33 s
    assert r.feasible and r.tau_min == r.tau_max == pytest.approx(0.5, abs=1e-15) and r.contains(r.tau_min)
    wide = solved_range(0.1, 0.4, f, f, "Solved")
    assert (wide.tau_min, wide.tau_max) == (0.1, 0.4)
    crossed = solved_range(0.5 + 10 * POINT_RANGE_TOL_NM, 0.5, f, f, "Solved")  # not round-off: left for callers
    assert crossed.tau_min > crossed.tau_max
