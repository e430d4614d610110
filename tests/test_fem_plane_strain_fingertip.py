"""Claims about the plane-strain FEM of the fluid-filled fingertip and its check of the analytical model."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("skfem")

from softgrip_env.analytical.fluid_finger import FluidFinger, solve_loaded_state  # noqa: E402
from softgrip_env.fem.plane_strain_fingertip import (  # noqa: E402
    FEMConvergenceError,
    PlaneStrainFingertip,
    PlaneStrainFingertipConfig,
    plane_strain_modulus_pa,
    solve_fingertip_fem,
    yeoh_with_plane_strain_modulus,
)
from softgrip_env.units import MM, MPA  # noqa: E402

N_PER_MM = 1.0 / MM
"""One newton per millimetre in N/m."""

COARSE = PlaneStrainFingertipConfig(n_theta=16, n_radial=1, max_deflection_step_m=0.2 * MM)
"""A fast mesh for kernel and statics checks (results are not mesh-converged)."""


@pytest.fixture(scope="module")
def coarse_model():
    return PlaneStrainFingertip(COARSE)


@pytest.fixture(scope="module")
def coarse_loaded():
    """The coarse finger inflated to 0.01 MPa and pressed to about 0.15 N/mm."""
    return solve_fingertip_fem(COARSE, initial_pressure_pa=0.01 * MPA, max_load_n_per_m=0.15 * N_PER_MM)


def _random_state(model: PlaneStrainFingertip, amplitude_m: float, seed: int) -> np.ndarray:
    u = np.random.default_rng(seed).normal(scale=amplitude_m, size=model.n_dofs)
    u[model.fixed_dofs] = 0.0
    return u


# ------------------------------------------------------------------------------------------- kernels


def test_default_wall_has_the_analytical_models_plane_strain_modulus():
    """The default Yeoh wall stretches in plane strain like the analytical membrane law with E = 1 MPa:
    E0 / (1 - nu0^2) = 4 C10 / (1 - nu0) = 1 MPa. Tolerance 1e-12: closed-form constants."""
    material = PlaneStrainFingertipConfig().material
    assert plane_strain_modulus_pa(material) == pytest.approx(FluidFinger().young_modulus_pa, rel=1e-12)
    assert material.c20_pa == 0.0 and material.c30_pa == 0.0
    assert plane_strain_modulus_pa(yeoh_with_plane_strain_modulus(2.5 * MPA)) == pytest.approx(2.5 * MPA, rel=1e-12)


def test_reference_cavity_area_is_the_quarter_disc(coarse_model):
    """The enclosed-area integral of the undeformed inner surface is pi (R - t/2)^2 / 4. Tolerance 1e-6:
    the isoparametric quadratic arcs deviate from the circle by O(dtheta^4) (16 elements here)."""
    area = coarse_model.fluid_area(np.zeros(coarse_model.n_dofs), derivatives=False)
    assert area == pytest.approx(0.25 * math.pi * COARSE.inner_radius_m**2, rel=1e-6)


def test_undeformed_wall_is_stress_free(coarse_model):
    """At zero displacement the hyperelastic wall has zero internal force (F = I, P = 0). Tolerance:
    exact zero up to the rounding of P(I) (1e-12 N/m)."""
    f, _ = coarse_model.wall_force_and_tangent(np.zeros(coarse_model.n_dofs), tangent=False)
    assert np.max(np.abs(f)) < 1e-12


def test_wall_tangent_is_the_derivative_of_the_internal_force(coarse_model):
    """K du equals the central difference of f_int along du (consistent Newton tangent). Tolerance 1e-5
    relative: central-difference truncation at a 1e-8 m perturbation of a 1e-5 m state."""
    u = _random_state(coarse_model, 1e-5, seed=1)
    du = _random_state(coarse_model, 1e-8, seed=2)
    f_plus, _ = coarse_model.wall_force_and_tangent(u + du, tangent=False)
    f_minus, _ = coarse_model.wall_force_and_tangent(u - du, tangent=False)
    _, K = coarse_model.wall_force_and_tangent(u)
    np.testing.assert_allclose(0.5 * (f_plus - f_minus), K @ du, rtol=0, atol=1e-5 * np.abs(K @ du).max())


def test_internal_force_is_the_gradient_of_the_strain_energy(coarse_model):
    """f_int . du equals the central difference of the wall energy (total-Lagrangian consistency).
    Tolerance 1e-6 relative: finite-difference truncation."""
    u = _random_state(coarse_model, 1e-5, seed=3)
    du = _random_state(coarse_model, 1e-8, seed=4)
    f, _ = coarse_model.wall_force_and_tangent(u, tangent=False)
    de = coarse_model.wall_energy_j_per_m(u + du) - coarse_model.wall_energy_j_per_m(u - du)
    assert 0.5 * de == pytest.approx(f @ du, rel=1e-6)


def test_area_gradient_is_the_pressure_load_on_the_free_dofs(coarse_model):
    """Virtual work: p dA/du equals the follower pressure force p int N (t_y, -t_x) dS0 on every free dof
    (they differ only by end terms at the fixed axis and clamp dofs). Tolerance 1e-12 of the largest
    force: both are exact quadratures of the same polynomial."""
    u = _random_state(coarse_model, 1e-4, seed=9)
    pressure_pa = 0.02 * MPA
    _, g, _ = coarse_model.fluid_area(u, hessian=False)
    f_p = coarse_model.pressure_load(u, pressure_pa)
    free = coarse_model.free_dofs
    scale = np.abs(f_p).max()
    np.testing.assert_allclose(pressure_pa * g[free], f_p[free], rtol=0, atol=1e-12 * scale)


def test_area_gradient_and_hessian_are_the_derivatives_of_the_area(coarse_model):
    """dA/du . du and d2A/du2 du equal central differences of A and dA/du. A is quadratic in u, so the
    differences are exact up to rounding: tolerance 1e-8 relative."""
    u = _random_state(coarse_model, 1e-4, seed=5)
    du = _random_state(coarse_model, 1e-6, seed=6)
    _, g, H = coarse_model.fluid_area(u)
    a_plus, g_plus, _ = coarse_model.fluid_area(u + du)
    a_minus, g_minus, _ = coarse_model.fluid_area(u - du)
    assert 0.5 * (a_plus - a_minus) == pytest.approx(g @ du, rel=1e-8)
    np.testing.assert_allclose(0.5 * (g_plus - g_minus), H @ du, rtol=0, atol=1e-8 * np.abs(H @ du).max())


def test_contact_tangent_is_the_derivative_of_the_contact_force(coarse_model):
    """With the plate 5e-6 m into the bottom of the wall, K_c du equals the central difference of the
    penalty force. Tolerance 1e-5 relative: finite-difference truncation of the softplus."""
    u = _random_state(coarse_model, 1e-7, seed=7)
    du = _random_state(coarse_model, 1e-10, seed=8)
    plate_y = -COARSE.outer_radius_m + 5e-6
    f_plus = coarse_model.contact(u + du, plate_y, tangent=False)[0]
    f_minus = coarse_model.contact(u - du, plate_y, tangent=False)[0]
    _, K, reaction, _ = coarse_model.contact(u, plate_y)
    assert reaction > 0.0
    np.testing.assert_allclose(0.5 * (f_plus - f_minus), K @ du, rtol=0, atol=1e-5 * np.abs(K @ du).max())


# ------------------------------------------------------------------------------------------ solutions


def test_zero_plate_displacement_carries_no_load_and_has_no_contact_width(coarse_loaded):
    """The first step (b = 0) is the inflated finger just touching the plate: zero width, and a load
    that is zero but for the tail of the smoothed penalty (below 1e-3 N/m, 1e-5 of 0.1 N/mm)."""
    assert coarse_loaded.vertical_deflection_m[0] == 0.0
    assert abs(coarse_loaded.load_n_per_m[0]) < 1e-3
    assert coarse_loaded.semi_contact_width_m[0] == 0.0


def test_inflation_keeps_the_initial_pressure_and_enlarges_the_cavity(coarse_loaded):
    """Before loading, the Lagrange multiplier starts at the initial pressure and the inflated cavity
    is larger than the undeformed one."""
    assert coarse_loaded.fluid_pressure_pa[0] == 0.01 * MPA
    assert coarse_loaded.initial_area_m2 > coarse_loaded.reference_area_m2


def test_fluid_area_is_conserved_in_every_loaded_step(coarse_loaded):
    """The incompressible fluid keeps the inflated area in every converged step: the area constraint
    is solved to 1e-12 relative (tolerance 1e-11 leaves room for the rounding of the integral)."""
    np.testing.assert_allclose(coarse_loaded.fluid_area_m2, coarse_loaded.initial_area_m2, rtol=1e-11)


def test_load_width_and_pressure_grow_as_the_plate_rises(coarse_loaded):
    """Pressing further raises the plate load and the fluid pressure at every step, and the contact
    width at every step once it spans more than the first surface element (narrower contacts are
    below the mesh resolution: 16 elements, about 0.5 mm at the bottom)."""
    assert np.all(np.diff(coarse_loaded.load_n_per_m) > 0.0)
    assert np.all(np.diff(coarse_loaded.fluid_pressure_pa) > 0.0)
    widths = coarse_loaded.semi_contact_width_m
    resolved = widths[widths > 0.6 * MM]
    assert resolved.size >= 3
    assert np.all(np.diff(resolved) > 0.0), widths


def test_rigid_cover_is_in_vertical_equilibrium(coarse_loaded):
    """Global statics of the last step: the load on the cover (half of W) equals the fluid thrust on
    the cover, p (R - t/2), minus the wall's pull on the cover at the clamp. The plate reaction, the
    multiplier and the clamp residual come from different parts of the code. Tolerance 1e-6 of W/2:
    the Newton residual bound (1e-9 mu0 t per dof) summed over the clamp."""
    model = PlaneStrainFingertip(COARSE)
    u = coarse_loaded.final_dofs_m
    p = coarse_loaded.fluid_pressure_pa[-1]
    pull = model.clamp_pull_n_per_m(u, p, coarse_loaded.plate_y_m[-1])
    half_load = 0.5 * coarse_loaded.load_n_per_m[-1]
    assert p * COARSE.inner_radius_m - pull == pytest.approx(half_load, rel=1e-6)


def test_penalty_penetration_is_negligible_against_the_compared_widths(coarse_loaded):
    """The plate penalty lets the wall sink into the plate by under 0.2 um: two orders of magnitude
    below the 0.02 mm uncertainty of the contact edge, so it does not affect the compared widths."""
    assert coarse_loaded.max_penetration_m.max() < 2e-7


def test_newton_failure_is_an_error_not_a_number():
    """With one Newton iteration allowed and no room to shorten the step, the solver raises
    FEMConvergenceError (a RuntimeError) instead of returning an unconverged state."""
    config = PlaneStrainFingertipConfig(
        n_theta=8,
        n_radial=1,
        max_newton_iterations=1,
        initial_deflection_step_m=0.5 * MM,
        max_deflection_step_m=0.5 * MM,
        min_deflection_step_m=0.5 * MM,
    )
    with pytest.raises(FEMConvergenceError):
        solve_fingertip_fem(config, initial_pressure_pa=0.0, max_load_n_per_m=0.1 * N_PER_MM)
    assert issubclass(FEMConvergenceError, RuntimeError)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"wall_thickness_m": 0.0}, "wall_thickness_m"),
        ({"wall_thickness_m": 10.0 * MM}, "wall_thickness_m"),
        ({"radius_m": -1.0}, "radius_m"),
        ({"n_theta": 2}, "n_theta"),
        ({"n_radial": 0}, "n_radial"),
        ({"bottom_refinement": 0.5}, "bottom_refinement"),
        ({"contact_stiffness_pa_per_m": -1.0}, "contact_stiffness_pa_per_m"),
        ({"min_deflection_step_m": 1.0 * MM, "max_deflection_step_m": 0.1 * MM}, "min_deflection_step_m"),
    ],
)
def test_bad_fem_config_raises_value_error_naming_the_field(kwargs, name):
    """Bad geometry, mesh or solver settings raise ValueError naming the field."""
    with pytest.raises(ValueError, match=name):
        PlaneStrainFingertipConfig(**kwargs)


def test_bad_pressure_or_load_raises_value_error_naming_it():
    """A negative initial pressure or a non-positive target load is rejected by name."""
    with pytest.raises(ValueError, match="initial_pressure_pa"):
        solve_fingertip_fem(COARSE, initial_pressure_pa=-1.0, max_load_n_per_m=1.0)
    with pytest.raises(ValueError, match="max_load_n_per_m"):
        solve_fingertip_fem(COARSE, initial_pressure_pa=0.0, max_load_n_per_m=0.0)


# ----------------------------------------------------------------------- against the analytical model


def test_fem_reproduces_the_paper_trend_that_initial_pressure_narrows_the_contact():
    """Independently of the paper's force balance, the FEM finger with 0.02 MPa initial pressure has a
    narrower contact and a smaller deflection than the unpressurised one at 0.1-0.4 N/mm."""
    config = PlaneStrainFingertipConfig(n_theta=24, n_radial=1)
    loads = np.array([0.1, 0.2, 0.3, 0.4]) * N_PER_MM
    results = [
        solve_fingertip_fem(config, initial_pressure_pa=p, max_load_n_per_m=loads[-1]) for p in (0.0, 0.02 * MPA)
    ]
    widths = [np.interp(loads, r.load_n_per_m, r.semi_contact_width_m) for r in results]
    deflections = [np.interp(loads, r.load_n_per_m, r.vertical_deflection_m) for r in results]
    assert np.all(widths[1] < widths[0])
    assert np.all(deflections[1] < deflections[0])


def test_contact_width_is_mesh_converged_to_a_few_percent():
    """Halving the element size (24 x 1 to 48 x 2 elements) changes the semi contact width at 0.2-0.5 N/mm
    by under 5 %: the default mesh is adequate for a 15 % comparison."""
    loads = np.array([0.2, 0.35, 0.5]) * N_PER_MM
    coarse, fine = (
        solve_fingertip_fem(c, initial_pressure_pa=0.01 * MPA, max_load_n_per_m=loads[-1])
        for c in (PlaneStrainFingertipConfig(n_theta=24, n_radial=1), PlaneStrainFingertipConfig())
    )
    w_coarse = np.interp(loads, coarse.load_n_per_m, coarse.semi_contact_width_m)
    w_fine = np.interp(loads, fine.load_n_per_m, fine.semi_contact_width_m)
    np.testing.assert_allclose(w_coarse, w_fine, rtol=0.05)


@pytest.fixture(scope="module")
def default_mesh_runs():
    """FEM on the default mesh for the paper's four initial pressures, up to 0.5 N/mm (about 20 s)."""
    return {
        p: solve_fingertip_fem(PlaneStrainFingertipConfig(), initial_pressure_pa=p, max_load_n_per_m=0.5 * N_PER_MM)
        for p in (0.0, 0.005 * MPA, 0.01 * MPA, 0.02 * MPA)
    }


