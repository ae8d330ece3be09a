"""The closed forms of two and three stance feet (analysis/grip/closed_forms.py) against the per-sample
LPs they replace.

`lp.least_adhesion` solves one sample by four lexicographic HiGHS LPs: the reference. The fast route
is `least_adhesions` (with the planned shear, two and three stance feet in closed form; the rest by
`lp.least_adhesions_lp`, samples stacked into one sparse LP per stage). Where the LP has a unique
answer the routes must give it; where it leaves a choice (the split of the pad moments between
the pads, stage 4) every route must return one of its optima. So each test compares, sample by
sample, the optimum of every stage — the least adhesion F*, Σ of the feet's needs, Σ of the pulls,
Σ |m| — and checks that the fast route's wrench satisfies the rows at F* and balances the
gravito-inertial wrench.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import grip_cases as cases
from grip_cases import MODELS, assert_admissible, assert_same_optima
from tripod_opt.analysis.grip.closed_forms import least_adhesions
from tripod_opt.analysis.grip.contact import F_N, M_PAD, contact_rows
from tripod_opt.analysis.grip.lp import least_adhesion, least_adhesions_lp
from tripod_opt.config.hardware_sections import GripConfig

# the shared cases of tests/grip_cases.py (built once per process), as this module's fixtures
two_feet = pytest.fixture(scope="module")(cases.two_feet)
with_transfers = pytest.fixture(scope="module")(cases.with_transfers)


@pytest.mark.parametrize("model", list(MODELS))
def test_closed_form_of_two_feet_meets_every_stage_of_the_lps(two_feet, model):
    rows = contact_rows(MODELS[model])
    fast = least_adhesions(two_feet, rows)
    reference = [least_adhesion(s, rows) for s in two_feet]
    assert_same_optima(fast, reference)
    assert_admissible(two_feet, fast, rows)
    for got, ref in zip(fast, reference):  # the normal forces are unique once the pulls are least
        if math.isfinite(ref.adhesion_N):
            np.testing.assert_allclose(got.wrench[:, F_N], ref.wrench[:, F_N], rtol=1e-9, atol=1e-12)
    if model == "point feet":
        assert all(math.isinf(d.adhesion_N) for d in fast)  # two point feet: never, as in the hand case
    else:
        assert all(math.isfinite(d.adhesion_N) for d in fast)


def _equal_cops(dist) -> bool:
    load = dist.wrench[:, F_N] + dist.adhesion_N
    cop = dist.wrench[:, M_PAD] / load[:, None]
    return bool(np.allclose(cop[0], cop[1], rtol=1e-9, atol=1e-15))


def test_closed_form_shares_the_pad_moment_by_load_where_the_lp_leaves_it_open(two_feet):
    """Stage 4 does not fix how two pads share m: the per-sample LPs return splits with unequal centres of
    pressure in some samples (same optima, checked above). The closed form takes the split in proportion
    to the pads' loads where stage 2 allows it — on the paper's gait everywhere: equal centres of pressure."""
    rows = contact_rows(GripConfig())
    assert all(_equal_cops(d) for d in least_adhesions(two_feet, rows))
    assert not all(_equal_cops(least_adhesion(s, rows)) for s in two_feet)


@pytest.mark.parametrize("model", ["default pad", "rectangle", "high friction", "point feet"])
def test_closed_form_of_three_feet_meets_every_stage_of_the_lps(with_transfers, model):
    """Transfer phases: stage 1 a vertex of planes over the pad moment, its minimisers often a segment
    (an axis-aligned pad facet is flat along it), stages 2–4 along that segment."""
    rows = contact_rows(MODELS[model])
    three = [s for s in with_transfers if len(s.feet_m) == 3]
    assert len(three) >= 10
    fast = least_adhesions(three, rows)
    reference = [least_adhesion(s, rows) for s in three]
    assert_same_optima(fast, reference)
    assert_admissible(three, fast, rows)
    assert all(math.isfinite(d.adhesion_N) for d in fast)  # three feet not in a line hold even as points
    for got, ref in zip(fast, reference):  # the normal forces: fixed by the stages here too
        np.testing.assert_allclose(got.wrench[:, F_N], ref.wrench[:, F_N], rtol=1e-8, atol=1e-11)


def test_stacked_lp_and_closed_form_agree_on_two_feet(two_feet):
    rows = contact_rows(GripConfig(radius_m=0.015, friction_mu=0.4))
    assert_same_optima(least_adhesions_lp(two_feet, rows), least_adhesions(two_feet, rows))


def test_fewer_stages_keep_the_least_adhesion(two_feet):
    rows = contact_rows(GripConfig())
    full = least_adhesions(two_feet, rows)
    for stages in (1, 2, 3):
        part = least_adhesions(two_feet, rows, stages=stages)
        np.testing.assert_allclose([d.adhesion_N for d in part], [d.adhesion_N for d in full], rtol=1e-15)
        assert_admissible(two_feet, part, rows)
