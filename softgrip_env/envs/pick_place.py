"""PickPlace-v0: a goal-conditioned task: pick up an object drawn near the grip limit and hold it at a
goal point drawn per episode; dict observation and a batched ``compute_reward`` for hindsight relabelling."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces

from softgrip_env.envs.base import OBSERVATION_TERMS, RewardTerm
from softgrip_env.envs.near_limit import NearLimitGraspEnv, check_range
from softgrip_env.envs.task_docs import with_observation_table

DEFAULT_REWARD_WEIGHTS: Mapping[str, float] = {"distance": 1.0, "reached": 1.0}
"""Weights of the PickPlace reward terms (dimensionless). Both are functions of the goals alone, so
``compute_reward`` needs nothing from ``info``: stable-baselines3's ``HerReplayBuffer`` passes empty
info dicts unless it is made with ``copy_info_dict=True``."""

GOAL_LIFT_RANGE_M = (0.010, 0.050)
"""The goal lies this far above the object's starting centre, drawn uniformly (m): within the
mount's 60 mm travel, with 10 mm to spare for the object slipping in the grip."""
GOAL_TOLERANCE_M = 0.005
"""The object's centre counts as at the goal within this distance (m): an eighth of the goal range,
five times the slip of a well-held object during a lift (about 1 mm, see `NearLimitGraspEnv`)."""
DISTANCE_SCALE_M = 0.040
"""The distance cost is the goal distance over this length (m): the span of the goal heights."""
GOAL_BOUND_M = 1.0
"""Bounds of the goal boxes (m): beyond any reachable position, so only a lost object could leave them."""


def goal_distance_m(achieved_goal_m: np.ndarray, desired_goal_m: np.ndarray) -> np.ndarray:
    """Euclidean distance between goals (m): shape ``(...)`` for inputs of shape ``(..., 3)``.

    One expression for one goal pair and for a batch, so both give the same bits.
    """
    diff = np.asarray(achieved_goal_m, dtype=np.float64) - np.asarray(desired_goal_m, dtype=np.float64)
    return np.sqrt(np.sum(diff * diff, axis=-1))


