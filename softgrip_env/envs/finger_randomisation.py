"""Randomised fingers for the Grasp task: per-reset factors on a compiled model's finger parameters.

Each reset may draw, per finger, a factor on the bending stiffness and on the pressure-to-moment gain,
and one factor (shared) on the pressure time constant. They are written from the compiled model's
nominal values through the finger model's own setters
(:class:`~softgrip_env.mjcf.finger_models.base.FingerModel`), so nothing is recompiled.
"""

from __future__ import annotations

from collections.abc import Iterator

import mujoco
import numpy as np

from softgrip_env.mjcf.finger_models import registry

STIFFNESS_SCALE_RANGE = (0.8, 1.2)
"""Per-finger factor on the bending stiffness when ``randomize_stiffness`` (dimensionless)."""
MOMENT_GAIN_SCALE_RANGE = (0.85, 1.15)
"""Per-finger factor on the pressure-to-moment gain when ``randomize_actuation`` (dimensionless)."""
TIME_CONSTANT_SCALE_RANGE = (0.7, 1.4)
"""Factor (shared by the fingers) on the pressure time constant when ``randomize_actuation`` (dimensionless)."""


class FingerRandomisation:
    """The finger factors of one compiled model (module docstring).

    Args:
        model: the compiled model; its current finger fields are the nominal ones.
        finger_model: the registered finger model it was built with.
        pressure_actuator_ids: the fingers' pressure actuators, finger 0 first.
        stiffness: randomise the bending stiffness.
        actuation: randomise the moment gain and the pressure time constant.

    Raises:
        ValueError: ``stiffness`` for a finger model whose stiffness is compiled data.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        finger_model: str,
        pressure_actuator_ids: np.ndarray,
        *,
        stiffness: bool,
        actuation: bool,
    ) -> None:
        self._finger = registry.get(finger_model)
        if stiffness and not self._finger.stiffness_in_compiled_model:
            valid = tuple(n for n in registry.names() if registry.get(n).stiffness_in_compiled_model)
            raise ValueError(
                f"randomize_stiffness=True is invalid for finger_model={finger_model!r}: its bending stiffness is "
                f"compiled data (a new stiffness needs a rebuild); finger models that allow it: {valid}"
            )
        self.model = model
        self.stiffness = stiffness
        self.actuation = actuation
        self._ids = np.asarray(pressure_actuator_ids)
        self.n_fingers = len(self._ids)
        self._nominal = {
            "dof_damping": model.dof_damping.copy(),
            "jnt_stiffness": model.jnt_stiffness.copy(),
            "actuator_gainprm": model.actuator_gainprm.copy(),
            "actuator_dynprm": model.actuator_dynprm.copy(),
        }
        self.factors: tuple[np.ndarray | None, np.ndarray | None, float] = (None, None, 1.0)
        """The factors last written (stiffness, gain, time constant), as :meth:`set_factors` takes them."""

    @property
    def enabled(self) -> bool:
        """Whether any factor is drawn."""
        return self.stiffness or self.actuation

    def set_factors(
        self, stiffness: np.ndarray | None, gain: np.ndarray | None, time_constant_factor: float = 1.0
    ) -> None:
        """Write the nominal finger fields times the given factors (dimensionless): per finger on the
        bending stiffness (the damping by its square root) and on the moment gain, shared on the
        pressure time constant; None leaves a field nominal."""
        m, nom, ids, finger = self.model, self._nominal, self._ids, self._finger
        self.factors = (
            None if stiffness is None else np.array(stiffness, dtype=float),
            None if gain is None else np.array(gain, dtype=float),
            float(time_constant_factor),
        )
        m.jnt_stiffness[:] = nom["jnt_stiffness"]
        m.dof_damping[:] = nom["dof_damping"]
        m.actuator_gainprm[:] = nom["actuator_gainprm"]
        m.actuator_dynprm[:] = nom["actuator_dynprm"]
        if stiffness is not None:
            for i in range(self.n_fingers):
                finger.scale_bending_stiffness(m, i, float(stiffness[i]))
        if gain is not None:
            g = np.asarray(gain)
            finger.set_moment_gains(m, ids, nom["actuator_gainprm"][ids, 0] * g, nom["actuator_gainprm"][ids, 1] * g)
        finger.set_pressure_time_constant(m, ids, nom["actuator_dynprm"][ids, 0] * time_constant_factor)

    def draw(self, rng: np.random.Generator) -> bool:
        """Draw and write new factors (if enabled), from ``rng`` only; True when the model changed."""
        if not self.enabled:
            return False
        n = self.n_fingers
        stiffness = rng.uniform(*STIFFNESS_SCALE_RANGE, size=n) if self.stiffness else None
        if self.actuation:
            gain = rng.uniform(*MOMENT_GAIN_SCALE_RANGE, size=n)
            time_constant_factor = float(rng.uniform(*TIME_CONSTANT_SCALE_RANGE))
        else:
            gain, time_constant_factor = None, 1.0
        self.set_factors(stiffness, gain, time_constant_factor)
        return True

    def grid(self, points: int) -> Iterator[None]:
        """Set the model to each point of a ``points`` x ``points`` grid over the randomised stiffness and
        gain factors (all fingers alike; the time constant nominal), yielding after each; the model is
        left nominal afterwards."""
        n = self.n_fingers
        stiffness = np.linspace(*STIFFNESS_SCALE_RANGE, points) if self.stiffness else [None]
        gain = np.linspace(*MOMENT_GAIN_SCALE_RANGE, points) if self.actuation else [None]
        try:
            for k in stiffness:
                for g in gain:
                    self.set_factors(None if k is None else np.full(n, k), None if g is None else np.full(n, g))
                    yield
        finally:
            self.set_factors(None, None)
