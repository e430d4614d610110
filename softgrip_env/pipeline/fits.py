"""Stage ``fits``: the default fitted actuation file of each finger model.

A fitted file is current when the sweeps it names still have the SHA-256 it recorded, they are
current themselves (stage ``sweeps``), so is the FEM self-weight record for a model that fits its
droop (:attr:`~softgrip_env.mjcf.finger_models.base.FingerModel.fits_self_weight`), its fit
settings (fitted fields, hold time, force and droop weights, iteration limit) are today's, and
its fingers' friction is the one the FEM used for those sweeps (the package's one finger-ball
friction, which a fit takes from the sweeps). A fitted file never
changes once written (task versions are defined by theirs,
:data:`softgrip_env.envs.base.TASK_FITTED_FILES`): when the inputs moved, the new fit goes to the
next version (``chain_v4.json`` after ``chain_v3.json``), and making it the default stays a
reviewed code change, reported as ``needs code change``: the model's ``default_fitted_file``
(which the experiments and the calibration use; the tasks move to it with their next version).

:func:`refit` fits a target again into another folder; :func:`compare_fitted` tells whether
the result is the shipped file. The fit is deterministic (the same MuJoCo build gives the same
bits), so everything but the wall time and the provenance must match exactly.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from softgrip_env.calibration.data import file_sha256, read_self_weight, read_sweep, sidecar_friction_coefficient
from softgrip_env.calibration.fit import FitConfig, fit_actuation
from softgrip_env.fem.shipped import SweepSpec
from softgrip_env.io_utils import atomic_write_json
from softgrip_env.mjcf.actuation import ActuationParams
from softgrip_env.mjcf.finger_models import registry
from softgrip_env.pipeline.runner import BLOCKED, CURRENT, MISSING, NEEDS_CHANGE, STALE, Item, Tree
from softgrip_env.pipeline.sweeps import SweepsStage, sweep_path
from softgrip_env.provenance import RECORD_KEYS
from softgrip_env.sweep_format import SELF_WEIGHT_FILE

VOLATILE_KEYS = RECORD_KEYS
"""Top-level provenance keys of a fitted file that say where and when it was made, not what it holds."""

VOLATILE_FIT_KEYS = ("fit_time_s",)
"""Keys of ``fit`` that are measurements of the run (wall time), not results."""


@dataclass(frozen=True)
class FitTarget:
    """One shipped fit.

    Attributes:
        finger_model: a registered finger model.
        file_name: the fitted file in ``calibration/fitted/``.
        sweeps: the sweeps it is fitted to, in the order the fit reads them.
        self_weight: whether it also matches the FEM self-weight record (:data:`SELF_WEIGHT_FILE`).
    """

    finger_model: str
    file_name: str
    sweeps: tuple[SweepSpec, ...]
    self_weight: bool = False

    def sweep_paths(self, tree: Tree) -> list[Path]:
        return [sweep_path(tree, s) for s in self.sweeps]

    def self_weight_path(self, tree: Tree) -> Path | None:
        return tree.sweeps / SELF_WEIGHT_FILE if self.self_weight else None


PAPER_FIT_SWEEPS = (
    SweepSpec("paper", None),
    SweepSpec("paper", 30.0),
    SweepSpec("paper", 35.0),
    SweepSpec("paper", 40.0),
)
"""The paper's load case, free and static ball at RS 30/35/40 mm: what the default fits use."""


def fit_targets() -> tuple[FitTarget, ...]:
    """The default fitted file of every finger model that has one."""
    out = []
    for name in registry.names():
        model = registry.get(name)
        if model.default_fitted_file is not None:
            out.append(FitTarget(name, model.default_fitted_file, PAPER_FIT_SWEEPS, model.fits_self_weight))
    return tuple(out)


def _settings(target: FitTarget) -> dict[str, Any]:
    cfg = FitConfig(finger_model=target.finger_model)
    out = {
        "fields": list(cfg.fit_fields),
        "hold_s": cfg.hold_s,
        "force_weight": cfg.force_weight,
        "max_iter": cfg.max_iter,
    }
    if target.self_weight:
        out.update(droop_weight=cfg.droop_weight, droop_hold_s=cfg.droop_hold_s)
    return out


def _why_stale(tree: Tree, target: FitTarget, doc: dict[str, Any]) -> str:
    """Empty when the file matches its inputs, else the first difference found."""
    if doc.get("finger_model") != target.finger_model:
        return f"fitted for finger model {doc.get('finger_model')!r}"
    fit = doc.get("fit", {})
    for key, wanted in _settings(target).items():
        if fit.get(key) != wanted:
            return f"fit setting {key}={fit.get(key)!r}, today {wanted!r}"
    recorded = [(e.get("file"), e.get("sha256")) for e in doc.get("sweeps", [])]
    paths = target.sweep_paths(tree)
    if [r[0] for r in recorded] != [p.name for p in paths]:
        return f"fitted to {[r[0] for r in recorded]}, target names {[p.name for p in paths]}"
    for (_name, sha), path in zip(recorded, paths, strict=True):
        if sha != file_sha256(path):
            return f"{tree.rel(path)} changed since the fit (SHA-256)"
    sw_path = target.self_weight_path(tree)
    recorded_sw = doc.get("self_weight")
    if sw_path is not None:
        if not recorded_sw or recorded_sw.get("file") != sw_path.name:
            return f"not fitted to the self-weight record {tree.rel(sw_path)}"
        if not sw_path.exists():
            return f"its self-weight record {tree.rel(sw_path)} is missing"
        if recorded_sw.get("sha256") != file_sha256(sw_path):
            return f"{tree.rel(sw_path)} changed since the fit (SHA-256)"
    elif recorded_sw:
        return f"fitted to the self-weight record {recorded_sw.get('file')!r}, which its model does not fit"
    frictions = {
        mu
        for p, s in zip(paths, target.sweeps, strict=True)
        if s.spacing_mm is not None and (mu := sidecar_friction_coefficient(p)) is not None
    }
    fitted = doc.get("params", {}).get("friction")
    if frictions and fitted not in frictions:
        return f"its fingers' friction {fitted!r} is not the FEM sweeps' {sorted(frictions)}"
    return ""


