"""Behaviour of the nonlinear solver and the sweep runner on a small two-rib finger (coarse mesh)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from softgrip_env.fem import checkpoint
from softgrip_env.fem.linear_solvers import make_linear_solver
from softgrip_env.fem.mesh import build_finger_mesh
from softgrip_env.fem.model import FingerModel
from softgrip_env.fem.solver import NewtonSettings, NewtonSolver, NonConvergenceError
from softgrip_env.fem.sweep_config import DEFAULT_PRESSURES_PA, SweepConfig
from softgrip_env.fem.sweep_files import CSV_COLUMNS
from softgrip_env.fem.sweep_runner import run_and_write, run_pressure_sweep
from softgrip_env.geometry.finger import FingerGeometry
from softgrip_env.materials import Yeoh
from softgrip_env.provenance import RECORD_KEYS

SMALL = FingerGeometry(length_m=0.02, n_ribs=2)
MATERIAL = Yeoh.from_poisson_ratio(c10_pa=0.2e6, c20_pa=0.02e6, c30_pa=-0.8e3, poisson_ratio=0.49)
"""A silicone soft enough that the short finger bends visibly at a few kPa."""


def _config(**kw) -> SweepConfig:
    base = dict(geometry=SMALL, material=MATERIAL, mesh="coarse", pressures_pa=(10e3, 20e3))
    base.update(kw)
    return SweepConfig(**base)


@pytest.fixture(scope="module")
def small_model():
    return FingerModel(build_finger_mesh(SMALL, "coarse", "hex27"), MATERIAL)


FREE_PRESSURES_PA = (4e3, 8e3)


@pytest.fixture(scope="module")
def free_small():
    """One free sweep of the small finger shared by several tests (with nodal fields)."""
    return run_pressure_sweep(_config(pressures_pa=FREE_PRESSURES_PA), keep_fields=True)


def test_newton_converges_quadratically_near_the_solution(small_model):
    """Exact tangent => quadratic convergence: in the asymptotic range (|R|/|f| below 1e-2 and
    above the round-off floor) every iteration satisfies r_next <= C r^2 with C = 100 (the
    constant measured here varies between 0.03 and 21 from one iteration to the next, because
    the residual norm mixes stiff volumetric and soft bending modes); a Newton converging only
    linearly, even at a rate of 0.1, fails this at r = 1e-3. The history is the one logged."""
    solver = NewtonSolver(small_model, make_linear_solver("auto"), NewtonSettings(residual_rtol=1e-10))
    state = solver.initial_state()
    state, _ = solver.advance(state, 4e3)
    _, _, log = solver.solve_increment(state, 6e3, state.u_free)
    r = log.residual_ratios
    pairs = [(a, b) for a, b in zip(r, r[1:], strict=False) if a < 1e-2 and b > 1e-13]
    assert len(pairs) >= 2, r
    for a, b in pairs:
        assert b <= 100 * a * a, r
    assert log.step_lengths[-1] == 1.0


def test_small_pressure_response_matches_an_independent_linear_elastic_solve():
    """At 20 Pa the nonlinear finger is linear: its tip displacement equals that of a
    small-strain linear-elastic solve of the same mesh, assembled independently with
    scikit-fem's form language (Hooke with mu0 = 2 C10, K0 = 2/D1, deviatoric and bulk parts on
    the same quadratures as the FEM; pressure on the reference chamber faces), within 1 % (the
    geometric nonlinearity at 20 Pa is of order 1e-4)."""
    from scipy.sparse.linalg import spsolve
    from skfem import Basis, BilinearForm, ElementVector, FacetBasis, LinearForm, asm, condense
    from skfem.helpers import ddot, div, dot, sym_grad, trace

    from softgrip_env.fem.mesh import INTORDER, INTORDER_REDUCED, _element_class

    p = 20.0
    res = run_pressure_sweep(_config(pressures_pa=(p,), element="hex20"))
    tip_nl = res.steps[0].outputs.tip_displacement_m
    mesh = res.mesh

    elem = ElementVector(_element_class("hex20")())
    basis = Basis(mesh.skfem_mesh, elem, intorder=INTORDER)
    basis_vol = Basis(mesh.skfem_mesh, elem, intorder=INTORDER_REDUCED)
    mu = MATERIAL.initial_shear_modulus_pa
    bulk = MATERIAL.initial_bulk_modulus_pa

    @BilinearForm
    def deviatoric(u, v, w):
        eu, ev = sym_grad(u), sym_grad(v)
        return 2 * mu * (ddot(eu, ev) - trace(eu) * trace(ev) / 3)

    @BilinearForm
    def volumetric(u, v, w):
        return bulk * div(u) * div(v)

    # the same split and quadratures as the FEM: deviatoric 3^3 points, volumetric 2^3 points
    K = asm(deviatoric, basis) + asm(volumetric, basis_vol)

    @LinearForm
    def chamber_pressure(v, w):
        return -p * dot(w.n, v)  # traction -p n, n out of the silicone

    f = asm(chamber_pressure, FacetBasis(mesh.skfem_mesh, elem, facets=mesh.cavity.facets, intorder=INTORDER))
    clamp = basis.get_dofs(lambda X: np.abs(X[2]) < 1e-9).all()
    sym = basis.get_dofs(lambda X: np.abs(X[1]) < 1e-9).all("u^2")
    u = np.zeros(basis.N)
    Kc, fc, _, free = condense(K, f, D=np.union1d(clamp, sym))
    u[free] = spsolve(Kc.tocsc(), fc)
    tip_lin = u[basis.nodal_dofs[:, mesh.tip_node]]
    assert np.linalg.norm(tip_nl - tip_lin) <= 0.01 * np.linalg.norm(tip_lin)


def test_uniform_stiffness_scale_maps_pressure_exactly(free_small):
    """Scaling law: material k C at pressure k p deforms exactly like C at p (W and the load are
    linear in the constants and in p); tip displacements agree to the solver tolerance (1e-6)."""
    k = 2.5
    a = free_small
    b = run_pressure_sweep(_config(material=MATERIAL.scaled(k), pressures_pa=(FREE_PRESSURES_PA[0] * k,)))
    ta, tb = a.steps[0].outputs.tip_displacement_m, b.steps[0].outputs.tip_displacement_m
    assert np.linalg.norm(ta - tb) <= 1e-6 * np.linalg.norm(ta)
    assert b.steps[0].outputs.vm_max_pa == pytest.approx(k * a.steps[0].outputs.vm_max_pa, rel=1e-6)


def test_pressure_bends_the_finger_towards_the_gripper_axis_monotonically(free_small):
    """The strain-limiting base is at x = 0 facing the axis: pressure moves the tip to +x, and
    more pressure moves it further; the symmetric half model keeps tip_dy = 0."""
    dx = [st.outputs.tip_displacement_m[0] for st in free_small.steps]
    assert dx[0] > 0 and dx[1] > dx[0]
    assert all(st.outputs.tip_displacement_m[1] == 0.0 for st in free_small.steps)


def test_non_convergence_cuts_steps_then_names_the_pressure_reached_and_writes_no_csv(tmp_path):
    """With a one-iteration budget Newton must fail; the increments are cut down to the minimum,
    and the error names the last converged pressure. No CSV or JSON appears."""
    settings = NewtonSettings(max_iterations=1, initial_increment_pa=2e3, min_increment_pa=500.0)
    cfg = _config(newton=settings, pressures_pa=(5e3,))
    out = tmp_path / "sweep.csv"
    with pytest.raises(NonConvergenceError, match=r"converged up to 0 Pa") as info:
        run_and_write(cfg, out, progress=False)
    assert info.value.pressure_reached_pa == 0.0
    assert info.value.pressure_target_pa < 1e3  # it did cut 2 kPa down below 1 kPa first
    assert not out.exists() and not out.with_suffix(".json").exists()


def test_interrupted_sweep_resumes_from_its_last_converged_pressure(tmp_path, monkeypatch, free_small):
    """Kill a sweep after its first pressure; the rerun starts from the checkpoint and gives the
    same rows as an uninterrupted run (to the solver tolerance, 1e-6 relative)."""
    cfg = _config(pressures_pa=FREE_PRESSURES_PA)
    out = tmp_path / "sweep.csv"
    reference = free_small
    real_advance = NewtonSolver.advance
    calls = {"n": 0}

    def dying_advance(self, state, target):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real_advance(self, state, target)

    monkeypatch.setattr(NewtonSolver, "advance", dying_advance)
    with pytest.raises(KeyboardInterrupt):
        run_and_write(cfg, out, progress=False)
    assert not out.exists()
    assert checkpoint.checkpoint_path_for(out).exists()
    monkeypatch.setattr(NewtonSolver, "advance", real_advance)
    result = run_and_write(cfg, out, progress=False)
    assert result.resumed_from_pa == FREE_PRESSURES_PA[0]
    assert not checkpoint.checkpoint_path_for(out).exists()
    for a, b in zip(result.steps, reference.steps, strict=True):
        ta, tb = a.outputs.tip_displacement_m, b.outputs.tip_displacement_m
        assert np.linalg.norm(ta - tb) <= 1e-6 * np.linalg.norm(tb)


@pytest.mark.parametrize("damage", ["truncated", "wrong_shape"])
def test_a_corrupt_checkpoint_is_set_aside_and_the_sweep_starts_over(tmp_path, damage, free_small):
    """A checkpoint that cannot be used (cut short, or arrays of another mesh) is moved to
    ``<name>.corrupt`` with a warning naming it, and the sweep runs from the start to the same
    rows as a clean run (1e-6 relative), instead of failing on every rerun."""
    cfg = _config(pressures_pa=FREE_PRESSURES_PA)
    out = tmp_path / "sweep.csv"
    ckpt = checkpoint.checkpoint_path_for(out)
    solver = NewtonSolver(FingerModel(build_finger_mesh(SMALL, "coarse", "hex27"), MATERIAL), make_linear_solver())
    state = solver.initial_state()
    if damage == "wrong_shape":
        state.u_free = np.zeros(17)
    checkpoint.save_checkpoint(ckpt, cfg, state, [])
    if damage == "truncated":
        ckpt.write_bytes(ckpt.read_bytes()[:200])
    with pytest.warns(checkpoint.CorruptCheckpointWarning, match="sweep.csv.checkpoint.npz"):
        result = run_and_write(cfg, out, progress=False)
    assert result.resumed_from_pa is None
    assert ckpt.with_name(ckpt.name + ".corrupt").exists()
    for a, b in zip(result.steps, free_small.steps, strict=True):
        ta, tb = a.outputs.tip_displacement_m, b.outputs.tip_displacement_m
        assert np.linalg.norm(ta - tb) <= 1e-6 * np.linalg.norm(tb)


def test_sweep_files_have_the_agreed_columns_and_a_relative_path_provenance(tmp_path, free_small):
    """The CSV header is exactly the agreed column list; rows ascend in pressure; the JSON sidecar
    records mesh, dofs, solver, timings, versions and commit, and holds no absolute paths."""
    out = tmp_path / "free.csv"
    free_small.write(out)
    lines = out.read_text().splitlines()
    assert tuple(lines[0].split(",")) == CSV_COLUMNS
    p = [float(line.split(",")[2]) for line in lines[1:]]
    assert p == [4.0, 8.0]
    assert lines[1].split(",")[1] == ""  # spacing_mm empty for free bending
    meta = json.loads(out.with_suffix(".json").read_text())
    for key in ("config", "mesh", "solver", "timings", "versions", *RECORD_KEYS, "sources_modified"):
        assert key in meta
    assert meta["mesh"]["n_dofs"] > 0 and meta["solver"]["linear"]
    text = out.with_suffix(".json").read_text()
    assert str(tmp_path) not in text and '"/' not in text


def test_ball_sweep_contact_pushes_the_finger_away_from_the_ball(free_small):
    """With the ball placed just beyond the small finger's free reach at the first pressure, contact
    begins before the second; the contact force on the finger points away from the ball (-x) and
    holds the tip back; before contact the rows equal the free sweep's (to 1e-9: the ball changes
    nothing until it is touched)."""
    from softgrip_env.fem.identification import skin_gap_m

    mesh = free_small.mesh
    depth, radius = 0.018, 0.008  # a 16 mm ball beside the short finger's distal half
    spacing = None
    for rs in np.linspace(0.0081, 0.014, 591):
        c = np.array([rs, 0.0, -depth])
        g0, g1 = (skin_gap_m(mesh, u, c, radius) for u in free_small.fields)
        if g0 > 0 > g1 and min(g0, -g1) > 0.2 * (g0 - g1):
            spacing = float(rs)
            break
    assert spacing is not None
    ball = run_pressure_sweep(
        _config(
            pressures_pa=FREE_PRESSURES_PA,
            radial_spacing_m=spacing,
            ball_center_depth_m=depth,
            ball_diameter_m=2 * radius,
        )
    )
    assert [st.outputs.in_contact for st in ball.steps] == [False, True]
    a, b = ball.steps[0].outputs.tip_displacement_m, free_small.steps[0].outputs.tip_displacement_m
    assert np.linalg.norm(a - b) <= 1e-9 * np.linalg.norm(b)
    touched = ball.steps[1].outputs
    assert touched.contact_force_n[0] < 0
    assert touched.tip_displacement_m[0] < free_small.steps[1].outputs.tip_displacement_m[0]


def test_superlu_fallback_solves_the_newton_system_like_pardiso(small_model):
    """The no-MKL fallback and the default backend give the same Newton step (1e-8 relative)
    from the symmetric (upper-triangle) storage the solver uses without friction."""
    rng = np.random.default_rng(5)
    u = 2e-5 * rng.standard_normal(small_model.n_free)
    ev = small_model.evaluate(u, 30e3, None, tangent=True)
    mat = small_model.matrix(ev)
    a = make_linear_solver("auto").solve(mat, -ev.residual, symmetric_upper=ev.symmetric)
    b = make_linear_solver("superlu").solve(mat, -ev.residual, symmetric_upper=ev.symmetric)
    assert np.linalg.norm(a - b) <= 1e-8 * np.linalg.norm(a)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"pressures_pa": (10e3, 5e3)}, "pressures_pa"),
        ({"pressures_pa": ()}, "pressures_pa"),
        ({"mesh": "medium"}, "mesh"),
        ({"friction_coefficient": -0.1}, "friction_coefficient"),
        ({"radial_spacing_m": 0.02}, "radial_spacing_m"),
        ({"solver": "mumps"}, "solver"),
    ],
)
def test_invalid_sweep_configuration_raises_value_error_naming_the_parameter(kwargs, name):
    """Bad configuration values are rejected by name before any meshing."""
    with pytest.raises(ValueError, match=name):
        _config(**kwargs)


def test_default_pressures_are_the_papers_twelve_steps():
    """The paper's pressure steps, as it lists them (Jo & Ngu 2024: 5 to 60 kPa in 5 kPa steps), in Pa."""
    papers_steps_pa = (5e3, 10e3, 15e3, 20e3, 25e3, 30e3, 35e3, 40e3, 45e3, 50e3, 55e3, 60e3)
    assert DEFAULT_PRESSURES_PA == papers_steps_pa


