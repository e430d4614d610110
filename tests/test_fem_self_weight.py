"""The FEM finger hanging under its own weight at zero pressure (the dead body-force load)."""

from __future__ import annotations

import numpy as np
import pytest

from softgrip_env.fem.mesh import build_finger_mesh
from softgrip_env.fem.model import FingerModel
from softgrip_env.fem.self_weight import solve_self_weight
from softgrip_env.geometry import FingerGeometry, ribbed_mesh
from softgrip_env.materials import KE_575_U
from softgrip_env.units import GRAVITY_M_S2


@pytest.fixture(scope="module")
def coarse_model():
    return FingerModel(build_finger_mesh(FingerGeometry(), "coarse"), KE_575_U)


def test_gravity_load_adds_up_to_the_weight_of_the_ribbed_solid(coarse_model):
    """The consistent nodal loads sum to rho g V of the finger, V taken from the independent
    triangle mesh of the same geometry (both exact for this piecewise-planar solid up to the
    tip arc's discretisation: 0.5 %)."""
    res = solve_self_weight(coarse_model)
    expected = ribbed_mesh(FingerGeometry()).volume * KE_575_U.density_kg_m3 * GRAVITY_M_S2
    assert res.weight_n == pytest.approx(expected, rel=5e-3)
    assert res.residual_ratio <= 1e-8


def test_hanging_finger_curls_inward_and_its_droop_is_linear_in_gravity(coarse_model):
    """The mass centroid sits outboard of the strain-limiting base, so the weight bends the tip
    towards the gripper axis (+x) and the finger lengthens (-z); the droop is about 1 mm, small
    against the 62 mm length, so halving g halves it within 3 % (measured 1.2 %: the geometric
    and material nonlinearity of the thin rib walls at this load)."""
    full = solve_self_weight(coarse_model)
    half = solve_self_weight(coarse_model, gravity_m_s2=np.array([0.0, 0.0, -GRAVITY_M_S2 / 2]))
    assert full.tip_disp_m[0] > 0 and full.tip_disp_m[2] < 0
    assert half.tip_disp_m[0] == pytest.approx(full.tip_disp_m[0] / 2, rel=3e-2)


def test_self_weight_rejects_a_non_positive_density(coarse_model):
    with pytest.raises(ValueError, match="density_kg_m3"):
        solve_self_weight(coarse_model, density_kg_m3=0.0)
