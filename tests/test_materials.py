"""Tests of the Yeoh hyperelastic law (softgrip_env.materials)."""

from __future__ import annotations

import numpy as np
import pytest

from softgrip_env.materials import KE_575_U, Yeoh, drucker_stability, nominal_stress_pa, von_mises_pa

# A deliberately "rich" law: all three Yeoh terms and all three volumetric terms active, so that
# every branch of the derivatives is exercised.
RICH = Yeoh(c10_pa=0.5e6, c20_pa=0.08e6, c30_pa=-0.004e6, d1_per_pa=2e-8, d2_per_pa=1e-7, d3_per_pa=3e-7)


def _random_deformations(n: int, amplitude: float, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    F = np.eye(3) + amplitude * rng.standard_normal((n, 3, 3))
    # keep det F > 0 (flip the sign of a row where needed)
    flip = np.linalg.det(F) < 0
    F[flip, 0, :] *= -1
    return F


def test_first_piola_is_the_derivative_of_the_strain_energy():
    """P = dW/dF: central differences of W agree to 1e-7 relative (the FD truncation error at
    h = 1e-6 on O(1) strains is about 1e-10; round-off on W ~ 1e6 Pa gives about 1e-8)."""
    F = _random_deformations(20, 0.3)
    P = RICH.first_piola_pa(F)
    h = 1e-6
    fd = np.zeros_like(P)
    for i in range(3):
        for j in range(3):
            e = np.zeros((3, 3))
            e[i, j] = h
            fd[:, i, j] = (RICH.strain_energy_density_j_m3(F + e) - RICH.strain_energy_density_j_m3(F - e)) / (2 * h)
    assert np.max(np.abs(P - fd)) <= 1e-7 * np.max(np.abs(P))


def test_tangent_is_the_derivative_of_the_first_piola_stress():
    """A = dP/dF: central differences of P agree to 1e-7 relative (same error budget as above)."""
    F = _random_deformations(20, 0.3, seed=1)
    A = RICH.tangent_pa(F)
    h = 1e-6
    fd = np.zeros_like(A)
    for k in range(3):
        for L in range(3):
            e = np.zeros((3, 3))
            e[k, L] = h
            fd[:, :, :, k, L] = (RICH.first_piola_pa(F + e) - RICH.first_piola_pa(F - e)) / (2 * h)
    assert np.max(np.abs(A - fd)) <= 1e-7 * np.max(np.abs(A))


def test_tangent_has_major_symmetry():
    """A hyperelastic tangent is a second derivative of W, so A_iJkL = A_kLiJ (round-off only)."""
    A = RICH.tangent_pa(_random_deformations(10, 0.4, seed=2))
    assert np.allclose(A, np.einsum("...ijkl->...klij", A), rtol=0, atol=1e-9 * np.abs(A).max())


def test_reference_state_is_stress_free_and_has_zero_energy():
    """W(I) = 0 and P(I) = 0 exactly (to round-off) for the Ansys form."""
    F = np.eye(3)[None]
    assert RICH.strain_energy_density_j_m3(F)[0] == pytest.approx(0.0, abs=1e-6)
    assert np.max(np.abs(RICH.first_piola_pa(F))) <= 1e-6


def test_tangent_at_rest_is_isotropic_linear_elasticity_with_mu_2c10_and_k_2_over_d1():
    """At F = I the tangent is the Hooke tensor with mu0 = 2 C10 and K0 = 2/D1 (exact)."""
    A = RICH.tangent_pa(np.eye(3))
    mu, k = 2 * RICH.c10_pa, 2 / RICH.d1_per_pa
    lam = k - 2 * mu / 3
    d = np.eye(3)
    hooke = lam * np.einsum("ij,kl->ijkl", d, d) + mu * (
        np.einsum("ik,jl->ijkl", d, d) + np.einsum("il,jk->ijkl", d, d)
    )
    assert np.allclose(A, hooke, rtol=0, atol=1e-9 * mu)


def test_energy_and_stress_are_frame_indifferent():
    """W(QF) = W(F) and P(QF) = Q P(F) for a rotation Q (objectivity), to round-off."""
    F = _random_deformations(8, 0.3, seed=3)
    c, s = np.cos(0.7), np.sin(0.7)
    Q = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ np.array([[1, 0, 0], [0, c, s], [0, -s, c]])
    QF = Q @ F
    assert np.allclose(RICH.strain_energy_density_j_m3(QF), RICH.strain_energy_density_j_m3(F), rtol=1e-12)
    assert np.allclose(RICH.first_piola_pa(QF), Q @ RICH.first_piola_pa(F), rtol=0, atol=1e-8 * RICH.c10_pa)


@pytest.mark.parametrize(
    ("mode", "stretches", "lateral"),
    [
        ("uniaxial", lambda s: (s, s**-0.5, s**-0.5), 2),
        ("equibiaxial", lambda s: (s, s, s**-2), 2),
        ("planar", lambda s: (s, 1.0, 1.0 / s), 2),
    ],
)
def test_nominal_stress_curves_match_the_tensor_stress_of_the_same_isochoric_deformation(mode, stretches, lateral):
    """The closed-form curve equals (sigma_11 - sigma_free)/lam from the 3D Cauchy stress at J = 1:
    the hydrostatic pressure that makes the free direction traction-free drops out of that
    difference, so two independent derivations must agree to round-off (1e-10 relative)."""
    lam = np.linspace(0.5, 3.0, 26)
    F = np.zeros((lam.size, 3, 3))
    for n, s in enumerate(lam):
        F[n] = np.diag(stretches(s))
    sigma = RICH.cauchy_stress_pa(F)
    expected = (sigma[:, 0, 0] - sigma[:, lateral, lateral]) / lam
    got = nominal_stress_pa(RICH, mode, lam)
    assert np.allclose(got, expected, rtol=1e-10, atol=1e-10 * RICH.c10_pa)


def test_uniaxial_curve_has_initial_slope_three_mu0():
    """Incompressible small-strain limit: dP/dlam at lam = 1 is E0 = 3 mu0 = 6 C10 (to O(h^2))."""
    h = 1e-5
    slope = (nominal_stress_pa(RICH, "uniaxial", 1 + h) - nominal_stress_pa(RICH, "uniaxial", 1 - h)) / (2 * h)
    assert slope == pytest.approx(6 * RICH.c10_pa, rel=1e-8)


def test_scaling_all_constants_scales_stress_and_tangent():
    """W is linear in (C_i0, 1/D_k): scaling the law by k scales P and A by k exactly."""
    F = _random_deformations(5, 0.3, seed=4)
    k = 7.3
    s = RICH.scaled(k)
    assert np.allclose(s.first_piola_pa(F), k * RICH.first_piola_pa(F), rtol=1e-12, atol=0)
    assert np.allclose(s.tangent_pa(F), k * RICH.tangent_pa(F), rtol=1e-12, atol=1e-6)


def test_from_poisson_ratio_reproduces_the_requested_small_strain_moduli():
    """D1 = 2/K0 with K0 from (mu0, nu0): the derived nu0 and E0 = 2 mu0 (1 + nu0) come back."""
    m = Yeoh.from_poisson_ratio(c10_pa=0.3e6, poisson_ratio=0.45)
    assert m.initial_poisson_ratio == pytest.approx(0.45, rel=1e-12)
    assert m.initial_youngs_modulus_pa == pytest.approx(2 * 0.6e6 * 1.45, rel=1e-12)


def test_von_mises_of_uniaxial_stress_is_its_magnitude_and_of_pure_shear_is_sqrt3_tau():
    """Textbook values: sigma_vm = |sigma| in uniaxial stress, sqrt(3) tau in pure shear."""
    s = np.zeros((2, 3, 3))
    s[0, 0, 0] = -4.0
    s[1, 0, 1] = s[1, 1, 0] = 2.0
    assert np.allclose(von_mises_pa(s), [4.0, 2.0 * np.sqrt(3.0)], rtol=1e-14)


def test_positive_constants_are_drucker_stable_everywhere():
    """With C10, C20, C30 >= 0 every mode's true stress is increasing: stable on (0.1, 10)."""
    m = Yeoh(c10_pa=1e5, c20_pa=1e4, c30_pa=1e3, d1_per_pa=1e-7)
    assert drucker_stability(m).is_stable


def test_negative_c30_limits_stability_where_the_true_stress_peaks():
    """A strongly negative C30 makes the uniaxial true stress peak and fall; the reported upper
    limit must sit at that peak, found here by finite differences of lam * P(lam) (to the
    check's sampling resolution, 0.2 %)."""
    m = Yeoh(c10_pa=1e5, c20_pa=0.0, c30_pa=-2e3, d1_per_pa=1e-7)
    report = drucker_stability(m, stretch_range=(0.5, 6.0), n_points=8001)
    hi = report.stable_range["uniaxial"][1]
    lam = np.linspace(1.01, 6.0, 200001)
    sigma = lam * nominal_stress_pa(m, "uniaxial", lam)
    peak = lam[np.argmax(sigma)]
    assert hi == pytest.approx(peak, rel=2e-3)
    assert not report.is_stable


def test_identified_ke575u_is_stable_over_the_strains_of_the_finger():
    """The shipped set must be Drucker-stable well beyond the finger's strains: equibiaxial
    stretch 0.6..2.0 and uniaxial/planar 0.3..3 cover the walls' ballooning with margin."""
    r = drucker_stability(KE_575_U)
    assert r.stable_range["equibiaxial"][0] < 0.6 and r.stable_range["equibiaxial"][1] > 2.0
    for mode in ("uniaxial", "planar"):
        assert r.stable_range[mode][0] < 0.3 and r.stable_range[mode][1] > 3.0


def test_identified_ke575u_has_the_density_of_the_paper():
    """Jo & Ngu (2024) give 1210 kg/m^3 for KE-575-U."""
    assert KE_575_U.density_kg_m3 == 1210.0


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"c10_pa": -1.0, "d1_per_pa": 1e-8}, "c10_pa"),
        ({"c10_pa": 1e5, "d1_per_pa": 0.0}, "d1_per_pa"),
        ({"c10_pa": 1e5, "d1_per_pa": 1e-8, "d2_per_pa": -1.0}, "d2_per_pa"),
        ({"c10_pa": 1e5, "d1_per_pa": 1e-8, "c20_pa": float("nan")}, "c20_pa"),
        ({"c10_pa": 1e5, "d1_per_pa": 1e-8, "density_kg_m3": 0.0}, "density_kg_m3"),
    ],
)
def test_invalid_constants_raise_value_error_naming_the_parameter(kwargs, name):
    """Bad input raises ValueError whose message names the parameter."""
    with pytest.raises(ValueError, match=name):
        Yeoh(**kwargs)


def test_invalid_mode_and_stretch_raise_value_error():
    """Unknown modes and non-positive stretches are rejected by name."""
    with pytest.raises(ValueError, match="mode"):
        nominal_stress_pa(RICH, "shear", 1.2)
    with pytest.raises(ValueError, match="stretch"):
        nominal_stress_pa(RICH, "uniaxial", [1.0, -0.5])
    with pytest.raises(ValueError, match="poisson_ratio"):
        Yeoh.from_poisson_ratio(c10_pa=1e5, poisson_ratio=0.5)
