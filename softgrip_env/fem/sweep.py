"""Pressure sweeps of the finger FEM, free or against the rigid ball: runner, checkpoints, files.

:func:`run_pressure_sweep` meshes the finger, solves the pressures of a :class:`SweepConfig` in
ascending order (each one converged by :class:`softgrip_env.fem.solver.NewtonSolver` with its
own adaptive sub-steps), and returns a :class:`SweepResult` with one row per pressure. With a
checkpoint path it saves the converged state after every pressure (atomically) and, when
started again with the same configuration, resumes from the last converged pressure. A sweep
that fails to converge raises :class:`NonConvergenceError` naming the pressure reached; nothing
but the checkpoint is written then.

Sweep CSV (the format agreed with the calibration code, documented in calibration/README.md),
one row per converged pressure, ascending; lengths in mm, stresses in kPa, forces in N::

    case, spacing_mm, pressure_kpa, tip_dx_mm, tip_dy_mm, tip_dz_mm,
    avg_total_deformation_mm, max_total_deformation_mm, finger_vm_avg_kpa, finger_vm_max_kpa,
    contact_force_n, ball_stress_avg_kpa, ball_stress_max_kpa, in_contact,
    contact_fx_n, contact_fz_n, avg_surface_deformation_mm, contact_pressure_max_kpa, min_j,
    newton_iterations, wall_s, min_rib_gap_mm

with a JSON sidecar (same name, ``.json``) holding the provenance: configuration, geometry,
material, mesh and dof counts, solver, timings, package versions and the git commit.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import os
import platform
import subprocess
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from softgrip_env import ranges, units
from softgrip_env._version import __version__
from softgrip_env.checks import InvalidTypeError, check_bool, check_real
from softgrip_env.fem.contact import ContactState, SphereContactLaw
from softgrip_env.fem.outputs import StepOutputs
from softgrip_env.fem.solver import NewtonSettings, NonConvergenceError, SolverState
from softgrip_env.geometry.finger import FingerGeometry
from softgrip_env.geometry.gripper import GripperGeometry
from softgrip_env.io_utils import atomic_write_bytes, atomic_write_json, atomic_write_text
from softgrip_env.materials import KE_575_U, Yeoh
from softgrip_env.sweep_format import SWEEP_COLUMNS

__all__ = [
    "CSV_COLUMNS",
    "DEFAULT_FRICTION_COEFFICIENT",
    "DEFAULT_PRESSURES_PA",
    "NonConvergenceError",
    "SweepConfig",
    "SweepResult",
    "run_pressure_sweep",
]

CSV_COLUMNS = SWEEP_COLUMNS + (
    "contact_fx_n",
    "contact_fz_n",
    "avg_surface_deformation_mm",
    "contact_pressure_max_kpa",
    "min_j",
    "newton_iterations",
    "wall_s",
    "min_rib_gap_mm",
    "finger_vm_p99_kpa",
    "finger_vm_node_mean_kpa",
    "self_contact_overlap_max_mm",
    "self_contact_pressure_max_kpa",
    "self_contact_force_n",
    "ball_rise_mm",
    "ball_avg_displacement_mm",
    "ball_plate_force_n",
    "plate_contact_force_n",
)
"""Sweep CSV header: the agreed columns first, extras after."""

FORMAT_VERSION = "softgrip-fem-sweep/1"
"""Identifier of the CSV + JSON format, stored in the sidecar."""

DEFAULT_PRESSURES_PA = tuple(float(p) * units.KPA for p in range(5, 61, 5))
"""The paper's pressures: 5 to 60 kPa in 5 kPa steps (Pa)."""

DEFAULT_FRICTION_COEFFICIENT = 0.5
"""Coulomb coefficient between silicone and the steel ball (dimensionless). The paper names the
contact "frictional" without a value; dry silicone rubber on smooth steel typically lies between
0.3 and 1. calibration/README.md reports how much the ball sweeps depend on it."""

DEFAULT_PENALTY_FACTOR = 5.0
"""Default normal penalty as a multiple of E0 / wall thickness (dimensionless)."""

LOAD_CASES = {
    "paper": {"self_contact": False, "gravity": False, "base_plate": False},
    "physical": {"self_contact": True, "gravity": True, "base_plate": True},
}
"""The named load cases and the switches they set.

``paper``: the paper's Ansys set-up (Jo & Ngu 2024): its contact table has no self-contact, its
static analysis no gravity load, and the finger meets only the ball (bonded to the base plate in
the static-ball case). ``physical``: what the real gripper does: the facing rib walls touch
(frictionless self-contact), the finger and the ball carry their weight (gravity along the
finger frame's -z, the gripper hanging over the ball), and the rigid base plate under the ball is
a frictional contact surface for the finger (and supports the free ball). Each switch can also
be set on its own; a configuration that matches neither set is the ``custom`` case."""

BALL_MODES = ("bonded", "free")
"""How the ball is held: ``bonded`` to the base plate (the static-ball experiment) or ``free``,
resting on it and moved by the fingers (the lifting-ball experiment)."""

