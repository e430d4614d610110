"""Objects drawn near the grip limit: the Grasp task's objects made as heavy as a drawn fraction of
what the fingers' friction carries at p_max, the common base of the tasks with headroom.

Grasp-v0's objects are light (50-300 kg/m^3): 98 % of them are graspable and an open-loop
60 kPa ramp-then-lift lifts every one. Here the shape, size, friction and placement are drawn as
in Grasp-v0, the grip's friction capacity at p_max is measured as Grasp-v0 measures it (friction
coefficient x the sum of the fingers' normal forces closed at p_max on the object held still,
:meth:`GraspEnv.blocked_closure_forces_n`), and the density is then set so that the object's
weight is a drawn ``load_fraction`` of that capacity. The capacity does not depend on the density
(the object is held still while it is measured), so the object is measured once and its mass set
afterwards.

Measured with the open-loop 60 kPa ramp-then-lift (:class:`~softgrip_env.envs.scripted.RampThenLift`,
at the full 0.04 m/s mount speed) on ten objects of Grasp-v0's distribution: every object is lifted
at load fractions up to 0.3, nine of ten at 0.45, one of ten at 0.6 and none at 0.8 (the capacity
measured with the object held still overstates what holds it while the mount accelerates). The
default range, 0.3-0.8, thus straddles the open-loop grip limit.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, ClassVar

from softgrip_env.checks import check_real
from softgrip_env.envs.grasp import GRASPABLE_MIN_MEAN_OVERLAP_M, GraspEnv

DEFAULT_LOAD_FRACTION_RANGE = (0.3, 0.8)
"""Range of the object's weight over the grip's friction capacity at p_max (dimensionless)."""
LOAD_FRACTION_LIMITS = (0.01, 2.0)
"""Valid bounds of ``load_fraction_range`` (dimensionless): above 2 no object is ever held."""
MAX_DRAWS = 50
"""Objects drawn at most per reset until one is in the fingers' reach (dimensionless count); 98 % of
Grasp-v0's objects are, so 50 draws all missing has a probability below 1e-80."""


class NearLimitGraspEnv(GraspEnv):
    """Grasp-v0 with objects whose weight is a drawn fraction of the grip's friction capacity at p_max.

    Not registered itself: the base of `PickPlace-v0`, `StressAwareGrasp-v0` and `DisturbedLift-v0`.
    Its reset draws an object from Grasp-v0's distribution (again, up to `MAX_DRAWS` times, until
    the fingers closed at p_max press on it with every finger and pass at least 1 mm into it on
    average), measures the grip's friction capacity C (`info["grip_capacity_n"]`), draws the load
    fraction f uniformly from `load_fraction_range` (`info["load_fraction"]`) and sets the density to
    f C / (g V). `reset(options={"object": ObjectSpec(...)})` places a given object with its own
    density instead (`info["load_fraction"]` is then its weight over C).

    Args:
        load_fraction_range: (lo, hi) of the weight over the friction capacity (dimensionless,
            within [0.01, 2], lo <= hi); None for the task's ``LOAD_FRACTION_RANGE`` ((0.3, 0.8) here).
        **kwargs: those of `GraspEnv`.
    """

    LOAD_FRACTION_RANGE: ClassVar[tuple[float, float]] = DEFAULT_LOAD_FRACTION_RANGE
    """The task's default ``load_fraction_range`` (dimensionless)."""

    def __init__(self, *, load_fraction_range: tuple[float, float] | None = None, **kwargs: Any) -> None:
        if load_fraction_range is None:
            load_fraction_range = self.LOAD_FRACTION_RANGE
        self.load_fraction_range = check_range("load_fraction_range", load_fraction_range, *LOAD_FRACTION_LIMITS, "")
        super().__init__(**kwargs)
        self.load_fraction = 0.0

    def _reset_task(self, options: dict[str, Any]) -> None:
        if options.get("object") is not None:
            super()._reset_task(options)
            self._set_load_info()
            return
        unknown = set(options) - {"object"}
        if unknown:
            raise ValueError(
                f"{type(self).__name__}.reset options {sorted(unknown)} are unknown: the only option is 'object'"
            )
        for _ in range(MAX_DRAWS):
            obj = self.distribution.sample(self.np_random)
            super()._reset_task({"object": obj})
            if self._overlap_m.mean() >= GRASPABLE_MIN_MEAN_OVERLAP_M and self._blocked_force_n.min() > 0.0:
                break
        else:
            raise RuntimeError(f"{MAX_DRAWS} objects drawn in a row are all out of the fingers' reach")
        fraction = float(self.np_random.uniform(*self.load_fraction_range))
        capacity_n = float(self._object_info["grip_capacity_n"])
        heavy = replace(obj, density_kg_m3=fraction * capacity_n / (self.gravity_m_s2 * obj.volume_m3))
        self._apply_object(heavy)
        self._place(self.data, heavy)
        weight_n = heavy.mass_kg * self.gravity_m_s2
        self._graspable = weight_n < capacity_n
        self.target_force_n = self._grip_target(heavy.mass_kg, heavy.friction)
        self._object_info.update(object_mass_kg=heavy.mass_kg, object_weight_n=weight_n, graspable=self._graspable)
        self._set_load_info()

    def _set_load_info(self) -> None:
        capacity_n = float(self._object_info["grip_capacity_n"])
        weight_n = float(self._object_info["object_weight_n"])
        self.load_fraction = weight_n / capacity_n if capacity_n > 0.0 else float("inf")
        self._object_info["load_fraction"] = self.load_fraction

    EPISODE_FIELDS: ClassVar[tuple[str, ...]] = ("load_fraction",)
    """Attributes that hold this episode's draws and running quantities: :meth:`get_state` takes them
    and :meth:`set_state` restores them (subclasses extend the tuple)."""

    def _task_state(self) -> dict[str, Any]:
        state = super()._task_state()
        state["episode"] = {name: getattr(self, name) for name in self.EPISODE_FIELDS}
        return state

    def _set_task_state(self, task: dict[str, Any]) -> None:
        super()._set_task_state(task)
        for name, value in task["episode"].items():
            setattr(self, name, value)


def check_range(name: str, value: Any, lo: float, hi: float, unit: str) -> tuple[float, float]:
    """A ``(first, second)`` pair of reals inside [lo, hi] with ``first <= second``, as floats.

    Args:
        name: the argument, as the user spells it.
        value: what was given.
        lo: lowest valid value (in ``unit``).
        hi: highest valid value (in ``unit``).
        unit: the SI unit of the values, "" for dimensionless ones.

    Raises:
        TypeError: not a pair.
        ValueError: a value that is not finite, outside [lo, hi], or a first value above the second.
    """
    if not isinstance(value, tuple | list) or len(value) != 2:
        raise TypeError(f"{name}={value!r} must be a (lo, hi) pair ({unit or 'dimensionless'})")
    first = check_real(f"{name}[0]", value[0], lo, hi, unit=unit)
    return first, check_real(f"{name}[1]", value[1], first, hi, unit=unit, reason=f"{name}[0] <= {name}[1]")


__all__ = ["DEFAULT_LOAD_FRACTION_RANGE", "NearLimitGraspEnv", "check_range"]
