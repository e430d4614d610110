"""Native batched vector envs of the SoftGrip tasks: N worlds stepped together in one ``mujoco.batch.Batch``.

``gym.make_vec("SoftGrip/<Task>-v0", num_envs=N, vectorization_mode="vector_entry_point")`` makes
one of these (the registered ids carry them as ``vector_entry_point``; those of the tasks with
headroom, built on :class:`GraspVectorEnv`, are in :mod:`softgrip_env.envs.vector_headroom`). The N worlds run on
MuJoCo's batch API (``mujoco.batch``: one state row per world, stepped on ``n_threads`` native
threads with the GIL released), and the observations, rewards, terminations and infos are numpy
operations over all worlds at once. Given the same seeds and actions, world ``i`` follows exactly
the trajectory of a single env ``gym.make(id)`` reset with seed ``seed + i`` inside a
``SyncVectorEnv`` (the same observations, rewards, flags and infos, to the last bit;
``tests/test_envs_vector.py``).

What is batched, and what is not
--------------------------------
* **Physics**: every step of every world goes through the batch, one ``Batch.rollout`` call of
  ``n_substeps`` substeps per control step that records the observed fields after each substep, so
  that the observation is of the single env's instant (the start of the last substep): ``act``,
  ``qvel`` and ``qpos`` as they were after substep ``n_substeps - 1``, and ``sensordata`` and the
  object's pose (``xpos``, Grasp also ``xmat``) as the last substep computed them (as after ``mj_step``). The batch
  API loads each row into an ``MjData`` with ``mj_setState`` (``mjSTATE_INTEGRATION``, warm start
  included) and steps it with ``mj_step``, so its results are those of a loop of ``mj_step`` over one
  ``MjData`` per world, at any thread count (MuJoCo's documented guarantee; the tests find it so, to
  the last bit, against single envs and across 1 and 2 threads). One difference is handled: a
  rollout stops a world whose warning counters rise, where ``mj_step`` goes on (and resets the data
  after a divergence); such a world, rare, is stepped again from its starting state with ``mj_step``
  on its own task's ``MjData`` and written back to its row.
* **Step logic** (actions to controls, the mount's speed command, observation, reward terms,
  success counter, termination, divergence, time limit, info): array operations over the worlds,
  written in the same floating-point order as the single task's Python arithmetic (which is what
  makes them identical to the last bit; sums of a few values are added left to right, not with
  numpy's pairwise sum).
* **Resets** run the single task's own ``reset`` on that world's task object (one per world, deep
  copies of one constructed task, so construction costs one compile), which draws from that
  world's RNG exactly as the single env does, and its resulting integration state is written into
  the world's batch row. A reset is once per episode (200-400 steps): about 0.4 ms per world for
  StaticBall and LiftingBall (a fraction of a percent of an episode's stepping), but about 13 ms for
  Grasp, whose graspable-range probes are scratch simulations of their own (a 1 s blocked closure),
  about a tenth of a Grasp episode's time at N = 64 (measured on a loaded 2-core machine); running
  those probes for all resetting worlds in one batch is the next step if it matters. Keeping the
  reset in the task keeps its distribution in one place.
* **Grasp** draws a new object (and, if enabled, new finger factors) at every reset, which edits
  that world's ``MjModel`` in place (geom type and size, mass, friction, gains; ``mj_setConst``)
  and runs the graspable-range probe simulations on that world's own scratch ``MjData``. Each world
  therefore has its own model (``Batch.set_models``, set again after each reset that edited one):
  all of them share one compiled layout, so one batch steps all worlds whatever their objects.
  StaticBall and LiftingBall never edit their model and run every world on the batch's one model.

Not supported here (a clear ``ValueError``): rendering (``render_mode`` must be None; render a
single env), and StaticBall's ``deformation_info`` (a per-world surface measure of 1800 points, more
than the physics).

Autoreset follows Gymnasium 1.x ``AutoresetMode.NEXT_STEP`` (``metadata["autoreset_mode"]``): the
step after a world's episode ended resets that world, ignores its action and returns its reset
observation with reward 0, ``terminated = truncated = False``. ``max_episode_steps`` (from the
registered spec through ``make_vec``) truncates as Gymnasium's ``TimeLimit`` does.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping, Sequence
from typing import Any, ClassVar

import mujoco
import numpy as np
from gymnasium import error as gym_error
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from mujoco import batch

from softgrip_env.checks import is_integer
from softgrip_env.envs import lifting_ball
from softgrip_env.envs.base import CONTACT_SLOTS, SoftGripEnv
from softgrip_env.envs.grasp import GraspEnv
from softgrip_env.envs.lifting_ball import LiftingBallEnv
from softgrip_env.envs.static_ball import StaticBallEnv

_STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION
"""What a batch row holds: the integration state (``mjb_nstate``)."""

_STATE_ITEMS = ("act", "qvel", "qpos")
"""State fields the observation reads at the start of the last substep."""
_SPHERE, _CYLINDER = int(mujoco.mjtGeom.mjGEOM_SPHERE), int(mujoco.mjtGeom.mjGEOM_CYLINDER)
"""Geom types as plain ints: an array compared with MuJoCo's enum objects goes element by element in Python."""

