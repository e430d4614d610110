"""Claims about the analytical fluid-filled fingertip model (Subramaniam & Marappan 2014, Section II)."""

from __future__ import annotations

import math
import types

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from softgrip_env.analytical import fluid_finger
from softgrip_env.analytical.fluid_finger import (
    FluidFinger,
    FluidFingerSolveError,
    ForceBalance,
    InitialState,
    LoadedState,
    max_deflection_m,
    solve_initial_state,
    solve_load_sweep,
    solve_loaded_state,
    state_at_deflection,
)
from softgrip_env.units import MM, MPA

PAPER_PRESSURES_PA = tuple(p * MPA for p in (0.0, 0.005, 0.01, 0.02))
"""The paper's initial gauge pressures, 0, 0.005, 0.01 and 0.02 N/mm^2 (Pa)."""

N_PER_MM = 1.0 / MM
"""One newton per millimetre in N/m."""

LOADS_N_PER_M = tuple(w * N_PER_MM for w in (0.05, 0.1, 0.25, 0.5))
"""Loads across the documented 0-0.5 N/mm range (N/m)."""


def _green_area_m2(points: list[tuple[float, float]], arc: tuple[float, float, float, float, float]) -> float:
    """Area of a closed outline by Green's theorem: straight edges through ``points`` then one arc.

    ``arc = (cx, cy, r, tau0, tau1)`` is traversed from angle ``tau0`` to ``tau1``; the outline is
    ``points[0] -> ... -> points[-1] -> arc -> back to points[0]`` (arc start must be ``points[-1]``).
    Independent of the model's closed-form area expressions.
    """
    area = 0.0
    for (x0, y0), (x1, y1) in zip(points[:-1], points[1:], strict=True):
        area += 0.5 * (x0 * y1 - x1 * y0)
    cx, cy, r, tau0, tau1 = arc

    def integrand(tau: float) -> float:
        x, y = cx + r * math.cos(tau), cy + r * math.sin(tau)
        return 0.5 * (x * r * math.cos(tau) + y * r * math.sin(tau))

    area += quad(integrand, tau0, tau1, epsabs=0.0, epsrel=1e-13)[0]
    x_end, y_end = cx + r * math.cos(tau1), cy + r * math.sin(tau1)
    x_start, y_start = points[0]
    return area + 0.5 * (x_end * y_start - x_start * y_end)


def _initial_area_m2(finger: FluidFinger, state: InitialState) -> float:
    """Quarter area of the inflated outline O -> bottom -> arc about O1 -> M (Fig. 1)."""
    o1_y = -state.centre_shift_m
    arc = (0.0, o1_y, state.radius_m, -0.5 * math.pi, state.phi_rad)
    return _green_area_m2([(0.0, 0.0), (0.0, -state.depth_m)], arc)


def _loaded_area_m2(state: LoadedState) -> float:
    """Quarter area of the loaded outline O -> axis foot -> N -> arc about C -> M (Fig. 2)."""
    cx, cy = state.arc_centre_m
    depth = state.depth_m
    arc = (cx, cy, state.arc_radius_m, -0.5 * math.pi, -0.5 * math.pi + 2.0 * state.arc_half_angle_rad)
    return _green_area_m2([(0.0, 0.0), (0.0, -depth), (state.semi_contact_width_m, -depth)], arc)


def _arc_end_m(state: LoadedState) -> tuple[float, float]:
    cx, cy = state.arc_centre_m
    tau = -0.5 * math.pi + 2.0 * state.arc_half_angle_rad
    return cx + state.arc_radius_m * math.cos(tau), cy + state.arc_radius_m * math.sin(tau)


# ----------------------------------------------------------------------------------------- initial state


def test_zero_initial_pressure_leaves_the_semicircle_undeformed():
    """Without initial pressure there is no inflation: phi = 0, R1 = R, t1 = t, A1 = pi R^2 / 4.
    Tolerance 1e-14 relative: only floating-point rounding separates the values."""
    finger = FluidFinger()
    state = solve_initial_state(finger, 0.0)
    assert state.phi_rad == 0.0
    assert state.radius_m == pytest.approx(finger.radius_m, rel=1e-14)
    assert state.wall_thickness_m == pytest.approx(finger.wall_thickness_m, rel=1e-14)
    assert state.quarter_area_m2 == pytest.approx(0.25 * math.pi * finger.radius_m**2, rel=1e-14)