def test_solver_and_thread_environment_variables_are_validated_under_their_own_names(monkeypatch):
    """A bad SOFTGRIP_FEM_SOLVER or SOFTGRIP_FEM_THREADS is refused naming the variable; "auto" in
    the variable means the automatic choice (it used to recurse without end)."""
    from softgrip_env.fem.assembly import assembly_threads
    from softgrip_env.fem.linear_solvers import LinearSolver, make_linear_solver

    monkeypatch.setenv("SOFTGRIP_FEM_SOLVER", "auto")
    assert isinstance(make_linear_solver(), LinearSolver)
    monkeypatch.setenv("SOFTGRIP_FEM_SOLVER", "mumps")
    with pytest.raises(ValueError, match="SOFTGRIP_FEM_SOLVER='mumps'"):
        make_linear_solver()
    monkeypatch.setenv("SOFTGRIP_FEM_THREADS", "0")
    with pytest.raises(ValueError, match="SOFTGRIP_FEM_THREADS='0'"):
        assembly_threads()
    monkeypatch.setenv("SOFTGRIP_FEM_THREADS", "3")
    assert assembly_threads() == 3


def test_a_stalled_line_search_cuts_the_increment_after_the_guards_iterations(small_model, monkeypatch):
    """With the stall guard on, an increment whose line search keeps rejecting the Newton step
    (alpha below stall_step_length) is given up after stall_iterations iterations, not after
    max_iterations; with the guard off (the default) it runs the full budget."""
    from softgrip_env.fem import solver as solver_module

    def stalled(self, u, du, pressure_pa, contact, evk):
        return 0.0, evk

    monkeypatch.setattr(solver_module.NewtonSolver, "_line_search", stalled)
    messages = {}
    for guard in (0, 3):
        settings = NewtonSettings(max_iterations=12, stall_iterations=guard)
        solver = NewtonSolver(small_model, make_linear_solver("auto"), settings)
        state = solver.initial_state()
        with pytest.raises(solver_module._IncrementFailed) as info:
            solver.solve_increment(state, 2e3, state.u_free)
        messages[guard] = str(info.value)
    assert "stalled for 3 iterations" in messages[3]
    assert "no convergence in 12 iterations" in messages[0]