MAX_NUM_ENVS = 65536
"""Largest ``num_envs`` (dimensionless count): far beyond what one machine's memory steps usefully."""
MAX_THREADS = 1024
"""Largest ``n_threads`` (dimensionless count)."""


def _check_count(label: str, value: Any, top: int) -> int:
    if isinstance(value, bool) or not is_integer(value):
        raise TypeError(f"{label}={value!r} must be an integer in 1..{top} (count)")
    if not 1 <= value <= top:
        raise ValueError(f"{label}={value!r} is invalid: valid range is integers 1..{top} (count)")
    return int(value)


def _as_slice(ids: np.ndarray) -> slice | np.ndarray:
    """Consecutive ids as a slice (a view, no gather), else the ids."""
    ids = np.asarray(ids)
    if ids.size and np.array_equal(ids, np.arange(ids[0], ids[0] + ids.size)):
        return slice(int(ids[0]), int(ids[0]) + ids.size)
    return ids


def _row_sum(columns: np.ndarray) -> np.ndarray:
    """Sum over the last axis added left to right from 0.0, as Python's ``sum`` adds a few values
    (numpy's pairwise sum may round differently)."""
    out = columns[..., 0] + 0.0
    for k in range(1, columns.shape[-1]):
        out = out + columns[..., k]
    return out


def _keep(dst: np.ndarray, src: np.ndarray, rows: np.ndarray | None) -> None:
    """``dst[rows] = src[rows]``; all rows (one plain copy) when ``rows`` is None."""
    if rows is None:
        dst[...] = src
    else:
        dst[rows] = src[rows]


