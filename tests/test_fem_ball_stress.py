"""The elastic steel ball's stress solve against a closed-form state."""

from __future__ import annotations

import numpy as np
import pytest

from softgrip_env.fem.ball_stress import solve_ball_stress


def _sphere_samples(n: int) -> np.ndarray:
    """``n`` nearly equal-area unit vectors on the sphere (Fibonacci lattice)."""
    k = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * k / n)
    theta = np.pi * (1 + 5**0.5) * k
    return np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], axis=1)


def test_surface_traction_of_a_uniaxial_stress_gives_that_stress_in_the_ball():
    """A ball whose surface carries the traction of the uniform stress sigma0 e_z e_z
    (t = sigma0 n_z e_z, as 20,000 equal-area point forces) is in that uniform state: the von
    Mises stress is sigma0 everywhere. The volume and node averages match to 2 % and the peak to
    6 % (the point forces, about 20 per surface facet, make the surface layer slightly uneven);
    the loads are in equilibrium, so the minimal support carries nothing (1e-9 N)."""
    radius = 0.025
    n = _sphere_samples(20000)
    area = 4 * np.pi * radius**2 / n.shape[0]
    sigma0 = 1e6
    forces = (sigma0 * n[:, 2] * area)[:, None] * np.array([0.0, 0.0, 1.0])
    out = solve_ball_stress(radius, n * radius, forces, support="contact", nrefs=3)
    assert out.vm_volume_avg_pa == pytest.approx(sigma0, rel=0.02)
    assert out.vm_node_avg_pa == pytest.approx(sigma0, rel=0.02)
    assert out.vm_max_pa == pytest.approx(sigma0, rel=0.06)
    assert np.abs(out.reaction_n).max() < 1e-9


def test_bad_ball_arguments_are_named():
    """Support mode, radius and Poisson's ratio are checked with their names."""
    with pytest.raises(ValueError, match="support"):
        solve_ball_stress(0.025, np.zeros((0, 3)), np.zeros((0, 3)), support="glued")
    with pytest.raises(ValueError, match="radius_m"):
        solve_ball_stress(-1.0, np.zeros((0, 3)), np.zeros((0, 3)))
    with pytest.raises(ValueError, match="poisson"):
        solve_ball_stress(0.025, np.zeros((0, 3)), np.zeros((0, 3)), poisson=0.5)