def test_the_stall_guard_off_leaves_a_sweeps_fingerprint_as_it_was():
    """Sweeps solved before the guard existed keep their fingerprints: the guard enters the
    fingerprint only when it is on."""
    off, on = _config(), _config(newton=NewtonSettings(stall_iterations=3))
    assert "stall_iterations" not in off.to_dict()["newton"]
    assert on.to_dict()["newton"]["stall_iterations"] == 3 and on.fingerprint() != off.fingerprint()
    with pytest.raises(ValueError, match="stall_iterations"):
        NewtonSettings(stall_iterations=True)


class _CubicSprings:
    """A three-dof hardening spring chain, R(u; p) = K u + c u^3 - p f: the smallest problem with
    the solver's model interface, so that the increment logic is tested in milliseconds."""

    n_free = 3

    def __init__(self):
        self.k = np.array([[2.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]]) * 1e3  # N/m
        self.c = 1e7  # N/m^3
        self.f = np.array([0.0, 0.0, 1e-3])  # m^2: the pressure's load on each dof per Pa

    def initial_contact_state(self):
        return None

    def evaluate(self, u, p, contact, tangent):
        from softgrip_env.fem.model import Evaluation

        r = self.k @ u + self.c * u**3 - p * self.f
        k = self.k + np.diag(3 * self.c * u**2) if tangent else None
        return Evaluation(
            valid=True, residual=r, load_norm=float(np.linalg.norm(p * self.f)), k_data=k, symmetric=False
        )

    def matrix(self, ev):
        from scipy import sparse

        return sparse.csr_matrix(ev.k_data)