class SoftGripVectorEnv(VectorEnv):
    """N worlds of one SoftGrip task in one ``mujoco.batch.Batch`` (module docstring).

    Subclasses set ``TASK`` (the single task class) and declare in ``VECTOR_REWARD_TERMS`` an array
    function for each of its reward terms (unweighted, one value per world; the sign and the weight
    are the single task's).

    Args:
        num_envs: number of worlds (dimensionless count, >= 1).
        n_threads: native threads of the batch (dimensionless count, >= 1); the results do not depend
            on it.
        max_episode_steps: truncate each world's episode after this many steps (count, >= 1), as
            Gymnasium's ``TimeLimit``; ``make_vec`` passes the registered value; None: no limit.
        **kwargs: the task's keyword arguments (those of ``gym.make(id, ...)``).

    Raises:
        TypeError: a count that is not an integer, or an unknown task argument.
        ValueError: a count outside its range, a ``render_mode``, or a task argument outside its range.
    """

    TASK: ClassVar[type[SoftGripEnv]] = SoftGripEnv
    PER_WORLD_MODELS: ClassVar[bool] = False
    """Whether a reset edits the world's model (each world then runs on its own ``MjModel``)."""

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        *,
        n_threads: int = 1,
        max_episode_steps: int | None = None,
        **kwargs: Any,
    ) -> None:
        self.num_envs = _check_count("num_envs", num_envs, MAX_NUM_ENVS)
        self.n_threads = _check_count("n_threads", n_threads, MAX_THREADS)
        self.max_episode_steps = (
            None if max_episode_steps is None else _check_count("max_episode_steps", max_episode_steps, 2**31 - 1)
        )
        if kwargs.get("render_mode") is not None:
            raise ValueError(
                f"render_mode={kwargs['render_mode']!r} is invalid for the batched vector env: valid value is None "
                f"(render a single env, gym.make(id, render_mode=...))"
            )
        for name, default in (("obs_mode", "state"), ("reward_mode", "dense")):
            if name == "obs_mode" and not self.TASK.PRESENTS_OBS_MODES:
                continue  # a task with one observation of its own (the goal-conditioned dict) refuses the others itself
            if kwargs.get(name, default) != default:
                raise ValueError(
                    f"{name}={kwargs[name]!r} is invalid for the batched vector env: valid value is {default!r} "
                    f"(use gym.make_vec(id, num_envs, vectorization_mode='sync', {name}=...))"
                )
        self._check_task_kwargs(kwargs)
        prototype = self.TASK(**kwargs)
        # deep copies of one constructed task: a world's task is a function of the arguments only (its
        # construction draws nothing), and a copy continues exactly like the original (test_envs_copies)
        self.worlds: list[SoftGripEnv] = [prototype] + [copy.deepcopy(prototype) for _ in range(self.num_envs - 1)]
        self.task_kwargs = dict(kwargs)
        self.render_mode = None
        self.metadata = {**type(self).metadata, "render_fps": prototype.metadata["render_fps"]}
        self.single_action_space = prototype.action_space
        self.single_observation_space = prototype.observation_space
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.observation_structure = dict(prototype.observation_structure)
        self.action_structure = dict(prototype.action_structure)
        self.reward_weights = dict(prototype.reward_weights)
        self.ctrl_dt_s, self.n_substeps = prototype.ctrl_dt_s, prototype.n_substeps

        self._batch = batch.Batch(prototype.model, nsim=self.num_envs, nthread=self.n_threads)
        if self.PER_WORLD_MODELS:
            self._batch.set_models([w.model for w in self.worlds])
        self._init_layout(prototype)
        self._terms = self._resolve_terms(prototype)
        n, nf = self.num_envs, self.n_fingers
        self._p_cmd_pa = np.zeros((n, nf))
        self._p_pa = np.zeros((n, nf))
        self._forces_n = np.zeros((n, nf))
        self._obs = np.zeros((n, self._obs_low.size))
        self._obs_new = np.zeros_like(self._obs)  # the observation being built in a step (all worlds)
        self._last_obs = np.zeros_like(self._obs)
        self._last_info: dict[str, Any] = {}
        self._elapsed = np.zeros(n, dtype=np.int64)
        self._autoreset = np.zeros(n, dtype=bool)
        self._needs_reset = True
        self._init_task_arrays()
        self._init_records()

    # ------------------------------------------------------------------ construction
    def _check_task_kwargs(self, kwargs: dict[str, Any]) -> None:
        """Hook: refuse task arguments the batched env does not support."""

    def _init_layout(self, p: SoftGripEnv) -> None:
        """Ids, addresses and the batch's bound arrays, from the prototype task (the single env's own)."""
        b = self._batch
        self.n_fingers = p.n_fingers
        self.max_pressure_pa = p.max_pressure_pa
        self._has_lift = p.HAS_LIFT
        self._n_p = p._n_pressure_actions
        self._half_max_pressure_pa = p._half_max_pressure_pa
        self._inv_max_pressure = p._inv_max_pressure
        self._p_ids = _as_slice(p._p_ids)
        self._p_act_adr = _as_slice(p._p_act_adr)
        self._obj_dof = p._obj_dof
        self._obs_low, self._obs_high = p._obs_low.copy(), p._obs_high.copy()
        self._fatal = np.arange(p._fatal_warnings.start, p._fatal_warnings.stop)
        self._force_slice = p._force_slice
        self._kinematics_slice = p._kinematics_slice
        self._obs_kinematics_slice = p._obs_kinematics_slice
        offsets, start = {}, 0
        for name, size in p.observation_structure.items():
            offsets[name] = slice(start, start + size)
            start += size
        self._obs_parts = offsets
        self._ctrl = b.bind("ctrl")
        self._state_views = {item: b.bind(item) for item in _STATE_ITEMS}
        self._record_items: list[str] = [*_STATE_ITEMS, "sensordata"]  # tasks add the fields they read
        if self._has_lift:
            self._lift_id = p._lift_id
            self._slide_qpos, self._slide_dof = p._slide_qpos, p._slide_dof
            self._lift_range_m = p._lift_range_m

    def _init_task_arrays(self) -> None:
        """Hook: the task's per-world arrays (the single task's episode variables, one per world)."""

    def _resolve_terms(self, p: SoftGripEnv) -> list[tuple[str, float, Callable[[Any], np.ndarray]]]:
        """``(info key, sign x weight, array function)`` of every reward term, in the single task's order."""
        terms = []
        for key, weight, sign, _fn in p._terms:
            term = key.removeprefix("reward_")
            fn = type(self).VECTOR_REWARD_TERMS.get(term)
            if fn is None:
                raise TypeError(f"{type(self).__name__}.VECTOR_REWARD_TERMS has no array function for {term!r}")
            terms.append((key, sign * weight, fn))
        return terms

    # ------------------------------------------------------------------ Gymnasium API
    def reset(
        self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the worlds (all, or those of ``options["reset_mask"]``).

        Args:
            seed: an int (world ``i`` gets ``seed + i``, as ``SyncVectorEnv`` does), one seed per world,
                or None.
            options: passed to each world's task reset; ``"reset_mask"`` (bool, (num_envs,)) picks the worlds.

        Returns:
            ``(observations, infos)``, the infos as Gymnasium's vector envs give them (arrays and ``_key`` masks).
        """
        n = self.num_envs
        if isinstance(seed, bool):
            raise TypeError(f"seed={seed!r} must be an int, one seed per world, or None")
        one_seed = isinstance(seed, int | np.integer)
        super().reset(seed=int(seed) if one_seed else None)  # type: ignore[arg-type]
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, int | np.integer):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed has {len(seeds)} values: expected one per world ({n})")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            ids = np.arange(n)
        else:
            mask = np.asarray(mask)
            if mask.dtype != np.bool_ or mask.shape != (n,):
                raise ValueError(f"options['reset_mask'] must be a bool array of shape ({n},), got {mask!r}")
            if self._needs_reset and not mask.all():
                raise ValueError("options['reset_mask'] must select every world at the first reset")
            ids = np.flatnonzero(mask)
            if ids.size == 0:
                raise ValueError("options['reset_mask'] must select at least one world")
        infos = self._reset_worlds(ids, [seeds[i] for i in ids], options)
        self._needs_reset = False
        self._autoreset[ids] = False
        return self._obs_out(), infos

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Advance every world one control period (a world whose episode ended at the last step is reset instead).

        Args:
            actions: (num_envs, action size) normalised commands in [-1, 1] (dimensionless); clipped.

        Returns:
            ``(observations, rewards, terminations, truncations, infos)``, each of the worlds' instant at the
            start of the last physics substep.

        Raises:
            gymnasium.error.ResetNeeded: ``step`` before the first ``reset``.
            ValueError: actions of the wrong shape, or with NaN or infinity.
        """
        if self._needs_reset:
            raise gym_error.ResetNeeded("Cannot call step() before reset()")
        a = self._check_actions(actions)
        resetting = self._autoreset.copy()
        n_reset = int(resetting.sum())
        reset_infos: dict[str, Any] = {}
        if n_reset:
            # the reset worlds first: their rows are loaded before the others step, and they do not step
            reset_infos = self._reset_worlds(np.flatnonzero(resetting), [None] * n_reset, {})
        n = self.num_envs
        if n_reset == n:
            self._autoreset[:] = False
            zeros = np.zeros(n, dtype=bool)
            return self._obs_out(), np.zeros(n), zeros, zeros.copy(), reset_infos
        rows = None if n_reset == 0 else ~resetting  # the stepping worlds; None: all (no masked copies)
        prev_obs, prev_info = self._last_obs, self._last_info
        self._apply_actions(a, rows)
        failed = self._physics(rows)
        obs, info, rewards, terminated, diverged = self._after_step(rows, failed)
        self._elapsed += 1 if rows is None else rows
        truncated = diverged.copy()
        if self.max_episode_steps is not None:
            truncated |= self._elapsed >= self.max_episode_steps
        if diverged.any():  # as the single env: the last finite observation and info, zero reward
            obs[diverged] = prev_obs[diverged]
            for key, value in info.items():
                if key in prev_info:
                    value[diverged] = prev_info[key][diverged]
            for key, *_ in self._terms:
                info[key][diverged] = 0.0
            info["sim_unstable"][diverged] = True
            rewards[diverged] = 0.0
            terminated[diverged] = False
        present = np.ones(n, dtype=bool) if rows is None else rows
        if rows is None:
            self._obs[:] = obs
            self._last_obs = obs
            self._last_info = info  # as the single env, which keeps the info it returns
        else:
            self._obs[rows] = obs[rows]
            self._last_obs = self._last_obs.copy()
            self._last_obs[rows] = obs[rows]
            for out in (rewards, terminated, truncated):
                out[resetting] = 0
            self._remember_info(info, rows)
        infos = self._vector_info(info, present)
        if n_reset:
            self._merge_reset_infos(infos, reset_infos, resetting)
        for i in np.flatnonzero(diverged).tolist():  # MuJoCo's warnings by name, as the single env reports them
            counts = self._batch.warning[i, :, 1].tolist()
            warnings = {mujoco.mjtWarning(j).name: int(c) for j, c in enumerate(counts) if c}
            self._add_info(infos, {"mujoco_warnings": warnings}, i)
        self._autoreset = terminated | truncated
        return self._obs_out(), rewards, terminated, truncated, infos

    def close_extras(self, **kwargs: Any) -> None:
        """Release the worlds' tasks and the batch."""
        for w in self.worlds:
            w.close()
        self.worlds = []

    # ------------------------------------------------------------------ resets
    def _reset_worlds(self, ids: np.ndarray, seeds: list[int | None], options: dict[str, Any]) -> dict[str, Any]:
        """Run each world's task reset and load its state into the batch row (module docstring)."""
        b = self._batch
        infos: dict[str, Any] = {}
        for i, s in zip(ids.tolist(), seeds, strict=True):
            w = self.worlds[i]
            obs, info = w.reset(seed=s, options=options or None)
            mujoco.mj_getState(w.model, w.data, b.state[i], _STATE_SPEC)
            b.warning[i, :, 0] = w.data.warning.lastinfo
            b.warning[i, :, 1] = w.data.warning.number
            self._store_reset_obs(i, obs)
            self._elapsed[i] = 0
            self._reset_world_arrays(i, w)
            self._add_info(infos, info, i)
        self._last_obs = self._last_obs.copy()  # a new array: the old one may be in use as a step's observation
        self._last_obs[ids] = self._obs[ids]
        self._remember_info(infos, ids)
        if self.PER_WORLD_MODELS:
            b.set_models([w.model for w in self.worlds])  # the resets edited them: set them again
        return infos

    def _store_reset_obs(self, i: int, obs: Any) -> None:
        """Hook: keep world ``i``'s reset observation (the single task's, as its ``reset`` returned it)."""
        self._obs[i] = obs

    def _remember_info(self, infos: Mapping[str, Any], rows: np.ndarray) -> None:
        """Keep the rows ``rows`` of ``infos`` as those worlds' last info (what a diverged step repeats)."""
        last_info = dict(self._last_info)  # new arrays: the old ones may have been handed out
        for key, value in infos.items():
            if key.startswith("_"):
                continue
            old = last_info.get(key)
            last = np.zeros_like(value) if old is None else old.copy()
            last[rows] = value[rows]
            last_info[key] = last
        self._last_info = last_info

    def _reset_world_arrays(self, i: int, w: SoftGripEnv) -> None:
        """Hook: world ``i``'s per-world arrays from its task just reset (extend with super)."""
        self._p_cmd_pa[i] = w._p_cmd_pa
        self._p_pa[i] = w._p_pa
        self._forces_n[i] = w._forces_n

    def _merge_reset_infos(self, infos: dict[str, Any], reset_infos: dict[str, Any], resetting: np.ndarray) -> None:
        """Write the reset worlds' infos into the step's (their masks true only where they have the key)."""
        for key, value in reset_infos.items():
            if key.startswith("_"):
                continue
            if key not in infos:
                infos[key] = value
                infos[f"_{key}"] = reset_infos[f"_{key}"].copy()
                continue
            infos[key][resetting] = value[resetting]
        for key in [k for k in infos if not k.startswith("_")]:
            mask = infos[f"_{key}"]
            mask[resetting] = key in reset_infos
            if key not in reset_infos:
                infos[key][resetting] = np.zeros_like(infos[key][resetting])

    # ------------------------------------------------------------------ a step
    def _check_actions(self, actions: Any) -> np.ndarray:
        shape = self.action_space.shape
        if getattr(actions, "dtype", None) == np.bool_:
            raise ValueError(f"actions hold booleans: expected numbers in [-1, 1], shape {shape}")
        try:
            a = np.asarray(actions, dtype=np.float64)  # a float32 action converts exactly, as the single env's
        except (TypeError, ValueError) as exc:
            raise ValueError(f"actions are not numeric: expected shape {shape}") from exc
        if a.shape != shape:
            raise ValueError(f"actions have shape {a.shape}: expected {shape} (num_envs, {self.action_structure})")
        if not np.isfinite(a).all():
            raise ValueError("actions contain NaN or infinity: valid range is [-1, 1]")
        return np.minimum(np.maximum(a, -1.0), 1.0)

    def _apply_actions(self, a: np.ndarray, rows: np.ndarray | None) -> None:
        n_p = self._n_p
        commands = (a[:, :n_p] + 1.0) * self._half_max_pressure_pa
        p_cmd = commands if n_p == self.n_fingers else np.repeat(commands, self.n_fingers, axis=1)
        _keep(self._p_cmd_pa, p_cmd, rows)
        self._ctrl[:, self._p_ids] = self._p_cmd_pa
        if self._has_lift:
            self._apply_lift(a[:, n_p], rows)

    def _apply_lift(self, a_lift: np.ndarray, rows: np.ndarray | None) -> None:
        """Hook: the mount's speed command."""

    def _init_records(self) -> None:
        """Buffers of the fields each step records (``Batch.rollout``), and full-size arrays for steps in
        which only some worlds step."""
        d, n, ns = self.worlds[0].data, self.num_envs, self.n_substeps
        self._rec_out: dict[str, np.ndarray] = {}
        self._full: dict[str, np.ndarray] = {}
        for item in self._record_items:
            field = np.asarray(getattr(d, item))
            self._rec_out[item] = np.empty((n, ns, *field.shape), dtype=field.dtype)
            self._full[item] = np.zeros((n, *field.shape), dtype=field.dtype)
        self._cur: dict[str, np.ndarray] = dict(self._full)

    def _physics(self, rows: np.ndarray | None) -> np.ndarray:
        """Run the control step's substeps on the worlds ``rows`` (None: all) and point ``self._cur`` at
        what the step observes: ``act``, ``qvel``, ``qpos`` at the start of the last substep, the other
        recorded fields as the last substep computed them; return a mask of the worlds in which MuJoCo
        raised an error.

        One ``Batch.rollout`` call records the fields after every substep (a second ``step`` call between
        the substeps costs each world another state load, 2-10 % of the physics). A rollout stops a world
        whose warning counters rise, where ``mj_step`` goes on (and, after a divergence, resets it), so such
        a world is run again from its starting state with ``mj_step`` on its task's own ``MjData``: the
        same computation the batch does, so the result is ``mj_step``'s, bit for bit."""
        b, n, ns = self._batch, self.num_envs, self.n_substeps
        start_state, start_warnings = b.state.copy(), b.warning.copy()
        failed = np.zeros(n, dtype=bool)
        out = self._rec_out if rows is None else None
        try:
            rec = b.rollout(ns, record=self._record_items, ids=rows, out=out)
        except batch.SimulationError as exc:  # those worlds kept their state; they count as diverged
            failed[list(getattr(exc, "ids", []))] = True
            rec = self._rec_out if out is not None else {k: v[rows] for k, v in self._rec_out.items()}
        cur = self._cur
        for item in self._record_items:
            k = ns - 2 if item in _STATE_ITEMS else ns - 1
            if k < 0:  # one substep: the state at its start is the step's starting state
                value = self._state_of(start_state, item)
            else:
                value = rec[item][:, k]
            if rows is None and k >= 0:
                cur[item] = value  # a view of the record buffer
            else:
                full = self._full[item]
                if value.shape[0] == n:
                    full[...] = value
                else:  # the stepped worlds' rows only
                    full[rows] = value
                cur[item] = full
        rose = (b.warning[:, :, 1] != start_warnings[:, :, 1]).any(axis=1) & ~failed
        if rows is not None:
            rose &= rows
        for i in np.flatnonzero(rose).tolist():
            self._step_world_exactly(i, start_state[i], start_warnings[i])
        self._read_state()
        return failed

    def _state_of(self, state_rows: np.ndarray, item: str) -> np.ndarray:
        """Field ``item`` of every world from a copy of the batch's state rows."""
        view = self._state_views[item]
        offset = (view.ctypes.data - self._batch.state.ctypes.data) // view.itemsize
        return state_rows[:, offset : offset + view.shape[1]]

    def _step_world_exactly(self, i: int, start: np.ndarray, warnings: np.ndarray) -> None:
        """World ``i``'s control step with ``mj_step`` on its task's ``MjData``, from its starting state,
        into ``self._cur`` and its batch row (see :meth:`_physics`)."""
        w, b, cur = self.worlds[i], self._batch, self._cur
        m, d = w.model, w.data
        mujoco.mj_setState(m, d, np.ascontiguousarray(start), _STATE_SPEC)
        d.warning.lastinfo[:] = warnings[:, 0]
        d.warning.number[:] = warnings[:, 1]
        if self.n_substeps > 1:
            mujoco.mj_step(m, d, nstep=self.n_substeps - 1)
        for item in _STATE_ITEMS:
            cur[item][i] = getattr(d, item)
        mujoco.mj_step(m, d)
        for item in self._record_items:
            if item not in _STATE_ITEMS:
                cur[item][i] = getattr(d, item)
        mujoco.mj_getState(m, d, b.state[i], _STATE_SPEC)
        b.warning[i, :, 0] = d.warning.lastinfo
        b.warning[i, :, 1] = d.warning.number

    def _read_state(self) -> None:
        """The observed parts of ``act``, ``qvel`` and ``qpos`` at the start of the last substep."""
        obs, parts, cur = self._obs_new, self._obs_parts, self._cur
        qvel = cur["qvel"]
        self._p_pa_new = cur["act"][:, self._p_act_adr].copy()
        obs[:, parts["chamber_pressure_fraction"]] = self._p_pa_new * self._inv_max_pressure
        vel = obs[:, parts["object_vel_m_s"]]
        dof = self._obj_dof
        if dof >= 0:
            vel[:] = qvel[:, dof : dof + 3]
        if self._has_lift:
            vel[:, 2] = vel[:, 2] - qvel[:, self._slide_dof]
            obs[:, parts["mount_height_m"].start] = cur["qpos"][:, self._slide_qpos]
        obs[:, parts["object_vel_m_s"]] = vel

    def _after_step(
        self, rows: np.ndarray | None, failed: np.ndarray
    ) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray]:
        """Observation, info, reward, termination and divergence of every world (``rows``: the stepped
        worlds, None for all; the others' values are computed and left out)."""
        obs = self._obs_new
        sensors = self._cur["sensordata"]
        obs[:, self._obs_kinematics_slice] = sensors[:, self._kinematics_slice]
        normal = sensors[:, self._force_slice].reshape(self.num_envs, self.n_fingers, CONTACT_SLOTS, 3)[..., 0]
        forces = _row_sum(normal)
        obs[:, self._obs_parts["contact_force_n"]] = forces
        self._forces_step = forces
        self._after_physics()
        warned = (self._batch.warning[:, self._fatal, 1] > 0).any(axis=1)
        nonfinite = ~np.isfinite(obs.sum(axis=1))  # before clipping: NaN or inf anywhere
        diverged = warned | nonfinite | failed
        if rows is not None:
            diverged &= rows
        finished = np.minimum(np.maximum(obs, self._obs_low), self._obs_high)
        _keep(self._p_pa, self._p_pa_new, rows)
        _keep(self._forces_n, forces, rows)
        if diverged.any():
            ok = ~diverged if rows is None else rows & ~diverged
            self._commit_task(ok)
        else:
            self._commit_task(rows)
        info = self._step_info()
        reward = np.zeros(self.num_envs)
        for key, factor, fn in self._terms:
            value = factor * fn(self)
            info[key] = value
            reward = reward + value
        term = self._terminated()
        return finished, info, reward, term, diverged

    def _after_physics(self) -> None:
        """Hook: the task's per-step quantities from the outputs (into ``*_new`` arrays, committed later)."""

    def _commit_task(self, ok: np.ndarray | None) -> None:
        """Hook: keep the new per-step task quantities of the worlds ``ok`` (stepped and not diverged;
        None: all)."""

    def _step_info(self) -> dict[str, np.ndarray]:
        info: dict[str, np.ndarray] = {
            "chamber_pressure_cmd_pa": self._p_cmd_pa.copy(),
            "chamber_pressure_pa": self._p_pa_new.copy(),
            "contact_force_n": self._forces_step.copy(),
            "finger_contact": self._forces_step > 0.0,
            "sim_unstable": np.zeros(self.num_envs, dtype=bool),
        }
        self._task_info(info)
        return info

    def _task_info(self, info: dict[str, np.ndarray]) -> None:
        """Hook: the task's info keys, one row per world."""

    def _terminated(self) -> np.ndarray:
        """Hook: which worlds reached a terminal state."""
        return np.zeros(self.num_envs, dtype=bool)

    def _vector_info(self, info: dict[str, np.ndarray], present: np.ndarray) -> dict[str, Any]:
        """Gymnasium's vector info: each key with its ``_key`` mask."""
        out: dict[str, Any] = {}
        for key, value in info.items():
            out[key] = value
            out[f"_{key}"] = present.copy()
        return out

    def _obs_out(self) -> np.ndarray:
        return self._obs.copy()

    # ------------------------------------------------------------------ shared reward terms
    def _vreward_grip(self) -> np.ndarray:
        weakest = self._forces_step.min(axis=1)
        return np.minimum(np.maximum(weakest / self._target_force_n(), 0.0), 1.0)

    def _vcost_pressure(self) -> np.ndarray:
        return _row_sum(self._p_cmd_pa) / (self.n_fingers * self.max_pressure_pa)

    VECTOR_REWARD_TERMS: ClassVar[Mapping[str, Callable[[Any], np.ndarray]]] = {
        "grip": _vreward_grip,
        "pressure": _vcost_pressure,
    }
    """Term name -> array function of the terms the tasks share."""

    def _target_force_n(self) -> np.ndarray | float:
        return float(self.worlds[0].target_force_n)  # type: ignore[attr-defined]


