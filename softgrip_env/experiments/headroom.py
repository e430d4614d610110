"""Headroom of the tasks with headroom: success rates of the open-loop 60 kPa ramp-then-lift and of a
better scripted policy, over seeded episodes (issue 14, item 6)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
from scipy import stats

import softgrip_env  # noqa: F401  (registers the tasks)
from softgrip_env.envs.disturbed_lift import DISTURBANCE_DURATION_S
from softgrip_env.envs.headroom_policies import (
    GoalLift,
    PacedRampThenLift,
    StressLimitedLift,
    WaitOutImpulses,
    lifting_task,
)
from softgrip_env.envs.scripted import RampThenLift, run_episode

OPEN_LOOP_PRESSURE_PA = 60e3
"""The open-loop baseline's pressure (Pa): p_max, the strongest grip."""
SLOW_LIFT_SPEED_M_S = 0.01
"""Mount speed of the better policies' lifts (m/s): a quarter of the tasks' full speed."""
Policy = RampThenLift
"""A scripted policy: every one here is a :class:`RampThenLift` (what ``run_episode`` runs)."""

BETTER_POLICIES: dict[str, Callable[[gym.Env], Policy]] = {
    "SoftGrip/PickPlace-v0": lambda env: GoalLift(env, OPEN_LOOP_PRESSURE_PA, lift_speed_m_s=SLOW_LIFT_SPEED_M_S),
    "SoftGrip/StressAwareGrasp-v0": lambda env: StressLimitedLift(env, lift_speed_m_s=SLOW_LIFT_SPEED_M_S),
    "SoftGrip/DisturbedLift-v0": lambda env: WaitOutImpulses(
        env, OPEN_LOOP_PRESSURE_PA, duration_s=DISTURBANCE_DURATION_S
    ),
}
"""Per task with headroom, the better scripted policy: a slow lift to the goal (PickPlace), a grip
held just under the stress limits (StressAwareGrasp), a lift once the impulses are over (DisturbedLift)."""

HEADROOM_IDS: tuple[str, ...] = tuple(BETTER_POLICIES)
"""The tasks with headroom."""


def open_loop(env: gym.Env) -> Policy:
    """The baseline: :class:`RampThenLift` at 60 kPa, at the task's full mount speed, 30 mm travel (as
    :class:`PacedRampThenLift` at that speed, which gives the same actions and reads dict observations)."""
    return PacedRampThenLift(env, OPEN_LOOP_PRESSURE_PA, lift_speed_m_s=float(lifting_task(env).lift_speed_m_s))


@dataclass(frozen=True)
class SuccessRate:
    """Successes of one policy on one task over seeded episodes.

    Attributes:
        successes: episodes with ``info["is_success"]`` at some step (count).
        episodes: episodes run (count), seeds ``0 .. episodes - 1``.
    """

    successes: int
    episodes: int

    @property
    def rate(self) -> float:
        """Fraction of successful episodes (dimensionless)."""
        return self.successes / self.episodes

    def p_value_if_half(self) -> float:
        """Probability of at most this many successes if the true rate were 0.5 (dimensionless)."""
        return float(stats.binom.cdf(self.successes, self.episodes, 0.5))

    def wilson_interval(self, confidence: float = 0.95) -> tuple[float, float]:
        """Wilson score interval of the rate (dimensionless)."""
        z = float(stats.norm.ppf(0.5 + confidence / 2.0))
        n, p = self.episodes, self.rate
        centre = (p + z * z / (2 * n)) / (1 + z * z / n)
        half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
        return max(0.0, centre - half), min(1.0, centre + half)


def success_rate(env_id: str, make_policy: Callable[[gym.Env], Policy], episodes: int) -> SuccessRate:
    """Run ``episodes`` seeded episodes (seeds 0, 1, ...) of ``make_policy(env)`` on ``env_id``.

    Args:
        env_id: a registered task.
        make_policy: builds the policy for the env.
        episodes: number of episodes (count, >= 1).

    Returns:
        The successes (an episode succeeds when ``info["is_success"]`` holds at some step; it stops there).
    """
    if not (isinstance(episodes, int) and episodes >= 1):
        raise ValueError(f"episodes={episodes!r} is invalid: valid range is integers >= 1")
    env = gym.make(env_id)
    policy = make_policy(env)
    wins = sum(bool(run_episode(env, policy, seed=seed, stop_on_success=True)["success"]) for seed in range(episodes))
    env.close()
    return SuccessRate(successes=wins, episodes=episodes)


def measure_headroom(env_ids: tuple[str, ...] = HEADROOM_IDS, episodes: int = 100) -> dict[str, Any]:
    """Success rates of the open-loop baseline and of the better policy on each task.

    Returns:
        ``{env_id: {"open_loop": {...}, "better": {...}}}``, each with ``successes``, ``episodes``,
        ``rate``, ``wilson_95`` and (open loop) ``p_value_if_half``.
    """
    out: dict[str, Any] = {}
    for env_id in env_ids:
        if env_id not in BETTER_POLICIES:
            raise ValueError(f"env_id={env_id!r} is not a task with headroom: valid ids are {list(HEADROOM_IDS)}")
        row = {}
        for name, make in (("open_loop", open_loop), ("better", BETTER_POLICIES[env_id])):
            result = success_rate(env_id, make, episodes)
            row[name] = {
                "successes": result.successes,
                "episodes": result.episodes,
                "rate": result.rate,
                "wilson_95": list(result.wilson_interval()),
                "p_value_if_half": result.p_value_if_half(),
            }
        out[env_id] = row
    return out


__all__ = ["BETTER_POLICIES", "HEADROOM_IDS", "SuccessRate", "measure_headroom", "open_loop", "success_rate"]