def next_version_name(fitted_dir: Path, file_name: str) -> str:
    """``chain_v4.json`` for ``chain_v3.json`` (the first version not in ``fitted_dir``)."""
    m = re.fullmatch(r"(.+)_v(\d+)\.json", file_name)
    stem, n = (m.group(1), int(m.group(2))) if m else (Path(file_name).stem, 0)
    n += 1
    while (fitted_dir / f"{stem}_v{n}.json").exists():
        n += 1
    return f"{stem}_v{n}.json"


def refit(tree: Tree, target: FitTarget, out_path: Path) -> dict[str, Any]:
    """Fit ``target`` again from the tree's sweeps; writes ``out_path`` (+ PNG) and returns the document."""
    # each stage loads its subsystem only when it runs
    from softgrip_env.calibration.command import fitted_document, plot_fit

    sweeps = [read_sweep(p) for p in target.sweep_paths(tree)]
    sw_path = target.self_weight_path(tree)
    self_weight = None if sw_path is None else read_self_weight(sw_path)
    cfg = FitConfig(finger_model=target.finger_model)
    initial = ActuationParams(finger_model=target.finger_model).replace(source=f"fitted: {out_path.name}")
    result = fit_actuation(sweeps, initial, cfg, progress=tree.progress, self_weight=self_weight)
    doc = fitted_document(sweeps, result, cfg, self_weight)
    plot_fit(sweeps, result, out_path.with_suffix(".png"), target.finger_model)
    atomic_write_json(out_path, doc)
    return doc


def _without_volatile(doc: dict[str, Any]) -> dict[str, Any]:
    out = {k: v for k, v in doc.items() if k not in VOLATILE_KEYS}
    out["fit"] = {k: v for k, v in doc.get("fit", {}).items() if k not in VOLATILE_FIT_KEYS}
    return out


def compare_fitted(new: dict[str, Any], shipped: dict[str, Any]) -> list[str]:
    """The keys (dotted) where two fitted documents differ, provenance and wall time left out.
    Values compare exactly: the fit is deterministic."""
    a, b = _without_volatile(new), _without_volatile(shipped)
    diffs = []

    def walk(x: Any, y: Any, key: str) -> None:
        if isinstance(x, dict) and isinstance(y, dict):
            for k in sorted(set(x) | set(y)):
                walk(x.get(k), y.get(k), f"{key}.{k}" if key else k)
        elif x != y:
            diffs.append(key)

    walk(a, b, "")
    return diffs


class FitsStage:
    name = "fits"

    def check(self, tree: Tree) -> list[Item]:
        sweep_state = {i.name: i for i in SweepsStage().check(tree)}
        items = []
        for target in fit_targets():
            path = tree.fitted / target.file_name
            item = Item(self.name, tree.rel(path), CURRENT, cost="one fit, about half a minute")
            upstream = [sweep_state.get(tree.rel(p)) for p in target.sweep_paths(tree)]
            bad = [u for u in upstream if u is not None and not u.ok]
            if bad:
                item.status, item.reason = BLOCKED, f"its sweep {bad[0].name} is {bad[0].status}"
            elif not path.exists():
                item.status, item.reason = MISSING, "no fitted file"
            else:
                why = _why_stale(tree, target, json.loads(path.read_text()))
                if why:
                    item.status, item.reason = STALE, why
            items.append(item)
        return items

    def make(self, tree: Tree, items: list[Item]) -> list[Item]:
        targets = {tree.rel(tree.fitted / t.file_name): t for t in fit_targets()}
        for i in items:
            if i.status not in (STALE, MISSING):
                continue
            target = targets[i.name]
            name = target.file_name if i.status == MISSING else next_version_name(tree.fitted, target.file_name)
            tree.log(f"fitting {target.finger_model} to {[p.name for p in target.sweep_paths(tree)]} -> {name}")
            refit(tree, target, tree.fitted / name)
            if name == target.file_name:
                i.status, i.reason = CURRENT, "fitted"
            else:
                module = f"softgrip_env/mjcf/finger_models/{target.finger_model}.py"
                i.status = NEEDS_CHANGE
                i.reason = (
                    f"wrote calibration/fitted/{name}: make it default_fitted_file in {module} "
                    "(the tasks keep softgrip_env.envs.base.TASK_FITTED_FILES until their next version)"
                )
        return items
