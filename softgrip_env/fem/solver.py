"""Newton-Raphson with an energy line search, adaptive load sub-stepping and step cutting.

For one load increment to pressure ``p`` the solver iterates::

    K(u_k) du = -R(u_k)
    u_{k+1} = u_k + alpha du,  alpha from the line search below
    converged when |R(u_{k+1})| <= rtol |f_p(u_{k+1})|, or, at the round-off floor, when
    |R| <= floor_rtol |f_p| and the update |alpha du| <= update_rtol |u|

(``f_p`` is the pressure load on the free dofs, which sets the residual's scale.)

Energy line search. Without friction ``R`` is the gradient of the total potential energy
``Pi``, so along the Newton direction ``g(alpha) = du . R(u + alpha du) = dPi/dalpha``. The
step length is a root of ``g`` in ``(0, 1]``, found by safeguarded regula falsi (Illinois),
stopped when ``|g(alpha)| <= eta |g(0)|``; a full step is taken whenever ``g(1) <= eta |g(0)|``
(always so near the solution, where Newton converges quadratically). States with an inverted
element (det F <= 0) count as "past the root". Residual-norm backtracking, the usual
alternative, crawls on these thin nearly incompressible walls: a rotating 1 mm wall makes the
linearised step stretch it spuriously by about theta^2/2 against a bulk modulus 50 times the
shear modulus, so the residual after a full step can be many times the load even though the
energy has fallen. With friction ``R`` is not a gradient; the same root search still gives a
good step along ``du``.

Load stepping. Increments start at ``initial_increment_pa``, grow by ``growth`` after an
increment that needed at most ``easy_iterations`` iterations, and are halved when Newton fails
(too many iterations, a non-finite residual, or no valid state on the search line). A failure
with an increment below ``min_increment_pa`` raises :class:`NonConvergenceError`, which names
the last converged pressure.

Predictor. Each increment starts from the tangent (Euler) predictor ``u + K^-1 (-R(u; p_new))``
with the factorisation of the last converged increment's final iteration, one back-substitution
(a tenth of a factorisation); without one (the first increment, after a failed one, or a
backend that keeps no factors) it extrapolates linearly from the last two converged states
(secant in pressure), else starts from the last state. Measured on the coarse mesh, the tangent
predictor takes 72 instead of 88 Newton iterations for a free sweep to 60 kPa and 87 instead of
107 for the physical free-ball case to 30 kPa, with the same solution (tip to 1e-6 mm; where
friction acts, the different increment sequence moves the contact force by up to 4e-5 relative,
the path dependence of the regularised friction law).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from softgrip_env import units
from softgrip_env.fem.linear_solvers import LinearSolver
from softgrip_env.fem.model import ContactHistory, Evaluation, FingerModel


class NonConvergenceError(RuntimeError):
    """Newton failed even with the smallest allowed load increment.

    Attributes:
        pressure_reached_pa: last pressure at which the solution converged (Pa).
        pressure_target_pa: the pressure the failing increment was heading for (Pa).
    """

    def __init__(self, message: str, pressure_reached_pa: float, pressure_target_pa: float):
        super().__init__(message)
        self.pressure_reached_pa = pressure_reached_pa
        self.pressure_target_pa = pressure_target_pa


@dataclass(frozen=True, kw_only=True)
class NewtonSettings:
    """Tolerances and step control.

    Attributes:
        residual_rtol: convergence when |R| <= residual_rtol * |f_pressure| (dimensionless).
        floor_rtol: looser residual bound accepted once the update stagnates (dimensionless).
        update_rtol: the update counts as stagnant when |alpha du| <= update_rtol |u|
            (dimensionless).
        max_iterations: Newton iterations per increment before cutting it (dimensionless count).
        line_search_eta: stop the line search when |g(alpha)| <= eta |g(0)| (dimensionless).
        line_search_max_evaluations: residual evaluations per line search (dimensionless count).
        initial_increment_pa: first load increment (Pa).
        min_increment_pa: smallest increment before giving up (Pa).
        growth: increment growth factor after an easy increment (dimensionless).
        easy_iterations: iterations that count as easy (dimensionless count).
        predictor: start of each increment: ``"tangent"`` (a back-substitution with the last
            factorisation) or ``"secant"`` (extrapolation of the last two converged states).
        stall_iterations: give up an increment (and cut it) after this many consecutive Newton
            iterations whose line search moved less than ``stall_step_length`` of the step; 0 (the
            default) waits for ``max_iterations``. A stalled energy line search (a contact event
            that the merit function sees as a kink) does not recover; measured on the physical
            RS 40 mm sweeps, where it spent 25 iterations (about 2 minutes) per failed increment
            at a residual of 2e-3 while the halved increments converged in 3-4.
        stall_step_length: the step length below which an iteration counts as stalled (dimensionless).
        secant_retry: when an increment that started from the tangent predictor fails, try the
            same increment once more from the secant extrapolation of the last two converged
            states before cutting it. Off by default (and then out of the fingerprint). The
            tangent predictor is the linear response to the whole load step: across a contact
            event (rib walls or ball coming into contact) it drives the surfaces deep into each
            other, and measured on the physical RS 40 mm static-ball sweep the Newton iterations
            from there stalled at |R|/|f| 2e-3 to 4e-5 in every increment from 45 to 50 kPa, while
            the same increments from the secant start converged quadratically in 3-8 iterations.
    """

    residual_rtol: float = 1e-8
    floor_rtol: float = 1e-6
    update_rtol: float = 1e-10
    max_iterations: int = 25
    line_search_eta: float = 0.25
    line_search_max_evaluations: int = 8
    initial_increment_pa: float = 1000.0
    min_increment_pa: float = 10.0
    growth: float = 1.5
    easy_iterations: int = 6
    predictor: str = "tangent"
    stall_iterations: int = 0
    stall_step_length: float = 1e-3
    secant_retry: bool = False

    def __post_init__(self) -> None:
        for name in (
            "residual_rtol",
            "floor_rtol",
            "update_rtol",
            "line_search_eta",
            "initial_increment_pa",
            "min_increment_pa",
        ):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name}={v!r} is invalid: valid range is (0, inf)")
        if not self.line_search_eta < 1:
            raise ValueError(f"line_search_eta={self.line_search_eta!r} is invalid: valid range is (0, 1)")
        if not self.growth >= 1:
            raise ValueError(f"growth={self.growth!r} is invalid: valid range is [1, inf)")
        if self.predictor not in ("tangent", "secant"):
            raise ValueError(f"predictor={self.predictor!r} is invalid: valid values are ('tangent', 'secant')")
        for name in ("max_iterations", "line_search_max_evaluations", "easy_iterations"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 1):
                raise ValueError(f"{name}={v!r} is invalid: valid range is integers >= 1")
        if isinstance(self.stall_iterations, bool) or not (
            isinstance(self.stall_iterations, int) and self.stall_iterations >= 0
        ):
            raise ValueError(f"stall_iterations={self.stall_iterations!r} is invalid: valid range is integers >= 0")
        if not (isinstance(self.stall_step_length, float) and 0.0 < self.stall_step_length < 1.0):
            raise ValueError(f"stall_step_length={self.stall_step_length!r} is invalid: valid range is (0, 1)")
        if not isinstance(self.secant_retry, bool):
            raise ValueError(f"secant_retry={self.secant_retry!r} is invalid: valid values are (True, False)")

    def fingerprint_dict(self) -> dict:
        """The settings that enter a sweep's fingerprint: all of them, the stall guard and the secant
        retry only when they are on (so that sweeps solved before they existed keep their
        fingerprints)."""
        d = dataclasses.asdict(self)
        if self.stall_iterations == 0:
            d.pop("stall_iterations")
            d.pop("stall_step_length")
        if not self.secant_retry:
            d.pop("secant_retry")
        return d


@dataclass
class IncrementLog:
    """What one converged increment did.

    Attributes:
        pressure_pa: the increment's end pressure (Pa).
        residual_ratios: |R| / |f_pressure| before each iteration and at convergence.
        step_lengths: line-search alpha of each iteration (dimensionless).
        seconds: wall time (s).
    """

    pressure_pa: float
    residual_ratios: list[float] = field(default_factory=list)
    step_lengths: list[float] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def iterations(self) -> int:
        """Newton iterations (linear solves) used (dimensionless count)."""
        return len(self.step_lengths)


class _IncrementFailed(Exception):
    pass


@dataclass
class SolverState:
    """A converged state and what the predictor needs.

    Attributes:
        pressure_pa: pressure of the state (Pa).
        u_free: free-dof displacements (m).
        contact: friction history.
        previous_pressure_pa: pressure of the converged state before it (Pa), or None.
        previous_u_free: its displacements (m), or None.
        increment_pa: the next load increment to try (Pa).
        evaluation: the converged evaluation (for outputs).
    """

    pressure_pa: float
    u_free: np.ndarray
    contact: ContactHistory | None
    previous_pressure_pa: float | None = None
    previous_u_free: np.ndarray | None = None
    increment_pa: float = 1000.0
    evaluation: Evaluation | None = None


class NewtonSolver:
    """Solves the finger model along a pressure path.

    Args:
        model: the discrete problem.
        linear_solver: backend for the Newton systems.
        settings: tolerances and step control.
    """

    def __init__(self, model: FingerModel, linear_solver: LinearSolver, settings: NewtonSettings | None = None):
        self.model = model
        self.linear_solver = linear_solver
        self.settings = settings or NewtonSettings()
        self.linear_solve_seconds = 0.0
        self.assembly_seconds = 0.0
        self._factor_fresh = False  # the last factorisation belongs to the last converged increment

    def initial_state(self) -> SolverState:
        """Zero displacement at zero pressure."""
        return SolverState(
            pressure_pa=0.0,
            u_free=np.zeros(self.model.n_free),
            contact=self.model.initial_contact_state(),
            increment_pa=self.settings.initial_increment_pa,
        )

    # ------------------------------------------------------------------ one increment
    def _evaluate(self, u, p, contact, tangent):
        t = time.perf_counter()
        ev = self.model.evaluate(u, p, contact, tangent=tangent)
        self.assembly_seconds += time.perf_counter() - t
        return ev

    def _line_search(self, u, du, p, contact, ev0: Evaluation):
        s = self.settings
        g0 = float(du @ ev0.residual)
        if not g0 < 0:
            # not an energy descent direction (indefinite tangent): full step if it is valid
            ev1 = self._evaluate(u + du, p, contact, False)
            if ev1.valid:
                return 1.0, ev1
            raise _IncrementFailed("no descent direction and the full step inverts an element")
        eta = s.line_search_eta
        lo, g_lo = 0.0, g0
        hi, g_hi, ev_hi = 1.0, None, None
        n_eval = 0
        # find a valid upper end
        while n_eval < s.line_search_max_evaluations:
            ev = self._evaluate(u + hi * du, p, contact, False)
            n_eval += 1
            if ev.valid:
                g_hi, ev_hi = float(du @ ev.residual), ev
                break
            hi *= 0.5
        if ev_hi is None:
            raise _IncrementFailed("every trial step inverts an element")
        if g_hi <= eta * abs(g0):
            return hi, ev_hi  # still descending or nearly stationary at hi
        best = (hi, ev_hi, abs(g_hi))
        side = 0
        while n_eval < s.line_search_max_evaluations:
            a = hi - g_hi * (hi - lo) / (g_hi - g_lo)
            a = min(max(a, lo + 0.02 * (hi - lo)), hi - 0.02 * (hi - lo))
            ev = self._evaluate(u + a * du, p, contact, False)
            n_eval += 1
            if not ev.valid:
                hi, g_hi = a, abs(g0)  # treat as past the root
                continue
            g = float(du @ ev.residual)
            if abs(g) < best[2]:
                best = (a, ev, abs(g))
            if abs(g) <= eta * abs(g0):
                return a, ev
            if g > 0:
                hi, g_hi = a, g
                if side == -1:
                    g_lo *= 0.5
                side = -1
            else:
                lo, g_lo = a, g
                if side == 1:
                    g_hi *= 0.5
                side = 1
        return best[0], best[1]

    def solve_increment(
        self, start: SolverState, pressure_pa: float, u_guess: np.ndarray
    ) -> tuple[np.ndarray, Evaluation, IncrementLog]:
        """Newton iterations at ``pressure_pa`` from the guess ``u_guess``.

        Raises:
            _IncrementFailed: no convergence within the settings.
        """
        s = self.settings
        log = IncrementLog(pressure_pa=pressure_pa)
        t0 = time.perf_counter()
        u = u_guess.copy()
        ev = self._evaluate(u, pressure_pa, start.contact, False)
        if not ev.valid:
            u = start.u_free.copy()
            ev = self._evaluate(u, pressure_pa, start.contact, False)
            if not ev.valid:
                raise _IncrementFailed("the start state is invalid")
        r0 = None
        update = float("inf")
        stalled = 0
        for _ in range(s.max_iterations + 1):
            scale = max(ev.load_norm, 1e-300)
            ratio = float(np.linalg.norm(ev.residual) / scale)
            log.residual_ratios.append(ratio)
            if r0 is None:
                r0 = ratio
            stagnant = ratio <= s.floor_rtol and update <= s.update_rtol * max(float(np.linalg.norm(u)), 1e-300)
            if ratio <= s.residual_rtol or stagnant:
                log.seconds = time.perf_counter() - t0
                return u, ev, log
            if not math.isfinite(ratio) or ratio > 1e6 * max(r0, 1.0):
                raise _IncrementFailed(f"residual diverged ({ratio:.3g})")
            if log.iterations >= s.max_iterations:
                break
            evk = self._evaluate(u, pressure_pa, start.contact, True)
            t = time.perf_counter()
            mat = self.model.matrix(evk)
            du = self.linear_solver.solve(mat, -evk.residual, symmetric_upper=evk.symmetric)
            self.linear_solve_seconds += time.perf_counter() - t
            if not np.all(np.isfinite(du)):
                raise _IncrementFailed("the linear solve returned non-finite values")
            alpha, ev = self._line_search(u, du, pressure_pa, start.contact, evk)
            u = u + alpha * du
            update = alpha * float(np.linalg.norm(du))
            log.step_lengths.append(alpha)
            stalled = stalled + 1 if alpha < s.stall_step_length else 0
            if s.stall_iterations and stalled >= s.stall_iterations:
                raise _IncrementFailed(f"the line search stalled for {stalled} iterations (|R|/|f| = {ratio:.3g})")
        raise _IncrementFailed(f"no convergence in {s.max_iterations} iterations (last |R|/|f| = {ratio:.3g})")

    def _predict(self, state: SolverState, p_try: float, *, allow_tangent: bool = True) -> tuple[np.ndarray, str]:
        """Start of the increment to ``p_try`` and the name of the predictor that made it: the
        tangent (Euler) predictor when the last factorisation is at hand (one back-substitution:
        ``u + K^-1 (-R(u; p_try))``), else the secant extrapolation of the last two states, else
        the last state."""
        tangent_ok = allow_tangent and self.settings.predictor == "tangent"
        if tangent_ok and state.evaluation is not None and self._factor_fresh:
            ev = self._evaluate(state.u_free, p_try, state.contact, False)
            if ev.valid:
                t = time.perf_counter()
                du = self.linear_solver.resolve(-ev.residual)
                self.linear_solve_seconds += time.perf_counter() - t
                if du is not None and np.all(np.isfinite(du)):
                    return state.u_free + du, "tangent"
        if state.previous_u_free is not None:
            f = (p_try - state.pressure_pa) / (state.pressure_pa - state.previous_pressure_pa)
            return state.u_free + f * (state.u_free - state.previous_u_free), "secant"
        return state.u_free, "last"

    # ------------------------------------------------------------------ load path
    def advance(self, state: SolverState, target_pa: float) -> tuple[SolverState, list[IncrementLog]]:
        """Converge from ``state`` to ``target_pa`` with adaptive sub-steps.

        Raises:
            NonConvergenceError: when an increment below ``min_increment_pa`` fails.
        """
        s = self.settings
        logs: list[IncrementLog] = []
        while state.pressure_pa < target_pa:
            dp = state.increment_pa
            p_try = min(state.pressure_pa + dp, target_pa)
            if target_pa - p_try < 0.2 * dp:
                p_try = target_pa
            guess, kind = self._predict(state, p_try)
            try:
                try:
                    u, ev, log = self.solve_increment(state, p_try, guess)
                except _IncrementFailed:
                    if not (s.secant_retry and kind == "tangent" and state.previous_u_free is not None):
                        raise
                    guess, kind = self._predict(state, p_try, allow_tangent=False)
                    u, ev, log = self.solve_increment(state, p_try, guess)
            except _IncrementFailed as exc:
                self._factor_fresh = False
                new_dp = 0.5 * min(dp, p_try - state.pressure_pa)
                if new_dp < s.min_increment_pa:
                    raise NonConvergenceError(
                        f"Newton did not converge: the solution converged up to {state.pressure_pa:.6g} Pa "
                        f"({state.pressure_pa / units.KPA:.4g} kPa) but the increment to {p_try:.6g} Pa failed "
                        f"({exc}) and the increment cannot be cut below min_increment_pa="
                        f"{s.min_increment_pa:.6g} Pa",
                        pressure_reached_pa=state.pressure_pa,
                        pressure_target_pa=p_try,
                    ) from exc
                state.increment_pa = new_dp
                continue
            logs.append(log)
            self._factor_fresh = log.iterations > 0
            contact = self.model.committed_contact_state(ev) if state.contact is not None else None
            grow = s.growth if log.iterations <= s.easy_iterations else 1.0
            state = SolverState(
                pressure_pa=p_try,
                u_free=u,
                contact=contact,
                previous_pressure_pa=state.pressure_pa,
                previous_u_free=state.u_free,
                increment_pa=dp * grow,
                evaluation=ev,
            )
        return state, logs

    def advance_parameter(
        self,
        state: SolverState,
        set_parameter: Callable[[float], None],
        start: float,
        target: float,
        *,
        initial_step: float,
        min_step: float,
    ) -> tuple[SolverState, list[IncrementLog]]:
        """At the state's pressure, move another load parameter from ``start`` to ``target``
        (``set_parameter(value)`` puts it into the model: a bonded ball's prescribed translation,
        for instance), with adaptive steps like :meth:`advance`: each failed step is halved, down
        to ``min_step``; the predictor is the secant of the last two states along the parameter.
        Units are the parameter's.

        Raises:
            NonConvergenceError: when a step below ``min_step`` fails (``pressure_reached_pa``
                and ``pressure_target_pa`` are then the parameter's values reached and tried).
        """
        s = self.settings
        logs: list[IncrementLog] = []
        value, step = start, initial_step
        prev: tuple[float, np.ndarray] | None = None
        sign = 1.0 if target >= start else -1.0
        while sign * (target - value) > 0:
            v_try = value + sign * min(step, sign * (target - value))
            if sign * (target - v_try) < 0.2 * step:
                v_try = target
            guess = state.u_free
            if prev is not None:
                f = (v_try - value) / (value - prev[0])
                guess = state.u_free + f * (state.u_free - prev[1])
            set_parameter(v_try)
            try:
                u, ev, log = self.solve_increment(state, state.pressure_pa, guess)
            except _IncrementFailed as exc:
                set_parameter(value)
                self._factor_fresh = False
                step = 0.5 * abs(v_try - value)
                if step < min_step:
                    raise NonConvergenceError(
                        f"Newton did not converge: the parameter reached {value:.6g} but the step to {v_try:.6g} "
                        f"failed ({exc}) and the step cannot be cut below min_step={min_step:.6g}",
                        pressure_reached_pa=value,
                        pressure_target_pa=v_try,
                    ) from exc
                continue
            logs.append(log)
            self._factor_fresh = False  # the factorisation is of another parameter value
            contact = self.model.committed_contact_state(ev) if state.contact is not None else None
            prev = (value, state.u_free)
            grow = s.growth if log.iterations <= s.easy_iterations else 1.0
            step = abs(v_try - value) * grow
            value = v_try
            state = SolverState(
                pressure_pa=state.pressure_pa,
                u_free=u,
                contact=contact,
                previous_pressure_pa=state.previous_pressure_pa,
                previous_u_free=state.previous_u_free,
                increment_pa=state.increment_pa,
                evaluation=ev,
            )
        return state, logs
