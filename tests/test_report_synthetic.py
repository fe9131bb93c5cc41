"""The crafted plan of ``map_plans`` is consistent with its own γ map."""

from __future__ import annotations

import numpy as np
from map_plans import UNREACHABLE_SPAN, make_plan

from postproc.optimise.plan import Reason


def test_crafted_plan_is_consistent_with_its_map():
    plan = make_plan(n=400)
    n = len(plan)
    assert plan.gamma_map.kappa.shape == (n, 360)
    a, b = UNREACHABLE_SPAN
    assert np.all(plan.gamma_map.reason[a:b] == Reason.UNREACHABLE)
    assert np.all(np.isnan(plan.kappa[a:b]))
    ok = np.isfinite(plan.kappa)
    cols = np.rint((plan.gamma[ok] - plan.gamma_grid[0]) / (plan.gamma_grid[1] - plan.gamma_grid[0]))
    np.testing.assert_array_equal(plan.kappa[ok], plan.gamma_map.kappa[np.flatnonzero(ok), cols.astype(int)])
    np.testing.assert_array_equal(plan.segment_starts(), [0, n // 3, 2 * n // 3])