DEFAULT_BALL_PLATE_STIFFNESS_N_M = 1.0e7
"""Stiffness of the one-sided support of the free ball by the base plate (N/m). Under the steel
ball's 5.04 N weight it sinks 0.5 um; a Hertzian steel-on-steel contact of a 25 mm radius ball
would sink about 0.4 um under that load (E* = 110 GPa), so the support is as stiff as the real
one, and far stiffer than the fingers (< 10^3 N/m at the ball)."""

_DEFAULT_GRIPPER = GripperGeometry()


def _default_depth() -> float:
    return GripperGeometry().ball_center_depth_m


@dataclass(frozen=True, kw_only=True)
class SweepConfig:
    """One FEM pressure sweep.

    Attributes:
        geometry: the finger.
        material: the silicone.
        radial_spacing_m: gripper axis to the finger's inner face (m); None for free bending.
        ball_center_depth_m: mounting face to ball centre (m).
        ball_diameter_m: ball diameter (m).
        pressures_pa: chamber pressures, strictly increasing, > 0 (Pa).
        mesh: ``"coarse"``, ``"default"`` or ``"fine"``.
        element: ``"hex27"`` (default), ``"hex20"`` or ``"hex8"``.
        volumetric_integration: ``"reduced"`` (default: the volumetric energy on 2 x 2 x 2 points,
            the isochoric on 3 x 3 x 3) or ``"full"`` (everything on 3 x 3 x 3).
        friction_coefficient: Coulomb mu between finger and ball (dimensionless).
        normal_penalty_pa_m: contact penalty (Pa/m); None for ``5 E0 / wall thickness``.
        solver: linear solver backend (see :mod:`softgrip_env.fem.linear_solvers`).
        newton: Newton tolerances and load-step control.
    """

    geometry: FingerGeometry = field(default_factory=FingerGeometry)
    material: Yeoh = KE_575_U
    radial_spacing_m: float | None = None
    ball_center_depth_m: float = field(default_factory=_default_depth)
    ball_diameter_m: float = _DEFAULT_GRIPPER.ball_diameter_m
    pressures_pa: tuple[float, ...] = DEFAULT_PRESSURES_PA
    mesh: str = "default"
    element: str = "hex27"
    volumetric_integration: str = "reduced"
    friction_coefficient: float = DEFAULT_FRICTION_COEFFICIENT
    normal_penalty_pa_m: float | None = None
    solver: str = "auto"
    newton: NewtonSettings = field(default_factory=NewtonSettings)
    ball: str = "bonded"
    self_contact: bool = False
    gravity: bool = False
    base_plate: bool = False
    self_contact_penalty_factor: float = 10.0

    @classmethod
    def for_load_case(cls, load_case: str, **kwargs) -> SweepConfig:
        """A configuration with the switches of a named load case (:data:`LOAD_CASES`); other
        fields as keyword arguments (an explicit switch overrides the case's)."""
        if load_case not in LOAD_CASES:
            raise ValueError(f"load_case={load_case!r} is invalid: valid values are {tuple(LOAD_CASES)}")
        return cls(**{**LOAD_CASES[load_case], **kwargs})

    @property
    def load_case(self) -> str:
        """``"paper"``, ``"physical"`` or ``"custom"`` (see :data:`LOAD_CASES`)."""
        switches = {"self_contact": self.self_contact, "gravity": self.gravity, "base_plate": self.base_plate}
        for name, values in LOAD_CASES.items():
            if switches == values:
                return name
        return "custom"

    def __post_init__(self) -> None:
        from softgrip_env.fem.linear_solvers import BACKENDS
        from softgrip_env.fem.mesh import ELEMENTS, MESH_LEVELS

        if not isinstance(self.geometry, FingerGeometry):
            raise ValueError(f"geometry={self.geometry!r} is invalid: it must be a FingerGeometry")
        if not isinstance(self.material, Yeoh):
            raise ValueError(f"material={self.material!r} is invalid: it must be a Yeoh")
        # pressures: gauge pressures below the material's limit (softgrip_env.ranges), ascending
        p_max = ranges.max_sweep_pressure_pa(self.material.initial_shear_modulus_pa)
        why = (
            f"{ranges.BREAK_STRETCH:g} times the material's initial shear modulus "
            f"{self.material.initial_shear_modulus_pa:.6g} Pa would stretch the walls past breaking"
            if p_max < ranges.GAUGE_PRESSURE_PA.hi
            else ranges.GAUGE_PRESSURE_PA.reason
        )
        if isinstance(self.pressures_pa, str | bytes) or not hasattr(self.pressures_pa, "__len__"):
            raise InvalidTypeError(f"pressures_pa={self.pressures_pa!r} is invalid: it must be a sequence of pressures")
        if len(self.pressures_pa) == 0:
            raise ValueError("pressures_pa=() is invalid: it must hold at least one pressure")
        p = tuple(
            ranges.GAUGE_PRESSURE_PA.check(f"pressures_pa[{k}]", v, hi=p_max, hi_open=False, reason=why)
            for k, v in enumerate(self.pressures_pa)
        )
        if any(b <= a for a, b in zip(p, p[1:], strict=False)):
            raise ValueError(
                f"pressures_pa={self.pressures_pa!r} is invalid: it must be a non-empty, strictly increasing "
                "sequence of finite pressures > 0 Pa"
            )
        object.__setattr__(self, "pressures_pa", p)
        if self.mesh not in MESH_LEVELS:
            raise ValueError(f"mesh={self.mesh!r} is invalid: valid values are {tuple(MESH_LEVELS)}")
        if self.element not in ELEMENTS:
            raise ValueError(f"element={self.element!r} is invalid: valid values are {ELEMENTS}")
        if self.volumetric_integration not in ("reduced", "full"):
            raise ValueError(
                f"volumetric_integration={self.volumetric_integration!r} is invalid: valid values are "
                "('reduced', 'full')"
            )
        if self.solver not in BACKENDS:
            raise ValueError(f"solver={self.solver!r} is invalid: valid values are {BACKENDS}")

        def put(name: str, value: object) -> None:
            object.__setattr__(self, name, value)

        put("friction_coefficient", check_real("friction_coefficient", self.friction_coefficient, 0.0, 5.0))
        if self.normal_penalty_pa_m is not None:
            put(
                "normal_penalty_pa_m",
                check_real("normal_penalty_pa_m", self.normal_penalty_pa_m, 0.0, lo_open=True, unit="Pa/m"),
            )
        for name in ("self_contact", "gravity", "base_plate"):
            put(name, check_bool(name, getattr(self, name)))
        # the ball's size and place are checked in every case, so a bad value is never ignored
        for name in ("ball_center_depth_m", "ball_diameter_m"):
            put(name, ranges.GRIPPER_SIZE_M.check(name, getattr(self, name)))
        if self.ball not in BALL_MODES:
            raise ValueError(f"ball={self.ball!r} is invalid: valid values are {BALL_MODES}")
        put(
            "self_contact_penalty_factor",
            # 1000 times the wall's stiffness E0 / t already makes the overlap negligible; more only
            # spoils the conditioning of the tangent
            check_real("self_contact_penalty_factor", self.self_contact_penalty_factor, 0.0, 1000.0, lo_open=True),
        )
        if self.self_contact and self.element != "hex27":
            raise ValueError(f"element={self.element!r} is invalid with self_contact=True: valid values are ('hex27',)")
        if self.radial_spacing_m is not None:
            # validates the spacing, and the depth and diameter against it
            put("radial_spacing_m", self.gripper().radial_spacing_m)
        elif self.ball != "bonded":
            raise ValueError(f"ball={self.ball!r} needs a ball: radial_spacing_m is None (free bending)")

    @property
    def case(self) -> str:
        """``"free"`` (no ball), ``"ball"`` (the static ball, bonded) or ``"free_ball"`` (lifting)."""
        if self.radial_spacing_m is None:
            return "free"
        return "free_ball" if self.ball == "free" else "ball"

    def gripper(self) -> GripperGeometry | None:
        """The gripper layout that places the ball, or None for free bending."""
        if self.radial_spacing_m is None:
            return None
        return GripperGeometry(
            finger=self.geometry,
            radial_spacing_m=self.radial_spacing_m,
            ball_diameter_m=self.ball_diameter_m,
            ball_center_depth_m=self.ball_center_depth_m,
        )

    def penalty_pa_m(self) -> float:
        """The normal contact penalty in use (Pa/m)."""
        if self.normal_penalty_pa_m is not None:
            return float(self.normal_penalty_pa_m)
        return DEFAULT_PENALTY_FACTOR * self.material.initial_youngs_modulus_pa / self.geometry.wall_thickness_m

    def contact_law(self) -> SphereContactLaw | None:
        """The rigid-ball contact law, or None for free bending."""
        g = self.gripper()
        if g is None:
            return None
        pen = self.penalty_pa_m()
        return SphereContactLaw(
            center_m=g.ball_offset_in_finger_frame_m(),
            radius_m=g.ball_radius_m,
            normal_penalty_pa_m=pen,
            tangential_penalty_pa_m=pen,
            friction_coefficient=float(self.friction_coefficient),
        )

    def self_contact_law(self):
        """The rib-wall self-contact law, or None when ``self_contact`` is off."""
        if not self.self_contact:
            return None
        from softgrip_env.fem.self_contact import SelfContactLaw

        e0 = self.material.initial_youngs_modulus_pa
        return SelfContactLaw(penalty_pa_m=self.self_contact_penalty_factor * e0 / self.geometry.wall_thickness_m)

    def plate_z_m(self) -> float | None:
        """Height of the base plate's top face in the finger frame (m): the bottom of the ball; None
        without a ball."""
        g = self.gripper()
        if g is None:
            return None
        return float(g.ball_offset_in_finger_frame_m()[2] - g.ball_radius_m)

    def plate_law(self):
        """The finger-plate contact law, or None when ``base_plate`` is off or there is no ball."""
        z = self.plate_z_m()
        if not self.base_plate or z is None:
            return None
        from softgrip_env.fem.contact import PlaneContactLaw

        pen = self.penalty_pa_m()
        return PlaneContactLaw(
            point_m=np.array([0.0, 0.0, z]),
            normal=np.array([0.0, 0.0, 1.0]),
            normal_penalty_pa_m=pen,
            tangential_penalty_pa_m=pen,
            friction_coefficient=float(self.friction_coefficient),
        )

    def gravity_m_s2(self) -> np.ndarray | None:
        """Gravity in the finger frame (the gripper hangs over the ball: -z), or None (m/s^2)."""
        return np.array([0.0, 0.0, -units.GRAVITY_M_S2]) if self.gravity else None

    def free_ball(self):
        """The free-ball unknown's data, or None for a bonded ball or none."""
        g = self.gripper()
        if g is None or self.ball != "free":
            return None
        from softgrip_env.fem.model import FreeBall

        weight = g.ball_mass_kg * units.GRAVITY_M_S2 if self.gravity else 0.0
        return FreeBall(weight_n=weight, plate_stiffness_n_m=DEFAULT_BALL_PLATE_STIFFNESS_N_M, n_fingers=g.n_fingers)

    def to_dict(self) -> dict:
        """JSON-ready description, SI keys."""
        has_ball = self.radial_spacing_m is not None
        d = {
            "case": self.case,
            "load_case": self.load_case,
            "self_contact": self.self_contact,
            "self_contact_penalty_pa_m": self.self_contact_law().penalty_pa_m if self.self_contact else None,
            "gravity_m_s2": None if not self.gravity else [0.0, 0.0, -units.GRAVITY_M_S2],
            "base_plate": self.base_plate and has_ball,
            "base_plate_z_m": self.plate_z_m(),
            "ball": self.ball if has_ball else None,
            "ball_plate_stiffness_n_m": DEFAULT_BALL_PLATE_STIFFNESS_N_M if self.ball == "free" else None,
            "geometry": dataclasses.asdict(self.geometry),
            "material": {"model": "Yeoh (Ansys form)", **dataclasses.asdict(self.material)},
            "radial_spacing_m": self.radial_spacing_m,
            "ball_center_depth_m": self.ball_center_depth_m if self.radial_spacing_m is not None else None,
            "ball_diameter_m": self.ball_diameter_m if self.radial_spacing_m is not None else None,
            "pressures_pa": list(self.pressures_pa),
            "mesh": self.mesh,
            "element": self.element,
            "volumetric_integration": self.volumetric_integration,
            "friction_coefficient": self.friction_coefficient if self.radial_spacing_m is not None else None,
            "normal_penalty_pa_m": self.penalty_pa_m() if self.radial_spacing_m is not None else None,
            "newton": self.newton.fingerprint_dict(),
        }
        return d

    def fingerprint(self) -> str:
        """Hash of everything that determines the solution (the solver backend excluded)."""
        text = json.dumps(self.to_dict(), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass
class StepRecord:
    """One converged pressure of a sweep.

    Attributes:
        outputs: the physical quantities.
        newton_iterations: linear solves used from the previous pressure (dimensionless count).
        increments: load increments used (dimensionless count).
        wall_s: wall time of the step (s).
        residual_ratios: |R|/|f| history of each increment (dimensionless).
    """

    outputs: StepOutputs
    newton_iterations: int
    increments: int
    wall_s: float
    residual_ratios: list[list[float]] = field(default_factory=list)


@dataclass
class SweepResult:
    """Rows and provenance of a finished sweep.

    Attributes:
        config: the configuration.
        steps: one record per pressure, ascending.
        mesh_info: element and dof counts.
        solver_backend: linear solver used.
        setup_s: meshing and assembly set-up time (s).
        total_s: wall time of the whole run, set-up included (s).
        assembly_s: time in residual/tangent assembly (s).
        linear_solve_s: time in factorisation and solves (s).
        resumed_from_pa: pressure the run resumed from (Pa), or None.
        fields: nodal displacements (n_nodes, 3) per pressure (m) when requested.
        mesh: the mesh (kept for VTU export and field post-processing).
        final_u_nodes: nodal displacements at the last pressure (n_nodes, 3) (m).
        final_vm_nodes_pa: nodal von Mises stress at the last pressure (n_nodes,) (Pa).
        final_evaluation: the converged evaluation at the last pressure (contacts included).
        git: the source commit and whether the FEM sources had uncommitted changes, taken when
            the run started (the code that produced the numbers), or None.
    """

    config: SweepConfig
    steps: list[StepRecord]
    mesh_info: dict
    solver_backend: str
    setup_s: float
    total_s: float
    assembly_s: float
    linear_solve_s: float
    resumed_from_pa: float | None = None
    fields: list[np.ndarray] | None = None
    mesh: object = None
    final_u_nodes: np.ndarray | None = None
    final_vm_nodes_pa: np.ndarray | None = None
    final_evaluation: object = None
    git: dict | None = None

    # ------------------------------------------------------------------ CSV
    def csv_rows(self) -> list[dict]:
        """The CSV rows as dictionaries (edge units: mm, kPa, N)."""
        rows = []
        spacing = "" if self.config.radial_spacing_m is None else self.config.radial_spacing_m / units.MM
        for st in self.steps:
            o = st.outputs
            tip = o.tip_displacement_m / units.MM
            rows.append(
                {
                    "case": self.config.case,
                    "spacing_mm": spacing,
                    "pressure_kpa": o.pressure_pa / units.KPA,
                    "tip_dx_mm": tip[0],
                    "tip_dy_mm": tip[1],
                    "tip_dz_mm": tip[2],
                    "avg_total_deformation_mm": o.avg_total_deformation_m / units.MM,
                    "max_total_deformation_mm": o.max_total_deformation_m / units.MM,
                    "finger_vm_avg_kpa": o.vm_avg_pa / units.KPA,
                    "finger_vm_max_kpa": o.vm_max_pa / units.KPA,
                    "contact_force_n": float(np.linalg.norm(o.contact_force_n)),
                    "ball_stress_avg_kpa": o.ball_stress_avg_pa / units.KPA,
                    "ball_stress_max_kpa": o.ball_stress_max_pa / units.KPA,
                    "in_contact": int(o.in_contact),
                    "contact_fx_n": o.contact_force_n[0],
                    "contact_fz_n": o.contact_force_n[2],
                    "avg_surface_deformation_mm": o.avg_surface_deformation_m / units.MM,
                    "contact_pressure_max_kpa": o.contact_pressure_max_pa / units.KPA,
                    "min_j": o.min_j,
                    "newton_iterations": st.newton_iterations,
                    "wall_s": st.wall_s,
                    "min_rib_gap_mm": o.min_rib_gap_m / units.MM,
                    "finger_vm_p99_kpa": o.vm_p99_pa / units.KPA,
                    "finger_vm_node_mean_kpa": o.vm_node_mean_pa / units.KPA,
                    "self_contact_overlap_max_mm": o.self_contact_overlap_max_m / units.MM,
                    "self_contact_pressure_max_kpa": o.self_contact_pressure_max_pa / units.KPA,
                    "self_contact_force_n": o.self_contact_force_n,
                    "ball_rise_mm": o.ball_rise_m / units.MM,
                    "ball_avg_displacement_mm": abs(o.ball_rise_m) / units.MM,
                    "ball_plate_force_n": o.ball_plate_force_n,
                    "plate_contact_force_n": o.plate_contact_force_n,
                }
            )
        return rows

    def to_csv_text(self) -> str:
        """The sweep CSV as text."""
        out = [",".join(CSV_COLUMNS)]
        for row in self.csv_rows():
            cells = []
            for col in CSV_COLUMNS:
                v = row[col]
                if isinstance(v, str):
                    cells.append(v)
                elif col in ("in_contact", "newton_iterations"):
                    cells.append(str(int(v)))
                elif col == "wall_s":
                    cells.append(f"{v:.3f}")
                else:
                    cells.append(_fmt(v))
            out.append(",".join(cells))
        return "\n".join(out) + "\n"

    def provenance(self) -> dict:
        """The JSON sidecar content (relative paths only)."""
        return {
            "format": FORMAT_VERSION,
            "description": "FEM pressure sweep of one ribbed pneumatic finger (half model, full-model outputs)",
            "config": self.config.to_dict(),
            "fingerprint": self.config.fingerprint(),
            "material_derived": {
                "initial_shear_modulus_pa": self.config.material.initial_shear_modulus_pa,
                "initial_bulk_modulus_pa": self.config.material.initial_bulk_modulus_pa,
                "initial_youngs_modulus_pa": self.config.material.initial_youngs_modulus_pa,
                "initial_poisson_ratio": self.config.material.initial_poisson_ratio,
            },
            "mesh": self.mesh_info,
            "solver": {"linear": self.solver_backend, "newton": dataclasses.asdict(self.config.newton)},
            "timings": {
                "setup_s": self.setup_s,
                "total_s": self.total_s,
                "assembly_s": self.assembly_s,
                "linear_solve_s": self.linear_solve_s,
                "resumed_from_pa": self.resumed_from_pa,
                "steps": [
                    {
                        "pressure_pa": st.outputs.pressure_pa,
                        "wall_s": st.wall_s,
                        "newton_iterations": st.newton_iterations,
                        "increments": st.increments,
                        "residual_ratios": st.residual_ratios,
                    }
                    for st in self.steps
                ],
            },
            "versions": package_versions(),
            "git": self.git if self.git is not None else git_info(),
            "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "columns": {c: _COLUMN_DOC[c] for c in CSV_COLUMNS},
        }

    def write(self, csv_path: str | os.PathLike) -> tuple[Path, Path]:
        """Write the CSV and its JSON sidecar atomically (sidecar first, then the CSV).

        Returns:
            ``(csv_path, json_path)``.
        """
        csv_path = Path(csv_path)
        json_path = csv_path.with_suffix(".json")
        atomic_write_json(json_path, self.provenance())
        atomic_write_text(csv_path, self.to_csv_text())
        return csv_path, json_path

    def write_vtu(self, path: str | os.PathLike) -> None:
        """Write the last pressure's displacement and nodal von Mises fields as VTU (ParaView)."""
        from softgrip_env.fem.outputs import write_vtu

        if self.final_u_nodes is None or self.mesh is None:
            raise ValueError("write_vtu needs a result that solved at least one pressure in this run")
        extra = {} if self.final_vm_nodes_pa is None else {"von_mises_pa": self.final_vm_nodes_pa}
        write_vtu(path, self.mesh, self.final_u_nodes, extra)


_COLUMN_DOC = {
    "case": "free (no ball), ball (static ball, bonded to the plate) or free_ball (lifting case, ball unbonded)",
    "spacing_mm": "radial spacing RS (mm), empty for free bending",
    "pressure_kpa": "chamber gauge pressure (kPa)",
    "tip_dx_mm": "tip material point displacement, finger frame x (towards the gripper axis) (mm)",
    "tip_dy_mm": "tip displacement, finger frame y (mm); zero by symmetry",
    "tip_dz_mm": "tip displacement, finger frame z (up) (mm)",
    "avg_total_deformation_mm": "mean |u| over all nodes of the full finger (mm)",
    "max_total_deformation_mm": "max |u| over all nodes (mm)",
    "finger_vm_avg_kpa": "volume average of the von Mises stress over the integration points (kPa)",
    "finger_vm_max_kpa": "max of the node-averaged von Mises stress (Gauss points extrapolated, element-averaged; "
    "Ansys style) (kPa)",
    "contact_force_n": "magnitude of the finger-ball contact force on one full finger (N)",
    "ball_stress_avg_kpa": "3 fingers' normal load spread over the ball surface (kPa)",
    "ball_stress_max_kpa": "0.62 x peak contact pressure, Hertz estimate of the ball's peak von Mises (kPa)",
    "in_contact": "1 when the finger touches the ball",
    "contact_fx_n": "contact force on the finger, finger frame x (N)",
    "contact_fz_n": "contact force on the finger, finger frame z (N)",
    "avg_surface_deformation_mm": "mean |u| over the outer-skin nodes (mm)",
    "contact_pressure_max_kpa": "peak contact pressure (kPa)",
    "min_j": "smallest det F over the Gauss points",
    "newton_iterations": "Newton iterations from the previous pressure",
    "wall_s": "wall time of the step (s)",
    "min_rib_gap_mm": "smallest signed gap between facing rib walls at paired nodes (mm); negative = the walls "
    "overlap (without self-contact) or press into each other by the penalty overlap (with it)",
    "finger_vm_p99_kpa": "99th percentile by volume of the integration-point von Mises stress (kPa)",
    "finger_vm_node_mean_kpa": "mean of the node-averaged von Mises stress over all nodes (kPa)",
    "self_contact_overlap_max_mm": "largest remaining overlap of the facing rib walls (penalty) (mm)",
    "self_contact_pressure_max_kpa": "largest contact pressure between facing rib walls (kPa)",
    "self_contact_force_n": "normal load between facing rib walls, summed over the gaps, one full finger (N)",
    "ball_rise_mm": "vertical displacement of the free ball's centre, up positive (mm); 0 for a bonded ball",
    "ball_avg_displacement_mm": "mean displacement of the ball's material points (mm): its rise, for the rigid ball",
    "ball_plate_force_n": "force of the base plate on the free ball, whole gripper (N)",
    "plate_contact_force_n": "vertical force of the base plate on one full finger (N)",
}


def _fmt(v: float) -> str:
    v = float(v)
    if v == 0.0:
        return "0"
    return f"{v:.7g}"


def package_versions() -> dict:
    """Versions of Python and the numerical packages in use."""
    from importlib import metadata

    out = {"python": platform.python_version(), "softgrip_env": __version__}
    for dist in ("numpy", "scipy", "scikit-fem", "meshio", "pypardiso", "mkl"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    return out


_RESULT_SOURCES = ("softgrip_env/fem", "softgrip_env/materials.py", "softgrip_env/geometry", "softgrip_env/units.py")
"""The source paths that determine a sweep's numbers (checked for uncommitted changes)."""


_SOURCE: dict | None = None


def _source_at_first_run() -> dict:
    """:func:`git_info` at this process's first sweep, close to when the FEM code was imported: the
    code that runs, even if the source tree changes while a long series of sweeps goes on."""
    global _SOURCE
    if _SOURCE is None:
        _SOURCE = git_info()
    return dict(_SOURCE)


def git_info() -> dict:
    """Commit of the source tree this package runs from, if it is a git checkout, and whether the
    sources that determine the FEM results (:data:`_RESULT_SOURCES`) differ from it."""
    root = Path(__file__).resolve().parents[2]
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=10, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--", *_RESULT_SOURCES],
            cwd=root,
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
        return {"commit": commit, "fem_sources_modified": bool(dirty)}
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "fem_sources_modified": None}


# ---------------------------------------------------------------------- checkpoints
def checkpoint_path_for(csv_path: str | os.PathLike) -> Path:
    """The checkpoint file kept next to an output CSV while a sweep runs."""
    p = Path(csv_path)
    return p.with_name(p.name + ".checkpoint.npz")


def _save_checkpoint(path: Path, config: SweepConfig, state: SolverState, steps: list[StepRecord]) -> None:
    meta = {
        "fingerprint": config.fingerprint(),
        "pressure_pa": state.pressure_pa,
        "previous_pressure_pa": state.previous_pressure_pa,
        "increment_pa": state.increment_pa,
        "steps": [
            {
                "outputs": {
                    k: (v.tolist() if isinstance(v, np.ndarray) else v)
                    for k, v in dataclasses.asdict(st.outputs).items()
                },
                "newton_iterations": st.newton_iterations,
                "increments": st.increments,
                "wall_s": st.wall_s,
                "residual_ratios": st.residual_ratios,
            }
            for st in steps
        ],
    }
    arrays = {"u_free": state.u_free, "meta": np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)}
    if state.previous_u_free is not None:
        arrays["previous_u_free"] = state.previous_u_free
    if state.contact is not None:
        if state.contact.ball is not None:
            arrays["anchor_m"] = state.contact.ball.anchor_m
        if state.contact.plate is not None:
            arrays["plate_anchor_m"] = state.contact.plate.anchor_m
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())


