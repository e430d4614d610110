"""The FEM code against its golden coarse-mesh set, and what those runs must satisfy physically.

Every sweep of :data:`softgrip_env.fem.shipped.GOLDEN` is solved again with the current code and
compared with the CSV shipped in ``tests/golden/fem`` (written by ``scripts/run_fem_sweep.py
--golden``): a change to the FEM that moves a shipped number fails here, and the shipped data
must be regenerated with it. The same runs check the free ball's equilibrium and the remaining
self-contact overlap.
"""

from __future__ import annotations

import csv
import functools
from pathlib import Path

import numpy as np
import pytest

from softgrip_env import units
from softgrip_env.fem.shipped import GOLDEN
from softgrip_env.fem.sweep import run_pressure_sweep
from softgrip_env.geometry.gripper import GripperGeometry

GOLDEN_DIR = Path(__file__).resolve().parent / "golden" / "fem"

RELATIVE_TOL = 1e-6
"""Newton stops at |R| <= 1e-8 |f_pressure|, so two runs of the same code agree to about 1e-8 in
displacement even when the linear solver's round-off differs (thread count, library build);
1e-6 leaves room for that and is far below any physical change (the CSV keeps 7 digits)."""

ZERO_FLOOR = 1e-3
"""Column magnitudes below 1e-3 of their unit (1 um, 1e-3 kPa, 1e-3 N) are round-off zeros here
(e.g. the free ball's net vertical force without gravity, about 1e-13 N): the relative tolerance
is applied to at least this scale, so two round-off zeros compare equal."""

NOT_COMPARED = ("case", "newton_iterations", "wall_s")
"""Columns that are labels or depend on the machine rather than on the solution."""


def _read(path: Path) -> list[dict]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


@functools.cache
def _solve(spec):
    """The golden sweep ``spec`` solved with the current code (once per test session)."""
    return run_pressure_sweep(spec.config())


@pytest.fixture(scope="module", params=GOLDEN, ids=lambda s: s.golden_name)
def golden_run(request):
    spec = request.param
    return spec, _solve(spec), _read(GOLDEN_DIR / spec.golden_name)


SELF_CONTACT = [s for s in GOLDEN if s.config().self_contact]
FREE_BALL = [s for s in GOLDEN if s.ball == "free"]


def test_current_code_reproduces_the_golden_sweep(golden_run):
    """Each numeric column of every row matches the shipped golden CSV to 1e-6 relative (of
    the column's largest magnitude, at least ZERO_FLOOR, so that columns crossing zero are
    compared fairly)."""
    spec, result, shipped = golden_run
    rows = result.csv_rows()
    assert [r["pressure_kpa"] for r in rows] == pytest.approx([float(r["pressure_kpa"]) for r in shipped])
    for col in shipped[0]:
        if col in NOT_COMPARED:
            continue
        new = np.array([float(r[col]) if r[col] != "" else np.nan for r in rows])
        old = np.array([float(r[col]) if r[col] != "" else np.nan for r in shipped])
        scale = max(np.nanmax(np.abs(old), initial=0.0), ZERO_FLOOR)
        assert np.allclose(new, old, rtol=0, atol=RELATIVE_TOL * scale, equal_nan=True), (spec.golden_name, col)


@pytest.mark.parametrize("spec", SELF_CONTACT, ids=lambda s: s.golden_name)
def test_self_contact_leaves_the_walls_overlapping_less_than_two_percent_of_their_thickness(spec):
    """Physical load case: at every converged pressure up to 60 kPa the largest remaining
    overlap of the facing rib walls is below 2 % of the 1 mm wall (the penalty's accuracy)."""
    result = _solve(spec)
    t = result.config.geometry.wall_thickness_m
    overlaps = [st.outputs.self_contact_overlap_max_m for st in result.steps]
    assert max(overlaps) > 0  # the walls do touch
    assert max(overlaps) < 0.02 * t


@pytest.mark.parametrize("spec", FREE_BALL, ids=lambda s: s.golden_name)
def test_free_ball_is_in_equilibrium(spec):
    """The free ball's forces balance: the three fingers' contact forces on it, the base plate's
    support and its weight (physical case) sum to zero along the gripper axis. Newton stops at
    |R| <= 1e-8 |f_pressure| (|f_pressure| below 10 N on the half model), and the ball's
    equation is 1/6 of the whole gripper's, so the sum is below 1e-6 N."""
    result = _solve(spec)
    g = GripperGeometry()
    weight = g.ball_mass_kg * units.GRAVITY_M_S2 if result.config.gravity else 0.0
    for st in result.steps:
        o = st.outputs
        assert o.in_contact
        on_ball_z = -g.n_fingers * o.contact_force_n[2]  # the fingers push the ball as it pushes them
        assert abs(on_ball_z + o.ball_plate_force_n - weight) < 1e-6, st.outputs.pressure_pa
        if result.config.gravity:
            assert o.ball_plate_force_n > 0  # at 25 kPa the ball still rests on the plate