class StaticBallVectorEnv(SoftGripVectorEnv):
    """``SoftGrip/StaticBall-v0`` as a batched vector env (see :class:`StaticBallEnv` for the task and
    this module's docstring for what is batched); ``deformation_info=True`` is not supported."""

    TASK = StaticBallEnv

    def _check_task_kwargs(self, kwargs: dict[str, Any]) -> None:
        if kwargs.get("deformation_info"):
            raise ValueError(
                "deformation_info=True is invalid for the batched vector env: valid value is False (the surface "
                "measure is per world and costs more than the physics; use single envs for it)"
            )

    def _init_task_arrays(self) -> None:
        p = self.worlds[0]
        assert isinstance(p, StaticBallEnv)
        adr = [int(a) for a in p.queries.contact_sensor_adrs]
        self._net_idx = np.array([[a + 1, a + 2, a + 3] for a in adr])
        self._stress = p._stress

    def _task_info(self, info: dict[str, np.ndarray]) -> None:
        v = self._cur["sensordata"][:, self._net_idx]  # (n, fingers, 3)
        x, y, z = v[..., 0], v[..., 1], v[..., 2]
        net = np.sqrt(x * x + y * y + z * z)
        info["contact_force_net_n"] = net
        if self._stress is not None:  # the single env's arithmetic, in its order, on all worlds at once
            info.update(self._stress.arrays(self._p_pa_new, net))


