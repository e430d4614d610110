"""Physical questions asked of a compiled gripper model, answered in SI units through element names.

``GripperQueries(model)`` reads the build configuration that :func:`~softgrip_env.mjcf.builder.build_spec`
stores in the model (a ``<custom><text name="softgrip">`` JSON), so it works for a model compiled
in this process as well as for one loaded from the generated XML. It precomputes ids and the
finger surface points once; each query is a few numpy operations on ``MjData``.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import asdict

import mujoco
import numpy as np

from softgrip_env.geometry.finger import FingerGeometry
from softgrip_env.geometry.gripper import GripperGeometry
from softgrip_env.mjcf import names
from softgrip_env.mjcf.finger_models import registry
from softgrip_env.mjcf.finger_models.base import Segment
from softgrip_env.mjcf.fingers import surface_samples, uniform_slice_bounds_m

CONFIG_TEXT = "softgrip"
"""Name of the custom text element that carries the build configuration."""

DIVERGENCE_WARNINGS: tuple[mujoco.mjtWarning, ...] = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADCTRL,
)
"""MuJoCo warnings that mean a simulation diverged (MuJoCo resets the state when it raises the first
three; BADCTRL is a non-finite control). Every divergence check of the package uses this list."""

NET_FORCE_SENSOR_WIDTH = 4
"""``sensordata`` values of each builder contact sensor: contact count, then the net force (x, y, z)."""


def pressure_actuator_ids(model: mujoco.MjModel) -> np.ndarray:
    """Ids of the fingers' pressure actuators, finger 0 first (cheaper than building :class:`GripperQueries`)."""
    n = read_config(model)["gripper"].n_fingers
    return np.array(
        [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, names.pressure_actuator(i)) for i in range(n)]
    )


def sensor_adr(model: mujoco.MjModel, name: str) -> int:
    """``sensordata`` address of sensor ``name`` in ``model``, or -1 if it has none."""
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)
    return int(model.sensor_adr[sid]) if sid >= 0 else -1


def sensor_block(model: mujoco.MjModel, sensor_names: Sequence[str]) -> slice:
    """The slice of ``sensordata`` that holds the named sensors, which must lie one after another in
    that order (as sensors added one after another do), so a step reads them as one view.

    Raises:
        ValueError: a sensor is missing, or they are not contiguous in that order.
    """
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name) for name in sensor_names]
    missing = [name for name, i in zip(sensor_names, ids, strict=True) if i < 0]
    if missing or not ids:
        raise ValueError(f"sensor_names={list(sensor_names)!r}: the model has no sensor {missing}")
    adr, dim = [int(model.sensor_adr[i]) for i in ids], [int(model.sensor_dim[i]) for i in ids]
    if any(adr[k + 1] != adr[k] + dim[k] for k in range(len(ids) - 1)):
        raise ValueError(f"sensor_names={list(sensor_names)!r} are not contiguous in sensordata (addresses {adr})")
    return slice(adr[0], adr[-1] + dim[-1])


def config_to_json(
    gripper: GripperGeometry, finger_model: str, scene: str, n_segments: int, slice_bounds_m: Sequence[float]
) -> str:
    """Serialise what :class:`GripperQueries` needs to rebuild the finger layout (the slice bounds:
    :meth:`~softgrip_env.mjcf.finger_models.base.FingerModel.slice_bounds_m`, m)."""
    data = asdict(gripper)
    return json.dumps(
        {
            "gripper": data,
            "finger_model": finger_model,
            "scene": scene,
            "n_segments": n_segments,
            "slice_bounds_m": list(slice_bounds_m),
        }
    )


