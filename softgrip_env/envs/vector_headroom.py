"""Native batched vector envs of the tasks with headroom: PickPlace, StressAwareGrasp, DisturbedLift.

``gym.make_vec("SoftGrip/<Task>-v0", num_envs=N, vectorization_mode="vector_entry_point")`` makes one
of these. They are :class:`~softgrip_env.envs.vector.GraspVectorEnv` (N worlds in one
``mujoco.batch.Batch``, each on its own ``MjModel``; see :mod:`softgrip_env.envs.vector` for what is
batched) with each task's own step logic as array operations over the worlds, in the single task's
floating-point order, so that world ``i`` follows a single env seeded ``seed + i`` in a
``SyncVectorEnv`` to the last bit (``tests/test_envs_vector_headroom.py``).

Everything a task draws per episode (the near-limit object and its load fraction, PickPlace's goal
height, StressAwareGrasp's stress limits, DisturbedLift's impulse height, rate and start) is drawn by
that world's own task object in its ``reset``, from its own RNG, exactly as the single env draws it;
the batched env reads the drawn values from the task after the reset. No draw happens in a step.

* **PickPlace**: the observation is the goal-conditioned dict of the single env, batched
  (``observation`` (N, 26), ``achieved_goal`` (N, 3), ``desired_goal`` (N, 3)); the achieved goal is
  the object's centre plus the mount height, of the observed instant, before clipping (as the single
  env takes it). :meth:`PickPlaceVectorEnv.compute_reward` is the single env's, for goals of any
  leading shape (the N worlds' goals, or a replay buffer's batch).
* **StressAwareGrasp**: each world's stresses come from the surrogates evaluated on all worlds at
  once (:meth:`softgrip_env.envs.static_ball._StressEvaluator.arrays`, the single env's arithmetic in
  its order), over that world's limits; a step over a limit restarts the world's hold count.
* **DisturbedLift**: the impulse schedule (which control steps raise the mount's servo target, and
  by how much) is the single env's rule evaluated on each world's counters and draws.

Resets are not batched, as in Grasp: a near-limit reset draws objects until one is in the fingers'
reach and runs the graspable-range probes on each draw (scratch simulations of a 1 s blocked
closure), about 9-13 ms per world against 150-210 us per world-step at N = 16 on one thread, so 10-20 %
of a 400-step episode's time (measured on a loaded 2-core machine). ``scripts/bench_env.py`` leaves
the steps that reset worlds out of its ratio to the raw physics and reports the rate with them beside it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, ClassVar

import numpy as np

from softgrip_env.envs.base import SoftGripEnv
from softgrip_env.envs.disturbed_lift import DisturbedLiftEnv
from softgrip_env.envs.pick_place import GOAL_TOLERANCE_M, PickPlaceEnv, goal_distance_m
from softgrip_env.envs.stress_aware_grasp import STRESS_TERM, StressAwareGraspEnv
from softgrip_env.envs.vector import GraspVectorEnv, _keep


class PickPlaceVectorEnv(GraspVectorEnv):
    """``SoftGrip/PickPlace-v0`` as a batched vector env (see :class:`PickPlaceEnv` for the task and the
    module docstrings for what is batched): dict observations of batched arrays and a batched
    ``compute_reward``."""

    TASK = PickPlaceEnv

    def _init_task_arrays(self) -> None:
        super()._init_task_arrays()
        n = self.num_envs
        self._achieved_m = np.zeros((n, 3))  # the last returned achieved goal of each world (m)
        self._goal_m = np.zeros((n, 3))  # each world's desired goal, fixed for its episode (m)
        p = self.worlds[0]
        assert isinstance(p, PickPlaceEnv)
        # the single env's method (its term weights and order); kept so that it works after close()
        self._reward_fn = p.compute_reward

    def _store_reset_obs(self, i: int, obs: Any) -> None:
        self._obs[i] = obs["observation"]

    def _reset_world_arrays(self, i: int, w: SoftGripEnv) -> None:
        super()._reset_world_arrays(i, w)
        assert isinstance(w, PickPlaceEnv)
        self._achieved_m[i] = w._achieved_m
        self._goal_m[i] = w._goal_m

    def _after_physics(self) -> None:
        super()._after_physics()
        obs, parts = self._obs_new, self._obs_parts
        # the object centre relative to the mount at its start (unclipped, as the single env reads it)
        achieved = obs[:, parts["object_pos_m"]].copy()
        achieved[:, 2] = achieved[:, 2] + obs[:, parts["mount_height_m"].start]
        self._achieved_new = achieved
        self._distance_new = goal_distance_m(achieved, self._goal_m)
        # the hold counts steps within the goal tolerance (it replaces the lifting task's height rule)
        self._hold_new = np.where(self._distance_new < GOAL_TOLERANCE_M, self._hold_steps + 1, 0)

    def _commit_task(self, ok: np.ndarray | None) -> None:
        super()._commit_task(ok)
        _keep(self._achieved_m, self._achieved_new, ok)

    def _task_info(self, info: dict[str, np.ndarray]) -> None:
        super()._task_info(info)
        info["goal_distance_m"] = self._distance_new.copy()

    def _obs_out(self) -> dict[str, np.ndarray]:  # type: ignore[override]  # the goal-conditioned dict
        return {
            "observation": self._obs.copy(),
            "achieved_goal": self._achieved_m.copy(),
            "desired_goal": self._goal_m.copy(),
        }

    def compute_reward(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Mapping[str, Any] | Sequence[Any] | None
    ) -> float | np.ndarray:
        """The reward for any goals, as hindsight relabelling asks for it (:meth:`PickPlaceEnv.compute_reward`).

        Args:
            achieved_goal: achieved goal(s), shape (3,) or (..., 3) (m): one per world, or a replay batch.
            desired_goal: desired goal(s), the same shape (m).
            info: not read (every term depends on the goals only).

        Returns:
            An array of the leading shape (a float for one goal pair); given a step's own goals, that
            step's rewards to the last bit.
        """
        return self._reward_fn(achieved_goal, desired_goal, {} if info is None else info)

    def _vcost_distance(self) -> np.ndarray:
        return PickPlaceEnv._goal_term("distance", self._distance_new)

    def _vreward_reached(self) -> np.ndarray:
        return PickPlaceEnv._goal_term("reached", self._distance_new)

    VECTOR_REWARD_TERMS: ClassVar[Mapping[str, Callable[[Any], np.ndarray]]] = {
        "distance": _vcost_distance,
        "reached": _vreward_reached,
    }


class StressAwareGraspVectorEnv(GraspVectorEnv):
    """``SoftGrip/StressAwareGrasp-v0`` as a batched vector env (see :class:`StressAwareGraspEnv` for the
    task and the module docstrings for what is batched)."""

    TASK = StressAwareGraspEnv

    def _init_task_arrays(self) -> None:
        super()._init_task_arrays()
        p = self.worlds[0]
        assert isinstance(p, StressAwareGraspEnv)
        n = self.num_envs
        self._stress = p._stress
        self._queries = p.queries
        self._stress_slice = self._obs_parts[STRESS_TERM.name]
        self._finger_limit_pa = np.full(n, np.inf)
        self._object_limit_pa = np.full(n, np.inf)

    def _reset_world_arrays(self, i: int, w: SoftGripEnv) -> None:
        assert isinstance(w, StressAwareGraspEnv)
        self._finger_limit_pa[i] = w.finger_stress_limit_pa
        self._object_limit_pa[i] = w.object_stress_limit_pa
        super()._reset_world_arrays(i, w)

    def _episode_values(self, w: SoftGripEnv) -> dict[str, Any]:
        assert isinstance(w, StressAwareGraspEnv)
        values = super()._episode_values(w)
        values.update(finger_stress_limit_pa=w.finger_stress_limit_pa, object_stress_limit_pa=w.object_stress_limit_pa)
        return values

    def _after_physics(self) -> None:
        super()._after_physics()
        n = self.n_fingers
        net = self._queries.net_contact_forces_n(self._cur["sensordata"])  # (worlds, fingers), N
        stresses = self._stress.arrays(self._p_pa_new, net)
        self._finger_stress_new = stresses["finger_vm_max_pa"]
        self._object_stress_new = stresses["ball_stress_max_pa"]
        fractions = self._obs_new[:, self._stress_slice]
        fractions[:, :n] = self._finger_stress_new / self._finger_limit_pa[:, None]
        fractions[:, n:] = self._object_stress_new / self._object_limit_pa[:, None]
        self._obs_new[:, self._stress_slice] = fractions
        self._largest_fraction = fractions.max(axis=1)  # before clipping, as the single env takes it
        self._within_new = self._largest_fraction <= 1.0
        self._hold_new = np.where(self._within_new, self._hold_new, 0)  # only steps within the limits count

    def _task_info(self, info: dict[str, np.ndarray]) -> None:
        super()._task_info(info)
        info["finger_stress_max_pa"] = self._finger_stress_new.copy()
        info["object_stress_max_pa"] = self._object_stress_new.copy()
        info["within_stress_limits"] = self._within_new.copy()

    def _vcost_overstress(self) -> np.ndarray:
        # rewards.saturating_ramp(largest - 1, 1), on every world
        return np.minimum(np.maximum((self._largest_fraction - 1.0) / 1.0, 0.0), 1.0)

    VECTOR_REWARD_TERMS: ClassVar[Mapping[str, Callable[[Any], np.ndarray]]] = {
        **GraspVectorEnv.VECTOR_REWARD_TERMS,
        "overstress": _vcost_overstress,
    }


class DisturbedLiftVectorEnv(GraspVectorEnv):
    """``SoftGrip/DisturbedLift-v0`` as a batched vector env (see :class:`DisturbedLiftEnv` for the task
    and the module docstrings for what is batched)."""

    TASK = DisturbedLiftEnv

    def _init_task_arrays(self) -> None:
        super()._init_task_arrays()
        p = self.worlds[0]
        assert isinstance(p, DisturbedLiftEnv)
        n = self.num_envs
        self._needed_steps = p._needed_steps
        self._duration_steps = p._duration_steps
        self._impulse_height_m = np.zeros(n)
        self._impulse_rate_hz = np.zeros(n)
        self._start_step = np.zeros(n, dtype=np.int64)
        self._step_count = np.zeros(n, dtype=np.int64)  # control steps applied since each world's reset
        self._impulse = np.zeros(n, dtype=bool)

    def _reset_world_arrays(self, i: int, w: SoftGripEnv) -> None:
        super()._reset_world_arrays(i, w)
        assert isinstance(w, DisturbedLiftEnv)
        self._impulse_height_m[i] = w.impulse_height_m
        self._impulse_rate_hz[i] = w.impulse_rate_hz
        self._start_step[i] = w._start_step
        self._step_count[i] = w._step_count
        self._impulse[i] = w._impulse

    def _episode_values(self, w: SoftGripEnv) -> dict[str, Any]:
        assert isinstance(w, DisturbedLiftEnv)
        values = super()._episode_values(w)
        values.update(
            impulse_height_m=w.impulse_height_m,
            impulse_rate_hz=w.impulse_rate_hz,
            disturbance_start_s=w.disturbance_start_s,
            disturbance_end_s=w.disturbance_end_s,
        )
        return values

    def _apply_lift(self, a_lift: np.ndarray, rows: np.ndarray | None) -> None:
        super()._apply_lift(a_lift, rows)
        k = self._step_count - self._start_step  # control steps into the disturbance
        _keep(self._step_count, self._step_count + 1, rows)
        # an impulse on the step where the count of impulses (rate x time) passes an integer; the
        # products in the single env's order: (k dt) rate
        dt, rate = self.ctrl_dt_s, self._impulse_rate_hz
        passes = np.floor(k * dt * rate) > np.floor((k - 1) * dt * rate)
        impulse = (k >= 0) & (k < self._duration_steps) & ((k == 0) | passes)
        _keep(self._impulse, impulse, rows)
        hit = self._impulse if rows is None else self._impulse & rows
        if hit.any():
            lo, hi = self._lift_range_m
            raised = np.minimum(np.maximum(self._mount_target_m + self._impulse_height_m, lo), hi)
            self._ctrl[hit, self._lift_id] = raised[hit]

    def _success(self) -> np.ndarray:
        ended = self._step_count >= self._start_step + self._duration_steps + self._needed_steps
        return ended & (self._hold_new >= self._needed_steps)

    def _task_info(self, info: dict[str, np.ndarray]) -> None:
        super()._task_info(info)
        info["impulse"] = self._impulse.copy()


HEADROOM_VECTOR_ENVS: dict[type[SoftGripEnv], type[GraspVectorEnv]] = {
    PickPlaceEnv: PickPlaceVectorEnv,
    StressAwareGraspEnv: StressAwareGraspVectorEnv,
    DisturbedLiftEnv: DisturbedLiftVectorEnv,
}
"""The batched vector env of each task with headroom (those of the other tasks: ``vector.VECTOR_ENVS``)."""

__all__ = [
    "HEADROOM_VECTOR_ENVS",
    "DisturbedLiftVectorEnv",
    "PickPlaceVectorEnv",
    "StressAwareGraspVectorEnv",
]