@pytest.mark.parametrize("pressure_pa", PAPER_PRESSURES_PA[1:])
def test_inflated_wall_is_in_equilibrium_with_the_paper_end_reaction(pressure_pa):
    """The inflated arc (Fig. 1) obeys Laplace's law Ft1 = p1 R1, its tangential force at M resolves
    to the paper's vertical reaction W1/2 = p1 R (Ft1 cos phi), and its length is l + Ft1 l / (t E)
    (equations (1), (2)). Tolerance 1e-12 relative: the phi root is solved to 1e-15 rad."""
    finger = FluidFinger()
    state = solve_initial_state(finger, pressure_pa)
    assert state.wall_tension_n_per_m == pytest.approx(pressure_pa * state.radius_m, rel=1e-12)
    assert state.wall_tension_n_per_m * math.cos(state.phi_rad) == pytest.approx(
        pressure_pa * finger.radius_m, rel=1e-12
    )
    l0 = finger.quarter_wall_length_m
    stretched = l0 + state.wall_tension_n_per_m * l0 / finger.membrane_stiffness_n_per_m
    assert state.wall_length_m == pytest.approx(stretched, rel=1e-12)
    assert state.wall_thickness_m * state.wall_length_m == pytest.approx(finger.wall_thickness_m * l0, rel=1e-12)


def test_small_initial_pressure_gives_phi_equal_to_the_linear_strain_term():
    """Linearising [phi] gives phi = p1 l / (t E) (the next term is (pi/4) phi^2). At p1 = 1e-4 MPa the
    strain term is 7.9e-4, so phi agrees with it to 1e-3 relative (the quadratic term is 6e-4)."""
    finger = FluidFinger()
    pressure_pa = 1e-4 * MPA
    expected_rad = pressure_pa * finger.quarter_wall_length_m / finger.membrane_stiffness_n_per_m
    assert solve_initial_state(finger, pressure_pa).phi_rad == pytest.approx(expected_rad, rel=1e-3)


@pytest.mark.parametrize("pressure_pa", PAPER_PRESSURES_PA)
def test_initial_area_formula_matches_the_inflated_outline(pressure_pa):
    """The paper's [A1] (sector about O1 plus triangle O O1 M) equals the area enclosed by the inflated
    outline, integrated independently by Green's theorem. Tolerance 1e-12: quadrature accuracy."""
    finger = FluidFinger()
    state = solve_initial_state(finger, pressure_pa)
    assert state.quarter_area_m2 == pytest.approx(_initial_area_m2(finger, state), rel=1e-12)


def test_higher_initial_pressure_inflates_more():
    """More pumped-in fluid stretches the wall: phi, R1, OO1 and A1 rise and t1 falls with p1."""
    finger = FluidFinger()
    states = [solve_initial_state(finger, p) for p in PAPER_PRESSURES_PA]
    for before, after in zip(states[:-1], states[1:], strict=True):
        assert after.phi_rad > before.phi_rad
        assert after.radius_m > before.radius_m
        assert after.centre_shift_m > before.centre_shift_m
        assert after.quarter_area_m2 > before.quarter_area_m2
        assert after.wall_thickness_m < before.wall_thickness_m


# ------------------------------------------------------------------------------------------ loaded state


@pytest.mark.parametrize("pressure_pa", PAPER_PRESSURES_PA)
def test_zero_load_gives_zero_deflection_and_zero_contact_width(pressure_pa):
    """With no applied load the finger touches the plate at a point (b = 0, w = 0)."""
    state = solve_loaded_state(FluidFinger(), initial_pressure_pa=pressure_pa, load_n_per_m=0.0)
    assert state.vertical_deflection_m == 0.0
    assert state.semi_contact_width_m == 0.0