def test_analytic_contact_width_is_within_15_percent_of_fem_from_0_15_to_0_5_n_per_mm(default_mesh_runs):
    """Where it holds: for all four initial pressures and loads of 0.15-0.5 N/mm, the
    analytical semi contact width (paper balance, E = plane-strain modulus of the FEM wall) is within
    15 % of the plane-strain FEM's (measured: from about 0.10-0.12 N/mm up; 0.15 N/mm leaves a margin).
    At the lightest loads it is not (next test)."""
    finger = FluidFinger()
    loads = np.linspace(0.15, 0.5, 8) * N_PER_MM
    for p, fem in default_mesh_runs.items():
        w_fem = np.interp(loads, fem.load_n_per_m, fem.semi_contact_width_m)
        w_model = np.array(
            [solve_loaded_state(finger, initial_pressure_pa=p, load_n_per_m=w).semi_contact_width_m for w in loads]
        )
        np.testing.assert_allclose(w_model, w_fem, rtol=0.15, err_msg=f"p1 = {p} Pa")


def test_analytic_model_overestimates_contact_width_where_wall_bending_carries_the_load(default_mesh_runs):
    """Where they part: without initial pressure the membrane model has no stiffness at first contact
    (W ~ b^2), while the 2 mm wall (t/R = 0.2) resists flattening by bending, so at 0.02 N/mm the
    analytical semi contact width exceeds the FEM's by more than 50 %."""
    fem = default_mesh_runs[0.0]
    load = 0.02 * N_PER_MM
    w_fem = np.interp(load, fem.load_n_per_m, fem.semi_contact_width_m)
    w_model = solve_loaded_state(FluidFinger(), initial_pressure_pa=0.0, load_n_per_m=load).semi_contact_width_m
    assert w_model > 1.5 * w_fem


