"""The one place where a design study calls the FEM: a design's sweep configuration, run, as CSV text.

Everything else in :mod:`softgrip_env.designs` sees a sweep only as the sweep CSV the package's
calibration reads (:mod:`softgrip_env.sweep_format`), so a change of the FEM's module layout is
a change here only. The FEM (the ``fem`` extra) is imported inside the functions.
"""

from __future__ import annotations

import time
from typing import Any

from softgrip_env.designs.design import DESIGN_BALL_DIAMETER_M, Design


def sweep_config(design: Design, spacing_m: float | None, pressures_pa: tuple[float, ...], ball: str = "bonded") -> Any:
    """The FEM sweep of ``design``: free (``spacing_m`` None) or against its 50 mm ball at ``spacing_m`` (m),
    the ball bonded to the base plate (``ball="bonded"``, the static-ball case) or resting on it
    unbonded (``ball="free"``, the paper's lifting case).

    The design's mesh level, element and load case; pressures in Pa. Raises ``ValueError`` for a
    configuration the FEM refuses (e.g. the physical load case's self-contact needs ``hex27``).
    """
    from softgrip_env.fem import SweepConfig  # the FEM (the fem extra) loads only for a FEM run

    return SweepConfig.for_load_case(
        design.load_case,
        geometry=design.finger,
        material=design.material,
        radial_spacing_m=spacing_m,
        ball_center_depth_m=design.ball_center_depth_m,
        ball_diameter_m=DESIGN_BALL_DIAMETER_M,
        pressures_pa=tuple(pressures_pa),
        mesh=design.mesh,
        element=design.element,
        ball=ball,
    )


def check_sweepable(design: Design, pressures_pa: tuple[float, ...]) -> None:
    """Raise ``ValueError`` now, before a study starts, if the FEM would refuse the design's sweeps."""
    sweep_config(design, None, pressures_pa)


def run_sweep(
    design: Design, spacing_m: float | None, pressures_pa: tuple[float, ...], ball: str = "bonded"
) -> dict[str, Any]:
    """Solve one sweep (:func:`sweep_config`); returns ``{"csv": sweep CSV text, "fingerprint": FEM configuration hash,
    "n_dofs": degrees of freedom, "wall_s": seconds}``.

    Raises:
        NonConvergenceError: Newton failed (the message names the pressure reached).
    """
    from softgrip_env.fem import run_pressure_sweep  # the FEM (the fem extra) loads only for a FEM run

    t0 = time.perf_counter()
    config = sweep_config(design, spacing_m, pressures_pa, ball)
    result = run_pressure_sweep(config)
    return {
        "csv": result.to_csv_text(),
        "fingerprint": config.fingerprint(),
        "n_dofs": int(result.mesh_info["n_dofs"]),
        "wall_s": time.perf_counter() - t0,
    }