@pytest.mark.parametrize("pressure_pa", PAPER_PRESSURES_PA)
def test_zero_deflection_reproduces_the_inflated_state(pressure_pa):
    """The loaded model at b = 0 is the initial state: free arc = inflated arc (R2 = R1,
    2 alpha = 90 deg + phi), p_r = p1, Ft = Ft1, and the balance gives zero applied load. This is what
    the tangential-force reading of [phi] buys (module docstring). Tolerance 1e-12 relative, and a
    zero load within 1e-12 of the initial thrust 2 p1 R: rounding of the phi root."""
    finger = FluidFinger()
    initial = solve_initial_state(finger, pressure_pa)
    state = state_at_deflection(finger, initial_pressure_pa=pressure_pa, vertical_deflection_m=0.0)
    assert state.semi_contact_width_m == 0.0
    assert state.arc_radius_m == pytest.approx(initial.radius_m, rel=1e-12)
    assert 2.0 * state.arc_half_angle_rad == pytest.approx(0.5 * math.pi + initial.phi_rad, rel=1e-12)
    assert state.fluid_pressure_pa == pytest.approx(pressure_pa, rel=1e-12, abs=1e-9)
    assert state.wall_tension_n_per_m == pytest.approx(initial.wall_tension_n_per_m, rel=1e-12, abs=1e-12)
    assert abs(state.load_n_per_m) <= 1e-12 * max(2.0 * pressure_pa * finger.radius_m, 1.0)


@pytest.mark.parametrize("pressure_pa", PAPER_PRESSURES_PA)
@pytest.mark.parametrize("force_balance", list(ForceBalance))
def test_fluid_area_is_conserved_in_every_solved_loaded_state(pressure_pa, force_balance):
    """The incompressible fluid keeps its area. The loaded outline (flat contact,
    arc tangent to the plate at N through M) is integrated by Green's theorem, independently of
    [A-deform], and compared with the inflated outline: equal to 1e-9 relative. The arc must also
    end at the fixed wall end M = (R, 0) (to 1e-12 R)."""
    finger = FluidFinger()
    initial_area = _initial_area_m2(finger, solve_initial_state(finger, pressure_pa))
    states = solve_load_sweep(
        finger, initial_pressure_pa=pressure_pa, loads_n_per_m=LOADS_N_PER_M, force_balance=force_balance
    )
    for state in states:
        assert _loaded_area_m2(state) == pytest.approx(initial_area, rel=1e-9)
        x_end, y_end = _arc_end_m(state)
        assert x_end == pytest.approx(finger.radius_m, abs=1e-12 * finger.radius_m)
        assert y_end == pytest.approx(0.0, abs=1e-12 * finger.radius_m)


@settings(max_examples=25, deadline=None)
@given(
    pressure_mpa=st.floats(min_value=0.0, max_value=0.05),
    load_n_per_mm=st.floats(min_value=1e-4, max_value=2.0),
)
def test_area_and_force_balance_hold_anywhere_in_the_operating_range(pressure_mpa, load_n_per_mm):
    """For any initial pressure up to 0.05 MPa and load up to 2 N/mm (well inside the model's capacity),
    the solved state conserves the fluid area (1e-9, Green's theorem) and meets the paper's [balance]
    W1 + W2 = 2 (Ft sin 2 alpha + p_r w) with the tip balance p_r = Ft / R2 (1e-9 relative)."""
    finger = FluidFinger()
    pressure_pa = pressure_mpa * MPA
    load_n_per_m = load_n_per_mm * N_PER_MM
    state = solve_loaded_state(finger, initial_pressure_pa=pressure_pa, load_n_per_m=load_n_per_m)
    initial_area = _initial_area_m2(finger, solve_initial_state(finger, pressure_pa))
    assert _loaded_area_m2(state) == pytest.approx(initial_area, rel=1e-9)
    total = 2.0 * (
        state.wall_tension_n_per_m * math.sin(2.0 * state.arc_half_angle_rad)
        + state.fluid_pressure_pa * state.semi_contact_width_m
    )
    assert total == pytest.approx(2.0 * pressure_pa * finger.radius_m + load_n_per_m, rel=1e-9)
    assert state.fluid_pressure_pa * state.arc_radius_m == pytest.approx(state.wall_tension_n_per_m, rel=1e-12)


@pytest.mark.parametrize("pressure_pa", PAPER_PRESSURES_PA)
def test_wall_tension_follows_the_linear_elastic_law_of_the_stretched_wall(pressure_pa):
    """[Ft]: Ft = t E (l2 - l) / l with l2 = w + 2 alpha R2 the flat plus arc length of the quarter, and
    the wall thins as t2 = l t / l2 (constant wall volume). Tolerance 1e-12: rounding only."""
    finger = FluidFinger()
    state = solve_loaded_state(finger, initial_pressure_pa=pressure_pa, load_n_per_m=LOADS_N_PER_M[2])
    l0 = finger.quarter_wall_length_m
    length = state.semi_contact_width_m + 2.0 * state.arc_half_angle_rad * state.arc_radius_m
    assert state.wall_length_m == pytest.approx(length, rel=1e-12)
    tension = finger.membrane_stiffness_n_per_m * (length - l0) / l0
    assert state.wall_tension_n_per_m == pytest.approx(tension, rel=1e-12)
    assert state.wall_stress_pa == pytest.approx(tension * length / (l0 * finger.wall_thickness_m), rel=1e-12)