class LiftingBallVectorEnv(SoftGripVectorEnv):
    """``SoftGrip/LiftingBall-v0`` as a batched vector env (see :class:`LiftingBallEnv` for the task and
    this module's docstring for what is batched)."""

    TASK = LiftingBallEnv

    def _init_task_arrays(self) -> None:
        p = self.worlds[0]
        assert isinstance(p, LiftingBallEnv)
        n = self.num_envs
        self._mount_target_m = np.zeros(n)
        self._hold_steps = np.zeros(n, dtype=np.int64)
        self._height_m = np.zeros(n)
        self._hold_needed = p._hold_steps_needed
        self._lift_step_m = p._lift_step_m
        self._plate_half_size_m = p._plate_half_size_m
        self._plate_top_m = np.full(n, p._plate_top_m)
        self._target_force = np.full(n, p.target_force_n)
        self._obj_body, self._obj_geom = p._obj_body, p._obj_geom
        g = self._obj_geom
        if int(p.model.geom_sameframe[g]) == int(mujoco.mjtSameFrame.mjSAMEFRAME_BODY):
            # the geom's frame is its body's: MuJoCo copies the body's xpos and xmat into the geom's, so the
            # (shorter) body fields give the same numbers
            (self._pos_field, self._mat_field), self._frame_index = ("xpos", "xmat"), self._obj_body
        else:
            (self._pos_field, self._mat_field), self._frame_index = ("geom_xpos", "geom_xmat"), g
        self._record_items.append(self._pos_field)  # the object's position (height, footprint)
        self._obj_type = np.full(n, p._obj_shape[0])
        self._obj_size = np.tile(np.asarray(p._obj_shape[1]), (n, 1))

    def _reset_world_arrays(self, i: int, w: SoftGripEnv) -> None:
        super()._reset_world_arrays(i, w)
        assert isinstance(w, LiftingBallEnv)
        self._mount_target_m[i] = w._mount_target_m
        self._hold_steps[i] = w._hold_steps
        self._height_m[i] = w._height_m
        self._plate_top_m[i] = w._plate_top_m
        self._target_force[i] = w.target_force_n
        self._obj_type[i] = w._obj_shape[0]
        self._obj_size[i] = w._obj_shape[1]

    def _apply_lift(self, a_lift: np.ndarray, rows: np.ndarray | None) -> None:
        lo, hi = self._lift_range_m
        target = np.minimum(np.maximum(self._mount_target_m + a_lift * self._lift_step_m, lo), hi)
        _keep(self._mount_target_m, target, rows)
        self._ctrl[:, self._lift_id] = self._mount_target_m

    def _after_physics(self) -> None:
        obs = self._obs_new
        obs[:, self._obs_parts["mount_target_m"].start] = self._mount_target_m
        self._height_new = self._object_height_m()
        self._hold_new = np.where(self._height_new >= lifting_ball.SUCCESS_HEIGHT_M, self._hold_steps + 1, 0)

    def _commit_task(self, ok: np.ndarray | None) -> None:
        _keep(self._height_m, self._height_new, ok)
        _keep(self._hold_steps, self._hold_new, ok)

    def _object_height_m(self) -> np.ndarray:
        """Height of each world's object's lowest point above its base plate (m)."""
        z = self._cur[self._pos_field][:, self._frame_index, 2]
        return z - self._below_centre_m() - self._plate_top_m

    def _below_centre_m(self) -> np.ndarray:
        return self._obj_size[:, 0]  # a sphere: its radius

    def _target_force_n(self) -> np.ndarray:
        return self._target_force

    def _task_info(self, info: dict[str, np.ndarray]) -> None:
        info["mount_target_m"] = self._mount_target_m.copy()
        info["mount_height_m"] = self._obs_new[:, self._obs_parts["mount_height_m"].start].copy()
        info["object_height_m"] = self._height_new.copy()
        info["hold_time_s"] = self._hold_new * self.ctrl_dt_s
        info["is_success"] = self._success()

    def _success(self) -> np.ndarray:
        """Which worlds meet the success rule this step (the single task's ``is_success``)."""
        return self._hold_new >= self._hold_needed

    def _vreward_lift(self) -> np.ndarray:
        return np.minimum(np.maximum(self._height_new / lifting_ball.SUCCESS_HEIGHT_M, 0.0), 1.0)

    def _vreward_held(self) -> np.ndarray:
        return np.where(self._success(), 1.0, 0.0)

    VECTOR_REWARD_TERMS: ClassVar[Mapping[str, Callable[[Any], np.ndarray]]] = {
        **SoftGripVectorEnv.VECTOR_REWARD_TERMS,
        "lift": _vreward_lift,
        "held": _vreward_held,
    }

    def _terminated(self) -> np.ndarray:
        xy = self._cur[self._pos_field][:, self._frame_index, :2]
        outside = np.maximum(np.abs(xy[:, 0]), np.abs(xy[:, 1])) > self._plate_half_size_m
        return (self._height_new < -lifting_ball.LOST_DROP_M) | outside