# ------------------------------------------------------------------------------ the comparison study


@pytest.fixture(scope="module")
def coarse_validation():
    from softgrip_env.experiments.fingertip_validation import FingertipValidationConfig, run_fingertip_validation

    return run_fingertip_validation(FingertipValidationConfig.coarse())


def test_agreement_onset_is_the_load_after_the_last_disagreement():
    """The reported onset is the first load from which every larger load agrees, not the first load
    that happens to agree (a later excursion resets it), and NaN if the last load disagrees."""
    from softgrip_env.experiments.fingertip_validation import agreement_onset

    loads = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    assert agreement_onset(loads, np.array([0.5, 0.1, 0.3, 0.1, -0.1]), 0.15) == 4.0
    assert agreement_onset(loads, np.array([0.1, 0.1, 0.1, 0.1, 0.1]), 0.15) == 1.0
    assert math.isnan(agreement_onset(loads, np.array([0.1, 0.1, 0.1, 0.1, 0.2]), 0.15))


def test_comparison_table_holds_the_two_models_at_the_same_loads(coarse_validation):
    """Each row pairs the analytical solution and the FEM curve interpolated at the same load, for a
    FEM wall whose plane-strain modulus is the analytical E. Tolerance 1e-12: same deterministic solves."""
    v = coarse_validation
    config = v.config
    assert plane_strain_modulus_pa(config.fem_config.material) == pytest.approx(config.finger.young_modulus_pa)
    i, j = 1, 2
    state = solve_loaded_state(
        config.finger, initial_pressure_pa=v.initial_pressures_pa[i], load_n_per_m=v.loads_n_per_m[j]
    )
    assert v.analytic_semi_contact_width_m[i, j] == pytest.approx(state.semi_contact_width_m, rel=1e-12)
    fem = solve_fingertip_fem(
        config.fem_config, initial_pressure_pa=v.initial_pressures_pa[i], max_load_n_per_m=v.loads_n_per_m[-1]
    )
    w_fem = np.interp(v.loads_n_per_m[j], fem.load_n_per_m, fem.semi_contact_width_m)
    assert v.fem_semi_contact_width_m[i, j] == pytest.approx(w_fem, rel=1e-12)
    np.testing.assert_allclose(
        v.relative_difference, v.analytic_semi_contact_width_m / v.fem_semi_contact_width_m - 1.0, rtol=1e-15
    )