@pytest.mark.parametrize("pressure_pa", PAPER_PRESSURES_PA)
def test_paper_balance_is_the_fluid_pressure_rise_over_the_full_cover_width(pressure_pa):
    """With p_r = Ft / R2 and R - w = R2 sin 2 alpha, the paper's [balance] reduces to the cover carrying
    the fluid thrust over its whole width: W2 = 2 R (p_r - p1). Tolerance 1e-9: the balance solve."""
    finger = FluidFinger()
    for load in LOADS_N_PER_M:
        state = solve_loaded_state(finger, initial_pressure_pa=pressure_pa, load_n_per_m=load)
        assert 2.0 * finger.radius_m * (state.fluid_pressure_pa - pressure_pa) == pytest.approx(load, rel=1e-9)


@pytest.mark.parametrize("pressure_pa", PAPER_PRESSURES_PA)
def test_membrane_balance_puts_plate_and_cover_in_vertical_equilibrium(pressure_pa):
    """In the membrane alternative the plate reacts the fluid pressure over the contact, W2 = 2 p_r w,
    and the rigid cover is in equilibrium under the load, the fluid thrust 2 R p_r and the pull of the
    wall at L and M: W2 = 2 R p_r - 2 Ft sin 2 alpha. Tolerance 1e-9: the balance solve."""
    finger = FluidFinger()
    for load in LOADS_N_PER_M:
        state = solve_loaded_state(
            finger, initial_pressure_pa=pressure_pa, load_n_per_m=load, force_balance=ForceBalance.MEMBRANE
        )
        assert 2.0 * state.fluid_pressure_pa * state.semi_contact_width_m == pytest.approx(load, rel=1e-9)
        cover = 2.0 * finger.radius_m * state.fluid_pressure_pa - 2.0 * state.wall_tension_n_per_m * math.sin(
            2.0 * state.arc_half_angle_rad
        )
        assert cover == pytest.approx(load, rel=1e-9)


# ------------------------------------------------------------------------------------- the paper's trends


@pytest.mark.parametrize("load_n_per_m", LOADS_N_PER_M)
def test_initial_pressure_reduces_contact_width_and_deflection_at_equal_load(load_n_per_m):
    """Paper Figs. 5 and 6: at the same normal load, a higher initial pressure gives
    a smaller semi contact width and a smaller vertical deflection (strictly, over 0..0.02 MPa)."""
    finger = FluidFinger()
    states = [solve_loaded_state(finger, initial_pressure_pa=p, load_n_per_m=load_n_per_m) for p in PAPER_PRESSURES_PA]
    widths = [s.semi_contact_width_m for s in states]
    deflections = [s.vertical_deflection_m for s in states]
    assert all(np.diff(widths) < 0.0), widths
    assert all(np.diff(deflections) < 0.0), deflections


@pytest.mark.parametrize("load_n_per_m", (0.0, *LOADS_N_PER_M))
def test_initial_pressure_raises_wall_stress_at_equal_load(load_n_per_m):
    """Paper Fig. 7: at the same normal load the wall stress is higher for a higher
    initial pressure (strictly, over 0..0.02 MPa)."""
    finger = FluidFinger()
    stresses = [
        solve_loaded_state(finger, initial_pressure_pa=p, load_n_per_m=load_n_per_m).wall_stress_pa
        for p in PAPER_PRESSURES_PA
    ]
    assert all(np.diff(stresses) > 0.0), stresses


def test_without_initial_pressure_wall_stress_grows_about_linearly_with_load():
    """Paper Fig. 7: at zero initial pressure the stress grows about linearly with
    load. The power-law exponent fitted over 0.05-0.5 N/mm must lie in [0.75, 1.25]: "about linear" read
    from a plot, a window that rejects square-root growth (0.5, as a membrane reaction would give) and
    quadratic growth (2). The slope falls slowly because sigma = W2 R2 / (2 R t2) and R2 shrinks."""
    finger = FluidFinger()
    loads = np.geomspace(0.05, 0.5, 8) * N_PER_MM
    states = solve_load_sweep(finger, initial_pressure_pa=0.0, loads_n_per_m=loads)
    stresses = np.array([s.wall_stress_pa for s in states])
    exponent = np.polyfit(np.log(loads), np.log(stresses), 1)[0]
    assert 0.75 <= exponent <= 1.25, exponent