@with_observation_table(
    OBSERVATION_TERMS,
    (
        ("achieved_goal", 3, "object centre, in the gripper frame at the mount's start", "position (m)"),
        ("desired_goal", 3, "goal point, same frame", "position (m)"),
    ),
)
class PickPlaceEnv(NearLimitGraspEnv):
    """Pick up an object drawn near the grip limit and hold its centre at a goal point above where it stood.

    ## Description
    A goal-conditioned task in the style of Gymnasium-Robotics' Fetch tasks: the observation is a
    dict with the flat observation, the achieved goal (where the object's centre is) and the
    desired goal (where it should be), and `compute_reward(achieved_goal, desired_goal, info)`
    recomputes the reward for any goal, one transition or a batch, as hindsight experience replay
    (stable-baselines3's `HerReplayBuffer`) calls it. The gripper's mount slides vertically only,
    so the goal is a point 10-50 mm above the object's starting centre (a "place" in the air); it
    is a 3-D point so goal-conditioned agents take it unchanged. The objects are those of
    `NearLimitGraspEnv` (Grasp-v0's shapes, their weight a drawn 30-80 % of the grip's friction
    capacity at p_max), so a fast lift can shake them loose. An open-loop lift to a fixed height
    meets only the goals near that height: the 60 kPa ramp-then-lift succeeds on 15 of 100
    episodes, a slow lift steered to the goal (`headroom_policies.GoalLift`) on 65
    (`scripts/headroom.py`).

    ## Action Space
    As `Grasp-v0`: `Box(-1, 1, (4,), float32)`.

    | Num | Action | Min | Max | Type (Unit) |
    |-----|--------|-----|-----|-------------|
    | 0-2 | chamber pressure command of finger i | -1 | 1 | pressure, linear over [0, p_max] (Pa) |
    | 3 | mount vertical speed command | -1 | 1 | velocity, linear over [-v, v] (m/s) |

    ## Observation Space
    `Dict(observation: Box(low, high, (26,), float64), achieved_goal: Box(-1, 1, (3,), float64),
    desired_goal: Box(-1, 1, (3,), float64))`, all of one instant (the start of the step's last
    physics substep). `observation` is `Grasp-v0`'s, relative to the gripper frame (bounds per part
    in `base.OBSERVATION_BOUNDS`); the goals are in the gripper frame at the mount's start (fixed in
    the world: `object_pos_m` plus the mount height).

    <observation table>

    ## Rewards
    `reward = reward_distance + reward_reached` (signed, weighted, in `info`); both terms depend on
    the goals only, and `compute_reward` gives the same value, to the last bit, from the goals alone
    (its `info` argument is not read, so empty info dicts do):
    - `distance` (cost, 1.0): the distance between the goals over 40 mm.
    - `reached` (1.0): 1 while the distance is under 5 mm, else 0.
    `reward_weights={"distance": 0}` gives a sparse reward (1 at the goal, else 0).

    ## Starting State
    As `NearLimitGraspEnv` (Grasp-v0's objects at a drawn load fraction), then the goal: the
    object's starting centre raised by a height drawn uniformly in 10-50 mm.

    ## Episode End
    Success (`info["is_success"]`) means the object's centre has stayed within 5 mm of the goal for
    the last 1 s (`info["hold_time_s"]`). The episode does not end on success. Terminated when the
    object is lost (as `Grasp-v0`); truncated after 400 steps (8 s) or when the simulation diverges.

    ## Info
    `Grasp-v0`'s keys (`hold_time_s` is the time within the goal tolerance), `load_fraction`, and
    `goal_distance_m` (m).

    ## Arguments
    Those of `Grasp-v0`, `load_fraction_range` ((0.3, 0.8), dimensionless), and:
    - `goal_lift_range_m` ((0.010, 0.050), m): where the goal's height above the start is drawn.

    ## Version History
    - v0: initial version (issue 14: tasks with headroom).
    """

    PRESENTS_OBS_MODES: ClassVar[bool] = False  # its observation is the goal-conditioned Dict

    DEFAULT_REWARD_WEIGHTS: ClassVar[Mapping[str, float]] = DEFAULT_REWARD_WEIGHTS
    EPISODE_FIELDS: ClassVar[tuple[str, ...]] = (
        *NearLimitGraspEnv.EPISODE_FIELDS,
        *"_goal_m _goal_lift_m _achieved_m _distance_m _last_goal_obs".split(),
    )

    def __init__(self, *, goal_lift_range_m: tuple[float, float] = GOAL_LIFT_RANGE_M, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        hi_m = float(self._lift_range_m[1])
        self.goal_lift_range_m = check_range("goal_lift_range_m", goal_lift_range_m, 0.0, hi_m, "m")
        self.flat_observation_space = self.observation_space
        goal_box = spaces.Box(-GOAL_BOUND_M, GOAL_BOUND_M, shape=(3,), dtype=np.float64)
        self.observation_space = spaces.Dict(  # type: ignore[assignment]
            {"observation": self.flat_observation_space, "achieved_goal": goal_box, "desired_goal": goal_box}
        )
        self._goal_m = np.zeros(3)
        self._achieved_m = np.zeros(3)
        self._distance_m = 0.0
        self._goal_lift_m = 0.0
        self._last_goal_obs: dict[str, np.ndarray] = {}

    def _make_views(self) -> None:
        super()._make_views()
        parts = self.split_observation(self._obs)
        self._o_object_pos = parts["object_pos_m"]

    # ------------------------------------------------------------------ Gymnasium API
    def reset(  # type: ignore[override]  # a dict observation, as goal-conditioned envs return
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        flat, info = super().reset(seed=seed, options=options)
        return self._goal_observation(flat), info

    def step(  # type: ignore[override]
        self, action: np.ndarray
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        flat, reward, terminated, truncated, info = super().step(action)
        if info["sim_unstable"]:
            return {k: v.copy() for k, v in self._last_goal_obs.items()}, reward, terminated, truncated, info
        return self._goal_observation(flat), reward, terminated, truncated, info

    def compute_reward(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Mapping[str, Any] | Sequence[Mapping[str, Any]]
    ) -> float | np.ndarray:
        """The reward for goals other than the episode's, as hindsight relabelling asks for it.

        Args:
            achieved_goal: achieved goal(s), shape (3,) or (batch, 3) (m).
            desired_goal: desired goal(s), the same shape (m).
            info: the step's ``info`` or a batch of them; not read (every term depends on the goals only).

        Returns:
            A float for one transition, an array of shape (batch,) for a batch; the step's reward,
            to the last bit, when given the step's own goals.
        """
        distance_m = goal_distance_m(achieved_goal, desired_goal)
        reward = np.zeros(distance_m.shape)
        for key, weight, sign, _ in self._terms:  # the step's order of the terms: the same sum
            reward = reward + sign * weight * self._goal_term(key.removeprefix("reward_"), distance_m)
        return reward if distance_m.ndim else float(reward)

    @staticmethod
    def _goal_term(term: str, distance_m: np.ndarray | np.floating) -> Any:
        """The unweighted goal term ``term`` for goal distances ``distance_m`` (m)."""
        if term == "distance":
            return distance_m / DISTANCE_SCALE_M
        return (distance_m < GOAL_TOLERANCE_M).astype(np.float64)

    def split_observation(self, observation: Any) -> dict[str, np.ndarray]:
        """The named parts of an observation: the flat one's parts, and the goals of a dict one."""
        if isinstance(observation, Mapping):
            parts = super().split_observation(observation["observation"])
            parts.update(achieved_goal=observation["achieved_goal"], desired_goal=observation["desired_goal"])
            return parts
        return super().split_observation(observation)

    def _goal_observation(self, flat: np.ndarray) -> dict[str, np.ndarray]:
        obs = {"observation": flat, "achieved_goal": self._achieved_m.copy(), "desired_goal": self._goal_m.copy()}
        self._last_goal_obs = {k: v.copy() for k, v in obs.items()}
        return obs

    # ------------------------------------------------------------------ hooks
    def _reset_task(self, options: dict[str, Any]) -> None:
        super()._reset_task(options)
        lift_m = float(self.np_random.uniform(*self.goal_lift_range_m))
        self._goal_lift_m = lift_m

    def _after_physics(self, reset: bool) -> None:
        steps = self._hold_steps
        super()._after_physics(reset)
        # the object centre relative to the mount at its start: fixed in the world, as the goal
        self._achieved_m[:] = self._o_object_pos
        self._achieved_m[2] += self._o_mount.item(0)
        if reset:
            self._goal_m[:] = self._achieved_m
            self._goal_m[2] += self._goal_lift_m
        self._distance_m = float(goal_distance_m(self._achieved_m, self._goal_m))
        within = self._distance_m < GOAL_TOLERANCE_M
        self._hold_steps = 0 if reset or not within else steps + 1

    def _task_info(self, info: dict[str, Any]) -> None:
        super()._task_info(info)
        info["goal_distance_m"] = self._distance_m

    # ------------------------------------------------------------------ reward terms (unweighted)
    def _cost_distance(self) -> float:
        return float(self._goal_term("distance", np.float64(self._distance_m)))

    def _reward_reached(self) -> float:
        return float(self._goal_term("reached", np.float64(self._distance_m)))

    REWARD_TERMS: ClassVar[Mapping[str, RewardTerm]] = {
        "distance": RewardTerm.cost(_cost_distance),
        "reached": RewardTerm.reward(_reward_reached),
    }


__all__ = ["DEFAULT_REWARD_WEIGHTS", "GOAL_TOLERANCE_M", "PickPlaceEnv", "goal_distance_m"]
