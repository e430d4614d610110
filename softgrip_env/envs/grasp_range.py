"""The Grasp task's graspable-range measurements: the fingers closed at p_max, freely or on the object.

:class:`GraspRangeProbe` runs them in a scratch ``MjData``, so an episode's state is never touched:
the free closure's pose and how far below the mounting face it reaches, the normal forces of a
closure on the object held still, and how far each freely closed finger would pass into the object.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from softgrip_env.mjcf.queries import GripperQueries

_FREE_CLOSURE_S = 1.5
"""Settling time of the free closure at p_max used by the graspable-range check (s): 30 pressure
time constants, and the fingers' first mode is well damped."""
_BLOCKED_CLOSURE_S = 1.0
"""Duration of the blocked closure at p_max that measures the grip's normal forces on the object (s):
20 pressure time constants (14 at the slowest randomised time constant)."""
_BLOCKING_ARMATURE = 1e3
"""Armature (kg, kg m^2) added to the object's six degrees of freedom during the blocked closure, so
that the fingers cannot move it (the distribution's objects weigh at most 51 g; even a 1 kg object
is held by a factor of 1000)."""


class GraspRangeProbe:
    """The measurements on one compiled lifting-scene model (module docstring).

    Args:
        model: the compiled model (the object on a free joint).
        queries: its queries.
        object_qpos_adr, object_dof_adr: the object's free joint's qpos and dof addresses.
        max_pressure_pa: the pressure the fingers close at (Pa).
        normal_force_slice: the task's per-finger normal-force sensors in ``sensordata``
            (``contact_slots`` contacts of 3 values per finger).
        contact_slots: contacts per finger in those sensors (dimensionless count).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        queries: GripperQueries,
        *,
        object_qpos_adr: int,
        object_dof_adr: int,
        max_pressure_pa: float,
        normal_force_slice: slice,
        contact_slots: int,
    ) -> None:
        self.model, self.queries = model, queries
        self.scratch = mujoco.MjData(model)
        self._q, self._dof = object_qpos_adr, object_dof_adr
        self._p_max = max_pressure_pa
        self._force_slice, self._slots = normal_force_slice, contact_slots
        self._p_ids = queries.pressure_actuator_ids

    def free_closure_qpos(self) -> np.ndarray:
        """qpos of the fingers closed freely at p_max for ``_FREE_CLOSURE_S``, the object far away."""
        m, s = self.model, self.scratch
        mujoco.mj_resetData(m, s)
        s.qpos[self._q : self._q + 3] = (1.0, 1.0, 1.0)  # out of reach; it falls freely
        s.ctrl[self._p_ids] = self._p_max
        mujoco.mj_step(m, s, nstep=math.ceil(_FREE_CLOSURE_S / m.opt.timestep))
        return s.qpos.copy()

    def reach_depth_m(self, closed_qpos: np.ndarray, mount_height_m: float) -> float:
        """How far below the mounting face (at ``mount_height_m``) the lowest surface point of the fingers
        posed at ``closed_qpos`` lies (m)."""
        m, s = self.model, self.scratch
        s.qpos[:] = closed_qpos
        mujoco.mj_kinematics(m, s)
        lowest = min(float(points[:, 2].min()) for points in self.queries.surface_points_m(s))
        return mount_height_m - lowest

    def blocked_closure_forces_n(self, data: mujoco.MjData) -> np.ndarray:
        """Normal force of each finger on the object where it stands in ``data``, the fingers closed at
        p_max on it for ``_BLOCKED_CLOSURE_S`` from straight while the object is held still (N).

        A large armature on the object's degrees of freedom holds it, so the forces are those of the
        fingers alone, read from the task's contact sensors as in the observation.
        """
        m, s, d = self.model, self.scratch, data
        mujoco.mj_resetData(m, s)
        q, dof = self._q, self._dof
        s.qpos[q : q + 7] = d.qpos[q : q + 7]
        s.mocap_pos[:] = d.mocap_pos
        s.ctrl[self._p_ids] = self._p_max
        armature = m.dof_armature[dof : dof + 6].copy()
        m.dof_armature[dof : dof + 6] += _BLOCKING_ARMATURE
        try:
            mujoco.mj_step(m, s, nstep=math.ceil(_BLOCKED_CLOSURE_S / m.opt.timestep))
        finally:
            m.dof_armature[dof : dof + 6] = armature
        n = len(self._p_ids)
        return s.sensordata[self._force_slice].reshape(n, self._slots, 3)[:, :, 0].sum(axis=1)

    def overlap_m(self, closed_qpos: np.ndarray, data: mujoco.MjData) -> np.ndarray:
        """How far each finger, posed at ``closed_qpos``, would pass into the object as placed in ``data``
        (m, per finger; 0 where it does not reach it), from MuJoCo's collision detection."""
        m, s, d = self.model, self.scratch, data
        s.qpos[:] = closed_qpos
        q = self._q
        s.qpos[q : q + 7] = d.qpos[q : q + 7]
        s.mocap_pos[:] = d.mocap_pos
        mujoco.mj_fwdPosition(m, s)
        overlap = np.zeros(len(self._p_ids))
        for k in range(s.ncon):
            c = s.contact[k]
            i = self.queries.finger_of_contact(c)
            if i >= 0:
                overlap[i] = max(overlap[i], -float(c.dist))
        return overlap