@pytest.mark.parametrize("pressure_pa", PAPER_PRESSURES_PA)
def test_contact_width_deflection_and_stress_grow_with_load(pressure_pa):
    """Paper Figs. 5-7: semi contact width, deflection and wall stress all increase with the load."""
    loads = np.linspace(0.0, 0.5, 11) * N_PER_MM
    states = solve_load_sweep(FluidFinger(), initial_pressure_pa=pressure_pa, loads_n_per_m=loads)
    for name in ("semi_contact_width_m", "vertical_deflection_m", "wall_stress_pa"):
        values = np.array([getattr(s, name) for s in states])
        assert np.all(np.diff(values) > 0.0), (name, values)


def test_unpressurised_finger_has_no_initial_stiffness():
    """At p1 = 0 the semicircle is the largest area its wall length can hold, so flattening it at constant
    area stretches the wall only to second order in b and W2 ~ b^2: b grows as W2^(1/2) at small load.
    Exponent fitted over 1e-7..1e-6 N/mm; tolerance 0.01 covers the next-order term at that size."""
    loads = np.array([1e-7, 1e-6]) * N_PER_MM
    states = solve_load_sweep(FluidFinger(), initial_pressure_pa=0.0, loads_n_per_m=loads)
    b = np.array([s.vertical_deflection_m for s in states])
    assert np.log(b[1] / b[0]) / np.log(loads[1] / loads[0]) == pytest.approx(0.5, abs=0.01)


def test_initial_pressure_gives_a_finite_initial_stiffness():
    """With p1 > 0 the fluid pressure rises at first order in b (R2 drops while Ft stays ~Ft1), so
    W2 = 2 R (p_r - p1) is linear in b at small load: b ~ W2^1. Exponent over 1e-7..1e-6 N/mm, 0.01."""
    loads = np.array([1e-7, 1e-6]) * N_PER_MM
    states = solve_load_sweep(FluidFinger(), initial_pressure_pa=0.01 * MPA, loads_n_per_m=loads)
    b = np.array([s.vertical_deflection_m for s in states])
    assert np.log(b[1] / b[0]) / np.log(loads[1] / loads[0]) == pytest.approx(1.0, abs=0.01)


# -------------------------------------------------------------------------------------------- scaling


def test_solution_depends_on_modulus_only_through_pressure_and_load_over_modulus():
    """The wall law is linear in E: doubling E, p1 and W2 leaves the shape (b, w) unchanged and doubles
    the stress. Tolerance 1e-9 relative: both balances are solved to 1e-9."""
    soft = FluidFinger()
    stiff = FluidFinger(young_modulus_pa=2.0 * soft.young_modulus_pa)
    p, load = 0.01 * MPA, 0.25 * N_PER_MM
    a = solve_loaded_state(soft, initial_pressure_pa=p, load_n_per_m=load)
    b = solve_loaded_state(stiff, initial_pressure_pa=2.0 * p, load_n_per_m=2.0 * load)
    assert b.vertical_deflection_m == pytest.approx(a.vertical_deflection_m, rel=1e-9)
    assert b.semi_contact_width_m == pytest.approx(a.semi_contact_width_m, rel=1e-9)
    assert b.wall_stress_pa == pytest.approx(2.0 * a.wall_stress_pa, rel=1e-9)


def test_geometrically_similar_fingers_deform_similarly():
    """Scaling R and t by k at equal pressure and E, with the load per unit length scaled by k, scales
    b and w by k and leaves the stress unchanged (dimensional analysis). Tolerance 1e-9 relative."""
    k = 1.7
    small = FluidFinger()
    large = FluidFinger(radius_m=k * small.radius_m, wall_thickness_m=k * small.wall_thickness_m)
    p, load = 0.005 * MPA, 0.1 * N_PER_MM
    a = solve_loaded_state(small, initial_pressure_pa=p, load_n_per_m=load)
    b = solve_loaded_state(large, initial_pressure_pa=p, load_n_per_m=k * load)
    assert b.vertical_deflection_m == pytest.approx(k * a.vertical_deflection_m, rel=1e-9)
    assert b.semi_contact_width_m == pytest.approx(k * a.semi_contact_width_m, rel=1e-9)
    assert b.wall_stress_pa == pytest.approx(a.wall_stress_pa, rel=1e-9)


