"""The finger-model interface: what the builder, the queries, the fit and the tasks ask of a finger model.

A finger model owns, for its kind of finger:

* its MJCF construction (:meth:`FingerModel.add_assets`, :meth:`FingerModel.add_finger`), its
  number of segments (:meth:`FingerModel.n_segments`), its tip body (:meth:`FingerModel.tip_body`);
* its default physics timestep and solver tolerance, and its default fitted actuation file;
* its segment layout for the surface deformation measure (:meth:`FingerModel.slice_bounds_m`,
  :meth:`FingerModel.surface_segments`);
* which ``ActuationParams`` fields a fit changes by default (:attr:`FingerModel.fit_fields`) and how
  they are changed in a compiled model
  (:meth:`FingerModel.scale_bending_stiffness`, :meth:`FingerModel.set_moment_gains`,
  :meth:`FingerModel.set_pressure_time_constant`), and which need a new build
  (:attr:`FingerModel.stiffness_in_compiled_model`).

Every model drives each finger with one pressure actuator ``finger<i>_pressure`` on a bend tendon
``finger<i>_bend`` whose length is a bend angle (rad), and puts the tip site ``finger<i>_tip`` on the
tip material point (:mod:`softgrip_env.mjcf.names`); the gain and time-constant setters rely on that.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import mujoco
import numpy as np

from softgrip_env.geometry.finger import FingerGeometry
from softgrip_env.geometry.gripper import GripperGeometry
from softgrip_env.mjcf.fingers import uniform_slice_bounds_m

if TYPE_CHECKING:  # annotations only: ActuationParams checks model names against the registry
    from softgrip_env.mjcf.actuation import ActuationParams


@dataclass(frozen=True)
class Segment:
    """Surface points that move rigidly with one segment of a finger.

    Attributes:
        kind: ``"body"``: rigid with body ``body_id``; ``"edge"``: in the frame of the edge from the
            vertex of body ``body_id`` (offset by ``offset_a_m``) to the vertex body ``body_id_b``,
            turning about the finger's -y axis.
        body_id: the body the points ride on (``"body"``) or the edge's first vertex body (``"edge"``).
        body_id_b: the edge's second vertex body (``"edge"``), -1 otherwise.
        points_local_m: the points in the body frame (``"body"``), or relative to the first vertex
            at rest (``"edge"``) (m).
        offset_a_m: the first vertex's position in its body's frame (``"edge"``) (m).
    """

    kind: str
    body_id: int
    body_id_b: int
    points_local_m: np.ndarray
    offset_a_m: np.ndarray | None = None


RestPosition = Callable[[int, int], np.ndarray]
"""``(body_id, finger) -> position (m)`` of a body's frame in finger ``finger``'s frame at qpos0."""


class FingerModel:
    """Base of the finger models (see the module docstring); subclasses set the class attributes."""

    name: ClassVar[str]
    """Registry name."""
    summary: ClassVar[str]
    """One line for help texts."""
    default_timestep_s: ClassVar[float]
    """Physics timestep the model is built with by default (s)."""
    solver_tolerance: ClassVar[float]
    """MuJoCo solver tolerance of the model's scenes (dimensionless)."""
    default_fitted_file: ClassVar[str | None]
    """Default fitted actuation file in ``calibration/fitted/``, which the experiments, the
    calibration and the scenes use; None: the physical estimate. A fitted file never changes; a new
    fit is a new file, and switching to it is a change here. The tasks do not follow it: each task
    version names its own (``softgrip_env.envs.base.TASK_FITTED_FILES``)."""
    stiffness_in_compiled_model: ClassVar[bool]
    """Whether :meth:`scale_bending_stiffness` can change the bending stiffness of a compiled model;
    False: a new stiffness needs a new build."""
    fit_fields: ClassVar[tuple[str, ...]] = (
        "bending_stiffness_n_m2",
        "moment_per_pressure_m3",
        "moment_gain_per_rad_m3",
        "neutral_axis_depth_m",
    )
    """The ``ActuationParams`` fields a calibration fits by default (its fit configuration)."""
    fits_self_weight: ClassVar[bool] = False
    """Whether the shipped fit also matches the FEM finger's droop under its own weight
    (``calibration/fem_sweeps/self_weight.json``): only where the model's masses sit where the
    finger's do, so that stiffness is what the droop measures."""

    # ------------------------------------------------------------------ construction
    def n_segments(self, n_links: int | None, finger: FingerGeometry) -> int:
        """The model's segments per finger for the builder's ``n_links`` argument (None: the default).

        Raises:
            ValueError: ``n_links`` is out of range or not accepted by this model.
        """
        raise NotImplementedError

    def add_assets(self, spec: mujoco.MjSpec, finger: FingerGeometry, n_segments: int) -> None:
        """Add the assets the fingers share (meshes) before any finger is added; none by default."""

    def add_finger(
        self,
        spec: mujoco.MjSpec,
        finger_body: mujoco.MjsBody,
        i: int,
        gripper: GripperGeometry,
        params: ActuationParams,
        n_segments: int,
    ) -> None:
        """Add finger ``i`` under ``finger_body`` (whose frame is the finger frame), with its bend
        tendon, pressure actuator and tip site."""
        raise NotImplementedError

    def tip_body(self, spec: mujoco.MjSpec, i: int) -> mujoco.MjsBody | None:
        """The body of finger ``i`` that carries its tip segment, or None if the spec has no such finger."""
        raise NotImplementedError

    # ------------------------------------------------------------------ layout
    def slice_bounds_m(self, finger: FingerGeometry, n_segments: int, params: ActuationParams) -> tuple[float, ...]:
        """Arc lengths (m), root to tip, between which the finger's surface moves with one segment
        each (:meth:`surface_segments` gets one sample array per slice); equal slices by default."""
        return uniform_slice_bounds_m(finger, n_segments)

    def surface_segments(
        self,
        model: mujoco.MjModel,
        i: int,
        finger: FingerGeometry,
        n_segments: int,
        samples: Sequence[np.ndarray],
        rest_position: RestPosition,
    ) -> list[Segment]:
        """Finger ``i``'s surface sample points (one array per slice, finger frame, m) as the segments
        they move with."""
        raise NotImplementedError

    # ------------------------------------------------------------------ compiled-model parameters
    def scale_bending_stiffness(self, model: mujoco.MjModel, i: int, factor: float) -> None:
        """Multiply finger ``i``'s bending stiffness in a compiled model by ``factor`` (dimensionless),
        keeping its damping ratio.

        Raises:
            ValueError: the model's stiffness is compiled data (:attr:`stiffness_in_compiled_model`).
        """
        raise ValueError(
            f"the {self.name} finger's bending stiffness cannot be changed in a compiled model: rebuild it with "
            "new ActuationParams"
        )

    def set_moment_gains(
        self, model: mujoco.MjModel, actuator_ids: np.ndarray, g0_m3: np.ndarray | float, g1_m3_rad: np.ndarray | float
    ) -> None:
        """Write the affine pressure-to-moment gain ``(g0 + g1 theta) p`` of the given pressure actuators:
        ``g0_m3`` (m^3) and ``g1_m3_rad`` (m^3/rad), scalars or one value per actuator."""
        model.actuator_gainprm[actuator_ids, 0] = g0_m3
        model.actuator_gainprm[actuator_ids, 1] = g1_m3_rad

    def set_pressure_time_constant(
        self, model: mujoco.MjModel, actuator_ids: np.ndarray, time_constant_s: np.ndarray | float
    ) -> None:
        """Write the first-order pressure lag (s) of the given pressure actuators."""
        model.actuator_dynprm[actuator_ids, 0] = time_constant_s
