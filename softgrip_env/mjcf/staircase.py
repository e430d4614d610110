"""The pressure staircase over a ``mujoco.batch.Batch``: the one stepping loop of the quasi-static runs.

Starting from rest, every simulation of a batch holds each pressure of a list for ``hold_s`` with all
fingers at that pressure; after each hold the batch is brought up to date (``forward``) and the
caller reads what it needs. The calibration (:mod:`softgrip_env.calibration.fit`) and the
static-ball study (:mod:`softgrip_env.experiments.parametric_study`) both run through
:func:`pressure_staircase`.

A diverged simulation (a MuJoCo error, a divergence warning of
:data:`~softgrip_env.mjcf.queries.DIVERGENCE_WARNINGS`, or a non-finite state) raises
:class:`~softgrip_env.mjcf.control.SimulationUnstable` naming the case when ``describe`` is given.
Without it the staircase runs on: a fit's trial point that diverges gives large residuals instead of
stopping the fit.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import batch

from softgrip_env.mjcf.control import SimulationUnstable
from softgrip_env.mjcf.queries import DIVERGENCE_WARNINGS, pressure_actuator_ids


@dataclass(frozen=True)
class BatchState:
    """Bound views of the batch's state, ``(nsim, ...)`` each: valid until the batch steps again."""

    site_xpos: np.ndarray
    sensordata: np.ndarray
    xpos: np.ndarray
    xmat: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray


@dataclass(frozen=True)
class StaircaseLevel:
    """The batch after holding pressure ``index`` of the staircase, ``pressure_pa`` (Pa)."""

    index: int
    pressure_pa: float
    state: BatchState


def hold_steps(hold_s: float, timestep_s: float) -> int:
    """Physics steps that hold one pressure for ``hold_s`` (s) at ``timestep_s`` (s): at least one."""
    return max(1, int(round(hold_s / timestep_s)))


def pressure_staircase(
    models: Sequence[mujoco.MjModel],
    pressures_pa: Sequence[float] | np.ndarray,
    *,
    hold_s: float,
    nthread: int | None = None,
    describe: Callable[[int, float], str] | None = None,
    on_rest: Callable[[BatchState], None] | None = None,
) -> Iterator[StaircaseLevel]:
    """Hold each pressure for ``hold_s`` in one batch of ``models`` (which share a layout), from rest.

    Args:
        models: one model per simulation; the first gives the layout and the timestep.
        pressures_pa: the pressures, in order (Pa); every finger's pressure actuator gets each one.
        hold_s: time each pressure is held (s).
        nthread: threads of the batch; None: MuJoCo's default.
        describe: ``(simulation index, pressure) -> case`` for the error message; None: no divergence check.
        on_rest: called once with the state at rest, before the first pressure.

    Yields:
        A :class:`StaircaseLevel` after each hold (its views change when the next hold runs).
    """
    base = models[0]
    b = batch.Batch(base, nsim=len(models), nthread=nthread or 0)
    b.set_models(list(models))
    act_ids = pressure_actuator_ids(base)
    state = BatchState(
        site_xpos=b.bind("site_xpos"),
        sensordata=b.bind("sensordata"),
        xpos=b.bind("xpos"),
        xmat=b.bind("xmat"),
        qpos=b.bind("qpos"),
        qvel=b.bind("qvel"),
    )
    b.reset()
    if on_rest is not None:
        on_rest(state)
    nstep = hold_steps(hold_s, base.opt.timestep)
    ctrl = np.zeros((len(models), base.nu))
    for j, p in enumerate(pressures_pa):
        ctrl[:, act_ids] = p
        b.ctrl = ctrl
        case = None if describe is None else functools.partial(_case, describe, float(p))
        try:
            b.step(nstep=nstep)
            b.forward()
        except batch.SimulationError as exc:
            if case is None:
                raise
            raise_batch_error(exc, case)
        if case is not None:
            check_batch_stable(b, state.qpos, state.qvel, case)
        yield StaircaseLevel(index=j, pressure_pa=float(p), state=state)


def _case(describe: Callable[[int, float], str], pressure_pa: float, k: int) -> str:
    return describe(k, pressure_pa)


def check_batch_stable(b: batch.Batch, qpos: np.ndarray, qvel: np.ndarray, describe: Callable[[int], str]) -> None:
    """Raise ``SimulationUnstable`` if a simulation of batch ``b`` diverged.

    Args:
        b: the ``mujoco.batch.Batch``; its ``warning`` counters (``nsim x mjNWARNING x 2``) are read.
        qpos, qvel: the batch's bound ``qpos`` and ``qvel`` (``nsim x ...``).
        describe: simulation index -> the case it runs, for the message.
    """
    kinds = DIVERGENCE_WARNINGS
    counts = np.asarray(b.warning)[:, [int(w) for w in kinds], 1]
    nonfinite = ~(np.isfinite(np.asarray(qpos)).all(axis=1) & np.isfinite(np.asarray(qvel)).all(axis=1))
    bad = np.flatnonzero((counts > 0).any(axis=1) | nonfinite)
    if bad.size == 0:
        return
    k = int(bad[0])
    warned = [w.name for w, c in zip(kinds, counts[k], strict=True) if c > 0]
    others = f"; {bad.size - 1} other case(s) of the batch diverged too" if bad.size > 1 else ""
    raise SimulationUnstable(
        f"{describe(k)} diverged (warnings: {warned or 'none'}; non-finite state: {bool(nonfinite[k])}){others}"
    )


def raise_batch_error(exc: Exception, describe: Callable[[int], str]) -> None:
    """Re-raise a ``mujoco.batch.SimulationError`` as ``SimulationUnstable`` naming the first failed case."""
    ids = list(getattr(exc, "ids", []))
    where = describe(int(ids[0])) if ids else "a case"
    raise SimulationUnstable(f"{where}: MuJoCo raised an error ({exc})") from exc
