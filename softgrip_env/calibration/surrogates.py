"""Surrogates for what the fast finger models cannot compute: stresses, fitted on FEM sweeps.

The hinge chain and the rod know the chamber pressure, their bend and their contact forces, but
not the stress field in the silicone or on the ball. Each quantity ``y`` of the FEM sweep
(finger von Mises average and maximum, ball contact stress average and maximum, in Pa) is fitted
as a low-order polynomial in features the fast model has:

``y = c0 p + c1 p^2 + c2 F + c3 F p``   (p: chamber pressure, F: magnitude of the net
finger-object contact force, normal and friction together, as the FEM's ``contact_force_n``)

with no constant term (zero load, zero stress). Ball stresses are zero without contact, so they
use only the ``F`` terms. The coefficients and their fit error (RMS and max relative to the
quantity's largest value in the sweeps) are stored in the fitted JSON's ``"surrogates"`` object.
This module imports no FEM code; the envs use it.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from softgrip_env import paths
from softgrip_env.calibration.params import DEFAULT_FITTED_FILES
from softgrip_env.checks import check_real

QUANTITIES = ("finger_vm_avg_pa", "finger_vm_max_pa", "ball_stress_avg_pa", "ball_stress_max_pa")
"""Surrogate outputs (Pa)."""

FEATURES: dict[str, tuple[str, ...]] = {
    "finger_vm_avg_pa": ("p", "p2", "f", "fp"),
    "finger_vm_max_pa": ("p", "p2", "f", "fp"),
    "ball_stress_avg_pa": ("f", "fp"),
    "ball_stress_max_pa": ("f", "fp"),
}
"""Feature names per quantity: p (Pa), p2 (Pa^2), f (N), fp (N Pa)."""


def _features(names: tuple[str, ...], pressure_pa: np.ndarray, force_n: np.ndarray) -> np.ndarray:
    cols = {"p": pressure_pa, "p2": pressure_pa**2, "f": force_n, "fp": force_n * pressure_pa}
    return np.stack([cols[n] for n in names], axis=-1)


class SurrogateFileWarning(UserWarning):
    """A surrogates object leaves out something that has a documented default."""


@dataclass(frozen=True)
class StressSurrogates:
    """Fitted coefficients per quantity, with their fit error (see module docstring)."""

    coefficients: dict[str, tuple[float, ...]]
    fit_error: dict[str, dict[str, float]] = field(default_factory=dict)

    def evaluate(self, pressure_pa, contact_force_n) -> dict[str, np.ndarray]:
        """Surrogate stresses (Pa) for chamber pressures (Pa) and net finger-object contact forces (N).

        Arrays broadcast against each other; results are clipped at zero.
        """
        p = np.asarray(pressure_pa, dtype=float)
        f = np.asarray(contact_force_n, dtype=float)
        p, f = np.broadcast_arrays(p, f)
        out = {}
        for q, coef in self.coefficients.items():
            out[q] = np.maximum(_features(FEATURES[q], p, f) @ np.asarray(coef), 0.0)
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "form": "y = sum_k c_k * feature_k; features per quantity in 'features'",
            "features": {q: list(FEATURES[q]) for q in self.coefficients},
            "coefficients": {q: list(c) for q, c in self.coefficients.items()},
            "fit_error": self.fit_error,
        }

    @classmethod
    def from_dict(cls, data: Any) -> StressSurrogates:
        """Read the ``"surrogates"`` object of a fitted file (the schema of :meth:`to_dict`).

        ``"coefficients"`` must hold every quantity of :data:`QUANTITIES`, each with one finite
        coefficient per feature of :data:`FEATURES`; ``"features"``, where given, must list those
        features in that order. ``"fit_error"`` is optional: without it the fit error is unknown
        (an empty mapping), and a :class:`SurrogateFileWarning` says so.

        Raises:
            ValueError: a missing or unknown quantity, a wrong number of coefficients, a
                coefficient that is not a finite real number, or features in another order.
        """
        if not isinstance(data, dict) or not isinstance(data.get("coefficients"), dict):
            raise ValueError(f"surrogates={data!r:.80} is invalid: expected an object with a 'coefficients' object")
        raw = data["coefficients"]
        unknown = [q for q in raw if q not in FEATURES]
        if unknown:
            raise ValueError(f"surrogate quantity {unknown[0]!r} is unknown: valid quantities are {list(FEATURES)}")
        missing = [q for q in QUANTITIES if q not in raw]
        if missing:
            raise ValueError(f"surrogates lack the quantities {missing}: required are {list(QUANTITIES)}")
        features = data.get("features", FEATURES)
        coefficients = {}
        for q in QUANTITIES:
            coef = raw[q]
            if not isinstance(coef, list | tuple) or len(coef) != len(FEATURES[q]):
                n = len(coef) if isinstance(coef, list | tuple) else "no list of"
                raise ValueError(
                    f"surrogate {q!r} has {n} coefficients: expected {len(FEATURES[q])}, one per feature {FEATURES[q]}"
                )
            if not isinstance(features, dict) or tuple(features.get(q, ())) != FEATURES[q]:
                raise ValueError(f"surrogate {q!r}: features must be {list(FEATURES[q])}, in that order")
            coefficients[q] = tuple(check_real(f"surrogate {q!r} coefficient {k}", c) for k, c in enumerate(coef))
        if "fit_error" not in data:
            warnings.warn(
                "the surrogates have no 'fit_error' object: their error against the FEM is unknown",
                SurrogateFileWarning,
                stacklevel=2,
            )
        return cls(coefficients=coefficients, fit_error=dict(data.get("fit_error", {})))


def fit_stress_surrogates(
    pressure_pa: np.ndarray, contact_force_n: np.ndarray, targets_pa: dict[str, np.ndarray]
) -> StressSurrogates:
    """Least-squares fit of every quantity in ``targets_pa`` (Pa) to the FEM rows' pressure and force.

    Args:
        pressure_pa: chamber pressure of each FEM row (Pa).
        contact_force_n: FEM finger-ball contact force magnitude of each row (N).
        targets_pa: quantity name -> FEM values (Pa), one per row.

    Returns:
        The fitted surrogates with RMS and max errors relative to each quantity's peak.
    """
    p = np.asarray(pressure_pa, dtype=float)
    f = np.asarray(contact_force_n, dtype=float)
    coefficients, errors = {}, {}
    for q, y in targets_pa.items():
        y = np.asarray(y, dtype=float)
        X = _features(FEATURES[q], p, f)
        coef, *_ = np.linalg.lstsq(X, y, rcond=None)
        resid = X @ coef - y
        scale = float(np.abs(y).max()) or 1.0
        coefficients[q] = tuple(float(c) for c in coef)
        errors[q] = {
            "rms_rel": float(np.sqrt(np.mean(resid**2)) / scale),
            "max_rel": float(np.abs(resid).max() / scale),
            "peak_pa": scale,
        }
    return StressSurrogates(coefficients=coefficients, fit_error=errors)


def default_surrogates(finger_model: str) -> StressSurrogates | None:
    """The stress surrogates stored in ``finger_model``'s default fitted file, or None without one."""

    name = DEFAULT_FITTED_FILES.get(finger_model)
    if name is None:
        return None
    data = json.loads((paths.fitted_dir() / name).read_text())
    return StressSurrogates.from_dict(data["surrogates"]) if "surrogates" in data else None


def surrogates_for(actuation_file, finger_model: str) -> StressSurrogates | None:
    """The stress surrogates that go with a run: those in ``actuation_file`` (a fitted JSON path) if
    it has a ``"surrogates"`` object, else the finger model's default ones (they map pressure and
    contact force to FEM stresses, so they do not depend on the fast model's parameters); None when
    there are none."""

    if actuation_file is not None:
        path = Path(actuation_file)
        try:
            data = json.loads(path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"actuation file {path}: cannot be read as JSON ({exc})") from exc
        if isinstance(data, dict) and "surrogates" in data:
            try:
                return StressSurrogates.from_dict(data["surrogates"])
            except ValueError as exc:
                raise ValueError(f"actuation file {path}: {exc}") from exc
    return default_surrogates(finger_model)