class GraspVectorEnv(LiftingBallVectorEnv):
    """``SoftGrip/Grasp-v0`` as a batched vector env (see :class:`GraspEnv` for the task and this module's
    docstring for what is batched: each world runs on its own model, edited by its resets)."""

    TASK = GraspEnv
    PER_WORLD_MODELS = True

    def _init_task_arrays(self) -> None:
        super()._init_task_arrays()
        self._record_items.append(self._mat_field)  # the object's orientation: boxes and cylinders tilt
        self._episode_info: dict[str, Any] = {}  # the per-episode keys, stacked as Gymnasium stacks them

    def _reset_world_arrays(self, i: int, w: SoftGripEnv) -> None:
        super()._reset_world_arrays(i, w)
        self._add_info(self._episode_info, self._episode_values(w), i)

    def _episode_values(self, w: SoftGripEnv) -> dict[str, Any]:
        """The info keys that world ``w``'s task fixes for the episode at its reset (extend with super)."""
        assert isinstance(w, GraspEnv)
        return {
            **w._object_info,
            "free_closure_overlap_m": w._overlap_m.copy(),
            "blocked_closure_force_n": w._blocked_force_n.copy(),
        }

    def _below_centre_m(self) -> np.ndarray:
        """How far each world's object's lowest point lies below its centre (m)
        (:func:`softgrip_env.envs.objects.lowest_point_below_centre_m`, per shape)."""
        size, kind = self._obj_size, self._obj_type
        xmat = self._cur[self._mat_field][:, self._frame_index]
        zx, zy, zz = xmat[:, 6], xmat[:, 7], xmat[:, 8]
        cylinder = size[:, 0] * np.sqrt(np.maximum(0.0, 1.0 - zz * zz)) + size[:, 1] * np.abs(zz)
        box = size[:, 0] * np.abs(zx) + size[:, 1] * np.abs(zy) + size[:, 2] * np.abs(zz)
        out = np.where(kind == _CYLINDER, cylinder, box)
        return np.where(kind == _SPHERE, size[:, 0], out)

    def _task_info(self, info: dict[str, np.ndarray]) -> None:
        super()._task_info(info)
        for key, value in self._episode_info.items():
            if not key.startswith("_"):
                info[key] = value.copy()


VECTOR_ENVS: dict[type[SoftGripEnv], type[SoftGripVectorEnv]] = {
    StaticBallEnv: StaticBallVectorEnv,
    LiftingBallEnv: LiftingBallVectorEnv,
    GraspEnv: GraspVectorEnv,
}
"""The batched vector env of each task class."""

__all__ = [
    "MAX_NUM_ENVS",
    "MAX_THREADS",
    "VECTOR_ENVS",
    "GraspVectorEnv",
    "LiftingBallVectorEnv",
    "SoftGripVectorEnv",
    "StaticBallVectorEnv",
]
