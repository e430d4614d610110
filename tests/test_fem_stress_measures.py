"""The finger's reported von Mises measures (volume average, node-averaged maximum, 99th
percentile, node mean) against closed-form answers."""

from __future__ import annotations

import numpy as np
import pytest

from softgrip_env.fem.mesh import build_finger_mesh
from softgrip_env.fem.model import FingerModel
from softgrip_env.fem.outputs import step_outputs, weighted_percentile
from softgrip_env.geometry.finger import FingerGeometry
from softgrip_env.materials import KE_575_U

SMALL = FingerGeometry(length_m=0.02, n_ribs=2)


def _analytic_von_mises(material, stretches) -> float:
    """Von Mises stress of the Ansys Yeoh law under F = diag(stretches), written out by hand:
    sigma_ii = (2/J) a J^(-2/3) (lam_i^2 - I1/3) + dU/dJ, the hydrostatic part dropping out."""
    lam = np.asarray(stretches, dtype=float)
    j = lam.prod()
    i1 = np.sum(lam**2)
    x = j ** (-2 / 3) * i1 - 3
    a = material.c10_pa + 2 * material.c20_pa * x + 3 * material.c30_pa * x**2
    dev = 2 / j * a * j ** (-2 / 3) * (lam**2 - i1 / 3)
    return float(np.sqrt(0.5 * ((dev[0] - dev[1]) ** 2 + (dev[1] - dev[2]) ** 2 + (dev[2] - dev[0]) ** 2)))


def test_every_stress_measure_of_a_homogeneous_state_is_the_analytic_von_mises():
    """An affine deformation of the curved Q2 finger mesh gives the same stress everywhere, so
    the volume average, the node-averaged maximum (Gauss-point extrapolation and averaging), the
    99th percentile and the node mean all equal the closed-form von Mises stress (1e-8 relative;
    round-off is about 1e-13)."""
    mesh = build_finger_mesh(SMALL, "coarse", "hex27")
    model = FingerModel(mesh, KE_575_U)
    stretches = (1.12, 0.95, 1.03)
    u = mesh.nodes_m @ (np.diag(stretches) - np.eye(3)).T
    out = step_outputs(mesh, KE_575_U, model.kernel, u, 1.0, 0.0, None, ball_radius_m=0.025)
    expected = _analytic_von_mises(KE_575_U, stretches)
    for value in (out.vm_avg_pa, out.vm_max_pa, out.vm_p99_pa, out.vm_node_mean_pa):
        assert value == pytest.approx(expected, rel=1e-8)


def test_weighted_percentile_of_a_known_distribution():
    """Values 1..100 with weight 1 each: 99 % of the weight lies at or below 99, so the 0.99
    quantile is 99; giving the value 100 a weight of 99 puts half the weight on it (total 198),
    so the 0.51 quantile is 100 and the 0.49 quantile (97.02 of weight) is 98."""
    v = np.arange(1.0, 101.0)
    w = np.ones_like(v)
    assert weighted_percentile(v, w, 0.99) == 99.0
    w[-1] = 99.0
    assert weighted_percentile(v, w, 0.51) == 100.0
    assert weighted_percentile(v, w, 0.49) == 98.0