class CorruptCheckpointWarning(UserWarning):
    """A checkpoint could not be read; it was set aside and the sweep starts over."""


def _load_checkpoint(path: Path, config: SweepConfig, n_free: int, contact_shape: tuple[int, ...]):
    """The state and steps saved in ``path`` for ``config``, or None.

    None when there is no checkpoint or it belongs to another configuration. A checkpoint that
    cannot be read (truncated, empty, bad CRC, wrong shapes for this mesh) is renamed to
    ``<name>.corrupt`` with a :class:`CorruptCheckpointWarning` naming it and the cause, so
    that the rerun starts over instead of failing until the file is removed by hand.
    """
    if not path.exists():
        return None
    try:
        with np.load(path) as data:
            meta = json.loads(bytes(data["meta"]).decode())
            if meta["fingerprint"] != config.fingerprint():
                return None
            u = data["u_free"].copy()
            prev = data["previous_u_free"].copy() if "previous_u_free" in data else None
            anchor = data["anchor_m"].copy() if "anchor_m" in data else None
            plate_anchor = data["plate_anchor_m"].copy() if "plate_anchor_m" in data else None
        for name, a, shape in (
            ("u_free", u, (n_free,)),
            ("previous_u_free", prev, (n_free,)),
            ("anchor_m", anchor, contact_shape),
            ("plate_anchor_m", plate_anchor, contact_shape),
        ):
            if a is not None and (a.shape != shape or not np.all(np.isfinite(a))):
                raise ValueError(f"{name} has shape {a.shape} or non-finite values; expected {shape}")
        steps = []
        for st in meta["steps"]:
            o = dict(st["outputs"])
            o["tip_displacement_m"] = np.asarray(o["tip_displacement_m"])
            o["contact_force_n"] = np.asarray(o["contact_force_n"])
            steps.append(
                StepRecord(
                    outputs=StepOutputs(**o),
                    newton_iterations=st["newton_iterations"],
                    increments=st["increments"],
                    wall_s=st["wall_s"],
                    residual_ratios=st["residual_ratios"],
                )
            )
        pressure = float(meta["pressure_pa"])
    except Exception as exc:  # any unreadable content: zip, npy, JSON, keys, types, shapes
        aside = path.with_name(path.name + ".corrupt")
        try:
            os.replace(path, aside)
        except OSError as move_exc:
            raise OSError(
                f"FEM checkpoint {path} could not be read ({type(exc).__name__}: {exc}) nor moved aside to "
                f"{aside} ({move_exc.strerror or move_exc}); remove it, or run without resuming"
            ) from exc
        warnings.warn(
            f"FEM checkpoint {path} could not be read ({type(exc).__name__}: {exc}); moved to {aside}, "
            "starting the sweep over",
            CorruptCheckpointWarning,
            stacklevel=3,
        )
        return None
    contact = None
    if anchor is not None or plate_anchor is not None:
        from softgrip_env.fem.model import ContactHistory

        def _state(a):
            return None if a is None else ContactState(anchor_m=a, sliding=np.zeros(a.shape[:2], dtype=bool))

        contact = ContactHistory(ball=_state(anchor), plate=_state(plate_anchor))
    state = SolverState(
        pressure_pa=pressure,
        u_free=u,
        contact=contact,
        previous_pressure_pa=meta["previous_pressure_pa"],
        previous_u_free=prev,
        increment_pa=meta["increment_pa"],
    )
    return state, steps