def test_the_secant_retry_solves_an_increment_the_tangent_start_could_not_without_cutting_it(monkeypatch):
    """An increment that fails from the tangent predictor is, with ``secant_retry``, solved again
    from the secant extrapolation at the same pressure (no cut: every increment is the planned
    step); without it the failure halves the increment, again after each success, until the
    increment falls below ``min_increment_pa``. The failure is injected for starts made by the
    tangent predictor, so the claim is about the retry's logic only."""
    from softgrip_env.fem import solver as solver_module

    original = solver_module.NewtonSolver.solve_increment
    original_predict = solver_module.NewtonSolver._predict

    def predict(self, state, p_try, *, allow_tangent=True):
        guess, kind = original_predict(self, state, p_try, allow_tangent=allow_tangent)
        self._last_kind = kind
        return guess, kind

    def fail_from_tangent(self, start, pressure_pa, u_guess):
        if self._last_kind == "tangent":
            raise solver_module._IncrementFailed("injected failure from the tangent start")
        return original(self, start, pressure_pa, u_guess)

    monkeypatch.setattr(solver_module.NewtonSolver, "_predict", predict)
    monkeypatch.setattr(solver_module.NewtonSolver, "solve_increment", fail_from_tangent)

    def run(retry: bool) -> list[float]:
        settings = NewtonSettings(initial_increment_pa=1e3, min_increment_pa=300.0, growth=1.0, secant_retry=retry)
        solver = NewtonSolver(_CubicSprings(), make_linear_solver("superlu"), settings)
        state, ends = solver.initial_state(), []
        for target in (1e3, 2e3, 3e3, 4e3):
            state, logs = solver.advance(state, target)
            ends += [lg.pressure_pa for lg in logs]
        return ends

    assert run(True) == [1e3, 2e3, 3e3, 4e3]
    with pytest.raises(NonConvergenceError, match="injected failure"):
        run(False)


def test_the_secant_retry_off_leaves_a_sweeps_fingerprint_as_it_was():
    """Sweeps solved before the retry existed keep their fingerprints: it enters the fingerprint
    only when it is on; a non-bool is refused by name."""
    off, on = _config(), _config(newton=NewtonSettings(secant_retry=True))
    assert "secant_retry" not in off.to_dict()["newton"]
    assert on.to_dict()["newton"]["secant_retry"] is True and on.fingerprint() != off.fingerprint()
    with pytest.raises(ValueError, match="secant_retry"):
        NewtonSettings(secant_retry=1)