def test_validation_outputs_have_the_documented_columns_and_round_trip(coarse_validation, tmp_path):
    """fingertip_validation.csv has one row per (pressure, load) with the documented columns in edge units,
    converting back to the SI arrays (1e-11, 12 significant digits), and a manifest with the onsets."""
    import csv
    import json

    from softgrip_env.experiments import fingertip_validation as fv

    v = coarse_validation
    fv.write_validation_outputs(v, tmp_path, plots=False)
    with open(tmp_path / fv.CSV_NAME, newline="") as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == fv.CSV_COLUMNS
    data = np.array(rows[1:], dtype=float)
    assert data.shape == (v.relative_difference.size, len(fv.CSV_COLUMNS))
    np.testing.assert_allclose(data[:, 3] * MM, v.fem_semi_contact_width_m.ravel(), rtol=1e-11)
    np.testing.assert_allclose(data[:, 4], v.relative_difference.ravel(), rtol=1e-11, atol=1e-13)
    manifest = json.loads((tmp_path / fv.MANIFEST_NAME).read_text())
    assert set(manifest["agreement_from_load_n_per_mm"]) == {"0", "0.02"}
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([fv.CSV_NAME, fv.MANIFEST_NAME])


def test_validation_figure_is_written_as_png(coarse_validation, tmp_path):
    """The comparison plot (widths and their difference against load) is a PNG file."""
    pytest.importorskip("matplotlib")
    from softgrip_env.experiments import fingertip_validation as fv

    path = fv.plot_validation(coarse_validation, tmp_path / fv.FIGURE_NAME)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