# ---------------------------------------------------------------------------------------- bad inputs


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"wall_thickness_m": 0.0}, "wall_thickness_m"),
        ({"wall_thickness_m": -1.0 * MM}, "wall_thickness_m"),
        ({"wall_thickness_m": 10.0 * MM}, "wall_thickness_m"),
        ({"wall_thickness_m": 12.0 * MM}, "wall_thickness_m"),
        ({"wall_thickness_m": float("nan")}, "wall_thickness_m"),
        ({"radius_m": 0.0}, "radius_m"),
        ({"radius_m": -5.0 * MM}, "radius_m"),
        ({"length_m": 0.0}, "length_m"),
        ({"young_modulus_pa": 0.0}, "young_modulus_pa"),
        ({"young_modulus_pa": float("inf")}, "young_modulus_pa"),
    ],
)
def test_bad_finger_parameters_raise_value_error_naming_them(kwargs, name):
    """Zero, negative or too large (t >= R) thickness and other bad parameters raise
    ValueError whose message names the parameter and gives its value."""
    with pytest.raises(ValueError, match=name) as info:
        FluidFinger(**kwargs)
    assert repr(next(iter(kwargs.values()))) in str(info.value)


@pytest.mark.parametrize("pressure_pa", [-1.0, float("nan"), 0.4 * MPA, 1.0 * MPA])
def test_bad_initial_pressure_raises_value_error_naming_it(pressure_pa):
    """Negative, non-finite or unsolvable (p1 >= 2 t E / R = 0.4 MPa here) initial pressures raise
    ValueError naming initial_pressure_pa."""
    with pytest.raises(ValueError, match="initial_pressure_pa"):
        solve_loaded_state(FluidFinger(), initial_pressure_pa=pressure_pa, load_n_per_m=1.0)


@pytest.mark.parametrize("load_n_per_m", [-1e-3, float("nan"), float("inf")])
def test_bad_load_raises_value_error_naming_it(load_n_per_m):
    """Negative or non-finite loads raise ValueError naming load_n_per_m."""
    with pytest.raises(ValueError, match="load_n_per_m"):
        solve_loaded_state(FluidFinger(), initial_pressure_pa=0.0, load_n_per_m=load_n_per_m)


def test_load_beyond_full_width_contact_raises_value_error_with_the_capacity():
    """The model holds until the contact spans the whole width (w = R at b_max); a larger load is outside
    it and raises ValueError naming load_n_per_m and the range, rather than returning a number."""
    finger = FluidFinger()
    capacity = state_at_deflection(
        finger, initial_pressure_pa=0.0, vertical_deflection_m=max_deflection_m(finger, 0.0)
    ).load_n_per_m
    with pytest.raises(ValueError, match=r"load_n_per_m=.*valid range \[0, "):
        solve_loaded_state(finger, initial_pressure_pa=0.0, load_n_per_m=1.01 * capacity)


def test_deflection_beyond_full_width_contact_raises_value_error():
    """A prescribed deflection beyond b_max (where w reaches R) is rejected by name."""
    finger = FluidFinger()
    with pytest.raises(ValueError, match="vertical_deflection_m"):
        state_at_deflection(
            finger, initial_pressure_pa=0.0, vertical_deflection_m=1.001 * max_deflection_m(finger, 0.0)
        )


def test_root_finder_failure_is_an_error_not_a_number(monkeypatch):
    """If brentq reports no convergence, the solver raises FluidFingerSolveError (a RuntimeError)
    instead of returning its last iterate."""

    def unconverged(f, a, b, **kwargs):
        return 0.5 * (a + b), types.SimpleNamespace(converged=False, flag="convergence error", iterations=200)

    monkeypatch.setattr(fluid_finger, "brentq", unconverged)
    with pytest.raises(FluidFingerSolveError, match="did not converge"):
        solve_loaded_state(FluidFinger(), initial_pressure_pa=0.01 * MPA, load_n_per_m=0.1 * N_PER_MM)
    assert issubclass(FluidFingerSolveError, RuntimeError)