def read_config(model: mujoco.MjModel) -> dict:
    """The build configuration stored in ``model``.

    Raises:
        ValueError: the model was not built by softgrip_env.
    """
    tid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXT, CONFIG_TEXT)
    if tid < 0:
        raise ValueError(f"model has no '{CONFIG_TEXT}' text element: it was not built by softgrip_env.mjcf")
    adr, size = model.text_adr[tid], model.text_size[tid]
    cfg = json.loads(bytes(model.text_data[adr : adr + size - 1]).decode())
    g = dict(cfg["gripper"])
    g["finger"] = FingerGeometry(**g["finger"])
    cfg["gripper"] = GripperGeometry(**g)
    return cfg


class GripperQueries:
    """Named, SI-valued physical queries on a gripper model (see module docstring)."""

    def __init__(self, model: mujoco.MjModel):
        self.model = model
        cfg = read_config(model)
        self.gripper: GripperGeometry = cfg["gripper"]
        self.finger_model: str = cfg["finger_model"]
        self.scene: str = cfg["scene"]
        self.n_segments: int = cfg["n_segments"]
        # models saved before the bounds were recorded have equal slices
        bounds = cfg.get("slice_bounds_m")
        self.slice_bounds_m: tuple[float, ...] = (
            uniform_slice_bounds_m(self.gripper.finger, self.n_segments) if bounds is None else tuple(bounds)
        )
        self.n_fingers = self.gripper.n_fingers
        nf = self.n_fingers
        sid = lambda n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, n)  # noqa: E731
        self.tip_site_ids = np.array([sid(names.tip_site(i)) for i in range(nf)])
        self.root_site_ids = np.array([sid(names.root_site(i)) for i in range(nf)])
        self.pressure_actuator_ids = pressure_actuator_ids(model)
        self.bend_tendon_ids = np.array(
            [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, names.bend_tendon(i)) for i in range(nf)]
        )
        self.ball_body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, names.BALL)
        self.ball_geom_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, names.BALL_GEOM)
        self.base_plate_geom_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, names.BASE_PLATE)
        self.mount_body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, names.MOUNT)
        self.mount_lift_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, names.MOUNT_LIFT)
        self.mount_slide_qpos = (
            model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, names.MOUNT_SLIDE)]
            if self.mount_lift_id >= 0
            else -1
        )
        # which finger each geom / flex belongs to (-1: none)
        self.geom_finger = np.full(model.ngeom, -1, dtype=int)
        finger_bodies = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, names.finger_body(i)) for i in range(nf)]
        for g in range(model.ngeom):
            b = model.geom_bodyid[g]
            while b > 0:
                if b in finger_bodies:
                    self.geom_finger[g] = finger_bodies.index(b)
                    break
                b = model.body_parentid[b]
        # a flex belongs to the finger whose body is an ancestor of its first vertex's body (its
        # first node's for an interpolated flex, whose vertices have no body of their own)
        self.flex_finger = np.full(model.nflex, -1, dtype=int)
        for f in range(model.nflex):
            b = model.flex_vertbodyid[model.flex_vertadr[f]]
            if b < 0:
                b = model.flex_nodebodyid[model.flex_nodeadr[f]]
            while b > 0:
                if b in finger_bodies:
                    self.flex_finger[f] = finger_bodies.index(b)
                    break
                b = model.body_parentid[b]
        self.finger_body_ids = np.array(finger_bodies)
        # the builder's sensors (scenes with an object): per finger, net contact force on the object
        # (count, fx, fy, fz; world frame) and the closest-contact distance (count, dist)
        self.contact_sensor_adrs = np.array([sensor_adr(model, names.contact_sensor(i)) for i in range(nf)])
        self.gap_sensor_adrs = np.array([sensor_adr(model, names.gap_sensor(i)) for i in range(nf)])
        self._segments: list[list[Segment]] | None = None  # made on the first surface query
        self._ref_surface: list[np.ndarray] | None = None

    # ------------------------------------------------------------------ surface points
    def _finger_segments(self, i: int) -> list[Segment]:
        samples = surface_samples(self.gripper.finger, self.slice_bounds_m)
        return registry.get(self.finger_model).surface_segments(
            self.model, i, self.gripper.finger, self.n_segments, samples, self._rest_body_pos_in_finger
        )

    def _rest_body_pos_in_finger(self, body_id: int, i: int) -> np.ndarray:
        """Position of a body's frame in finger ``i``'s frame at qpos0 (m)."""
        d = mujoco.MjData(self.model)
        mujoco.mj_kinematics(self.model, d)
        fb = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, names.finger_body(i))
        R = d.xmat[fb].reshape(3, 3)
        return R.T @ (d.xpos[body_id] - d.xpos[fb])

    def _pack_segments(self) -> None:
        """Flatten all fingers' segments into arrays, so a query is a handful of vectorised operations."""
        if self._segments is not None:
            return
        self._segments = [self._finger_segments(i) for i in range(self.n_fingers)]
        edges = [(i, sg) for i, segs in enumerate(self._segments) for sg in segs if sg.kind == "edge"]
        bodies = [(i, sg) for i, segs in enumerate(self._segments) for sg in segs if sg.kind == "body"]
        order = edges + bodies  # segment slots: all edges first, then all rigid bodies
        self._edge_a = np.array([sg.body_id for _, sg in edges], dtype=int)
        self._edge_b = np.array([sg.body_id_b for _, sg in edges], dtype=int)
        self._edge_off = np.array([sg.offset_a_m for _, sg in edges], dtype=float).reshape(-1, 3)
        self._edge_finger = np.array([i for i, _ in edges], dtype=int)
        self._body = np.array([sg.body_id for _, sg in bodies], dtype=int)
        self._body_finger = np.array([i for i, _ in bodies], dtype=int)
        self._points = np.concatenate([sg.points_local_m for _, sg in order], axis=0)
        self._slot = np.concatenate([np.full(len(sg.points_local_m), n) for n, (_, sg) in enumerate(order)])
        point_finger = np.concatenate([np.full(len(sg.points_local_m), i) for i, sg in order])
        self._finger_splits = np.cumsum(np.bincount(point_finger, minlength=self.n_fingers))[:-1]
        if not np.all(np.diff(point_finger) >= 0):
            perm = np.argsort(point_finger, kind="stable")
            self._points, self._slot = self._points[perm], self._slot[perm]

    def surface_points_finger_frame_m(self, data: mujoco.MjData) -> list[np.ndarray]:
        """Each finger's surface sample points in its own finger frame, one (n, 3) array per finger (m)."""
        self._pack_segments()
        Rf = data.xmat[self.finger_body_ids].reshape(-1, 3, 3)
        of = data.xpos[self.finger_body_ids]
        rots, origins = [], []
        if len(self._edge_a):
            fi = self._edge_finger
            Ra = data.xmat[self._edge_a].reshape(-1, 3, 3)
            pa = data.xpos[self._edge_a] + np.einsum("nij,nj->ni", Ra, self._edge_off)
            pa_f = np.einsum("nji,nj->ni", Rf[fi], pa - of[fi])
            t = np.einsum("nji,nj->ni", Rf[fi], data.xpos[self._edge_b] - of[fi]) - pa_f
            phi = np.arctan2(t[:, 0], -t[:, 2])  # rotation about the finger's -y axis
            c, sn, z, o = np.cos(phi), np.sin(phi), np.zeros_like(phi), np.ones_like(phi)
            rots.append(np.stack([c, z, -sn, z, o, z, sn, z, c], axis=1).reshape(-1, 3, 3))
            origins.append(pa_f)
        if len(self._body):
            fi = self._body_finger
            Rb = data.xmat[self._body].reshape(-1, 3, 3)
            rots.append(np.einsum("nji,njk->nik", Rf[fi], Rb))  # body rotation in the finger frame
            origins.append(np.einsum("nji,nj->ni", Rf[fi], data.xpos[self._body] - of[fi]))
        R = np.concatenate(rots, axis=0)
        origin = np.concatenate(origins, axis=0)
        s = self._slot
        pts = origin[s] + np.einsum("nij,nj->ni", R[s], self._points)
        return np.split(pts, self._finger_splits)

    def surface_points_m(self, data: mujoco.MjData) -> list[np.ndarray]:
        """World positions of each finger's surface-mesh vertices, one (n, 3) array per finger (m)."""
        out = []
        for i, p in enumerate(self.surface_points_finger_frame_m(data)):
            fb = self.finger_body_ids[i]
            out.append(data.xpos[fb] + p @ data.xmat[fb].reshape(3, 3).T)
        return out

    def set_reference_surface(self, data: mujoco.MjData) -> None:
        """Remember the current surface points (in each finger frame) as the undeformed state."""
        self._ref_surface = self.surface_points_finger_frame_m(data)

    def surface_deformation_m(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """Average and maximum surface-point displacement of each finger from its reference (m).

        Displacements are measured in each finger's frame (so a moving mount does not count):
        the fast model's analogue of the FEM's nodal "total deformation".

        Returns:
            (avg, max): arrays of shape (n_fingers,).
        """
        if self._ref_surface is None:
            raise RuntimeError("call set_reference_surface(data) on the undeformed state first")
        cur = self.surface_points_finger_frame_m(data)
        mags = [np.sqrt(((c - r) ** 2).sum(axis=1)) for c, r in zip(cur, self._ref_surface, strict=True)]
        return np.array([m.mean() for m in mags]), np.array([m.max() for m in mags])

    # ------------------------------------------------------------------ tips, bend, pressure
    def tip_positions_m(self, data: mujoco.MjData) -> np.ndarray:
        """World positions of the tip sites, shape (n_fingers, 3) (m)."""
        return data.site_xpos[self.tip_site_ids].copy()

    def tip_positions_finger_frame_m(self, data: mujoco.MjData) -> np.ndarray:
        """Tip positions in each finger's frame, shape (n_fingers, 3) (m)."""
        out = np.empty((self.n_fingers, 3))
        for i in range(self.n_fingers):
            R = data.site_xmat[self.root_site_ids[i]].reshape(3, 3)
            out[i] = R.T @ (data.site_xpos[self.tip_site_ids[i]] - data.site_xpos[self.root_site_ids[i]])
        return out

    def bend_angles_rad(self, data: mujoco.MjData) -> np.ndarray:
        """Bend measure of each finger: its bend tendon's length (rad)."""
        return data.ten_length[self.bend_tendon_ids].copy()

    def chamber_pressures_pa(self, data: mujoco.MjData) -> np.ndarray:
        """Filtered chamber pressure of each finger (the actuator activation) (Pa)."""
        adr = self.model.actuator_actadr[self.pressure_actuator_ids]
        return data.act[adr].copy()

    # ------------------------------------------------------------------ contact
    def finger_of_contact(self, contact) -> int:
        """Index of the finger touching the object in ``contact`` (an ``MjData.contact`` entry), or -1
        when it is not a finger-object contact."""
        if self.ball_geom_id < 0:
            return -1
        g1, g2 = contact.geom
        if g1 == self.ball_geom_id:
            other_geom, other_flex = g2, contact.flex[1]
        elif g2 == self.ball_geom_id:
            other_geom, other_flex = g1, contact.flex[0]
        else:
            return -1
        if other_geom >= 0:
            return int(self.geom_finger[other_geom])
        if other_flex >= 0:
            return int(self.flex_finger[other_flex])
        return -1

    def _require_sensors(self) -> np.ndarray:
        if (self.contact_sensor_adrs < 0).any():
            raise ValueError(
                f"the model has no contact sensor {names.contact_sensor(0)!r}: build a scene with a ball "
                f"(scene={self.scene!r})"
            )
        return self.contact_sensor_adrs

    def net_contact_force_vectors_n(self, sensordata: np.ndarray) -> np.ndarray:
        """Each finger's net contact force on the object, world frame (N), ``(..., n_fingers, 3)``, from
        the builder's contact sensors (``z`` up: positive where the finger bears the object up).

        Raises:
            ValueError: the scene has no object (no contact sensors).
        """
        sd = np.asarray(sensordata)
        return np.stack([sd[..., a + 1 : a + 4] for a in self._require_sensors()], axis=-2)

    def net_contact_forces_n(self, sensordata: np.ndarray) -> np.ndarray:
        """Magnitude of each finger's net contact force on the object (N), normal and friction together,
        from the builder's contact sensors; ``sensordata`` is ``(..., nsensordata)`` (one MjData's or a
        batch's), the result ``(..., n_fingers)``. That is the force the stress surrogates were fitted on.

        Raises:
            ValueError: the scene has no object (no contact sensors).
        """
        return np.linalg.norm(self.net_contact_force_vectors_n(sensordata), axis=-1)

    def contact_found(self, sensordata: np.ndarray) -> np.ndarray:
        """Whether each finger touches the object (its sensor's contact count > 0), ``(..., n_fingers)``."""
        sd = np.asarray(sensordata)
        return np.stack([sd[..., a] > 0 for a in self._require_sensors()], axis=-1)

    def clearance_m(self, sensordata: np.ndarray) -> np.ndarray:
        """Distance of each finger's closest contact with the object (m; < 0: penetration), inf where
        none lies within the object's detection margin, ``(..., n_fingers)``.

        Raises:
            ValueError: the scene has no object (no gap sensors).
        """
        if (self.gap_sensor_adrs < 0).any():
            raise ValueError(f"the model has no gap sensor {names.gap_sensor(0)!r}: build a scene with a ball")
        sd = np.asarray(sensordata)
        return np.stack([np.where(sd[..., a] > 0, sd[..., a + 1], np.inf) for a in self.gap_sensor_adrs], axis=-1)

    def diverged(self, data: mujoco.MjData) -> list[str]:
        """Names of the :data:`DIVERGENCE_WARNINGS` MuJoCo has raised on ``data`` (empty: none)."""
        return [w.name for w in DIVERGENCE_WARNINGS if data.warning[w].number > 0]

    def contact_forces_n(self, data: mujoco.MjData) -> tuple[np.ndarray, float]:
        """Normal contact force between each finger and the object, and the deepest penetration.

        Returns:
            (forces_n, penetration_m): forces of shape (n_fingers,) (N), and the largest
            finger-object penetration depth (m, 0 when nothing penetrates).
        """
        forces = np.zeros(self.n_fingers)
        pen = 0.0
        f6 = np.zeros(6)
        for k in range(data.ncon):
            c = data.contact[k]
            i = self.finger_of_contact(c)
            if i < 0:
                continue
            mujoco.mj_contactForce(self.model, data, k, f6)
            forces[i] += f6[0]
            pen = max(pen, -float(c.dist))
        return forces, pen

    def object_plate_force_n(self, data: mujoco.MjData) -> float:
        """Normal contact force between the object and the base plate (N); 0 when they do not touch."""
        total = 0.0
        f6 = np.zeros(6)
        pair = {self.ball_geom_id, self.base_plate_geom_id}
        for k in range(data.ncon):
            c = data.contact[k]
            if {int(c.geom1), int(c.geom2)} == pair:
                mujoco.mj_contactForce(self.model, data, k, f6)
                total += float(f6[0])
        return total

    def object_height_above_plate_m(self, data: mujoco.MjData) -> float:
        """Height of the object's lowest point above the base plate's upper face (m)."""
        z = data.xpos[self.ball_body_id, 2]
        return float(z - self.gripper.ball_radius_m - self.gripper.base_plate_top_m)

    def mount_lift_m(self, data: mujoco.MjData) -> float:
        """Mount height above its start (m); 0 in scenes without the slide."""
        return float(data.qpos[self.mount_slide_qpos]) if self.mount_slide_qpos >= 0 else 0.0