# ---------------------------------------------------------------------- runner
def run_pressure_sweep(
    config: SweepConfig,
    *,
    checkpoint_path: str | os.PathLike | None = None,
    progress: bool = False,
    keep_fields: bool = False,
) -> SweepResult:
    """Solve the finger at every pressure of ``config``.

    Args:
        config: what to solve.
        checkpoint_path: save the state after each converged pressure here and resume from it
            when it matches ``config``; None disables checkpoints.
        progress: show a progress bar with per-step timing (tqdm, on stderr).
        keep_fields: keep the nodal displacement field of every pressure in the result.

    Returns:
        A :class:`SweepResult`.

    Raises:
        NonConvergenceError: Newton failed at the smallest increment; the message names the last
            converged pressure. The checkpoint (if any) keeps the progress made.
    """
    from tqdm.auto import tqdm

    from softgrip_env.fem.linear_solvers import make_linear_solver
    from softgrip_env.fem.mesh import MESH_LEVELS, build_finger_mesh
    from softgrip_env.fem.model import FingerModel
    from softgrip_env.fem.outputs import step_outputs
    from softgrip_env.fem.solver import NewtonSolver

    t_start = time.perf_counter()
    source = _source_at_first_run()
    mesh = build_finger_mesh(config.geometry, config.mesh, config.element)
    law = config.contact_law()
    model = FingerModel(
        mesh,
        config.material,
        law,
        selective_volumetric=config.volumetric_integration == "reduced",
        free_ball=config.free_ball(),
        plate_law=config.plate_law(),
        self_contact_law=config.self_contact_law(),
        gravity_m_s2=config.gravity_m_s2(),
    )
    linear = make_linear_solver(config.solver)
    solver = NewtonSolver(model, linear, config.newton)
    setup_s = time.perf_counter() - t_start

    ckpt = Path(checkpoint_path) if checkpoint_path is not None else None
    state = solver.initial_state()
    steps: list[StepRecord] = []
    resumed = None
    if ckpt is not None:
        loaded = _load_checkpoint(ckpt, config, model.n_free, mesh.outer.da.shape + (3,))
        if loaded is not None:
            state, steps = loaded
            resumed = state.pressure_pa
    fields: list[np.ndarray] | None = [] if keep_fields else None
    if keep_fields and steps:
        fields = None  # fields of checkpointed steps are not stored; do not return a partial list

    final_u = final_vm = final_ev = None
    todo = [p for p in config.pressures_pa if p > state.pressure_pa * (1 + 1e-12)]
    label = "free" if law is None else f"{config.case} RS {config.radial_spacing_m / units.MM:g} mm"
    label = f"{config.load_case}: {label}"
    bar = tqdm(
        total=len(config.pressures_pa),
        initial=len(config.pressures_pa) - len(todo),
        desc=f"fem-sweep {label}",
        unit="step",
        disable=not progress,
        file=sys.stderr,
    )
    try:
        for target in todo:
            t0 = time.perf_counter()
            state, logs = solver.advance(state, target)
            ev = state.evaluation
            u_nodes = model.nodal(state.u_free)
            out = step_outputs(
                mesh,
                config.material,
                model.kernel,
                u_nodes,
                ev.min_j,
                target,
                ev.contact,
                ball_radius_m=config.ball_diameter_m / 2,
                evaluation=ev,
            )
            wall = time.perf_counter() - t0
            rec = StepRecord(
                outputs=out,
                newton_iterations=sum(lg.iterations for lg in logs),
                increments=len(logs),
                wall_s=wall,
                residual_ratios=[lg.residual_ratios for lg in logs],
            )
            steps.append(rec)
            if fields is not None:
                fields.append(u_nodes)
            final_u = u_nodes
            final_ev = ev
            if ckpt is not None:
                _save_checkpoint(ckpt, config, state, steps)
            bar.set_postfix_str(
                f"{target / units.KPA:g} kPa: {wall:.1f} s, {rec.newton_iterations} it, "
                f"tip dx {out.tip_displacement_m[0] / units.MM:.2f} mm"
                + (f", F {np.linalg.norm(out.contact_force_n):.3f} N" if out.in_contact else "")
            )
            bar.update(1)
    finally:
        bar.close()
        linear.release()
    if final_u is not None:
        from softgrip_env.fem.outputs import gauss_cauchy_stress_pa, nodal_cauchy_stress_pa
        from softgrip_env.materials import von_mises_pa

        sigma = gauss_cauchy_stress_pa(mesh, config.material, model.kernel, final_u)
        final_vm = von_mises_pa(nodal_cauchy_stress_pa(mesh, sigma))
    level = MESH_LEVELS[config.mesh]
    mesh_info = {
        "level": config.mesh,
        "element": config.element,
        "half_model": "y >= 0, symmetry plane y = 0",
        "max_cell_m": list(level.max_cell_m),
        "min_cells_per_interval": level.min_cells,
        "gauss_points_per_element": int(mesh.qp_ref.shape[1]),
        "n_elements": mesh.n_elements,
        "n_nodes": mesh.n_nodes,
        "n_dofs": mesh.n_dofs,
        "n_free_dofs": model.n_free,
        "n_chamber_faces": mesh.cavity.n_faces,
        "n_outer_faces": mesh.outer.n_faces,
        "tangent_nonzeros": model.pattern.nnz,
    }
    return SweepResult(
        config=config,
        steps=steps,
        mesh_info=mesh_info,
        solver_backend=linear.name,
        setup_s=setup_s,
        total_s=time.perf_counter() - t_start,
        assembly_s=solver.assembly_seconds,
        linear_solve_s=solver.linear_solve_seconds,
        resumed_from_pa=resumed,
        fields=fields,
        mesh=mesh,
        final_u_nodes=final_u,
        final_vm_nodes_pa=final_vm,
        final_evaluation=final_ev,
        git=source,
    )


def run_and_write(
    config: SweepConfig, csv_path: str | os.PathLike, *, progress: bool = True, resume: bool = True
) -> SweepResult:
    """Run a sweep with a checkpoint next to ``csv_path``, then write CSV + JSON and drop the checkpoint.

    Args:
        config: what to solve.
        csv_path: output CSV; the sidecar gets the same name with ``.json``.
        progress: show the progress bar.
        resume: continue from a matching checkpoint when one exists.

    Raises:
        NonConvergenceError: as :func:`run_pressure_sweep`; no CSV is written.
    """
    ckpt = checkpoint_path_for(csv_path)
    if not resume and ckpt.exists():
        ckpt.unlink()
    result = run_pressure_sweep(config, checkpoint_path=ckpt, progress=progress)
    result.write(csv_path)
    if ckpt.exists():
        ckpt.unlink()
    return result
