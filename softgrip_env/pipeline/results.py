"""Stages ``fem-summary`` and ``results``: the pages of numbers read from the shipped data.

* ``calibration/fem_sweeps/summary.md``: both load cases' sweeps side by side
  (:mod:`softgrip_env.pipeline.fem_summary`);
* ``docs/results.md``: the results the README quotes that come from shipped files (the FEM
  against the paper, the physical load case, the fitted fingers against the FEM). Figures
  measured by benchmark scripts (speeds) are not derived data and stay in the README.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from softgrip_env.calibration.data import read_sweep
from softgrip_env.fem.shipped import SweepSpec
from softgrip_env.io_utils import atomic_write_text
from softgrip_env.pipeline.fem_summary import summary_markdown
from softgrip_env.pipeline.fits import fit_targets
from softgrip_env.pipeline.runner import CURRENT, MISSING, STALE, Item, Tree
from softgrip_env.pipeline.sweeps import sweep_path

PAPER_MAX_DEFORMATION_RS40_60KPA_MM = 21.418
"""Jo & Ngu (2024): maximum total deformation at 60 kPa, RS 40 mm, fingers on the ball (mm)."""


class _PageStage:
    name = ""
    relpath = ""

    def text(self, tree: Tree) -> str:
        raise NotImplementedError

    def check(self, tree: Tree) -> list[Item]:
        path = tree.root / self.relpath
        item = Item(self.name, self.relpath, CURRENT, cost="seconds")
        if not path.exists():
            item.status, item.reason = MISSING, "not written yet"
        elif path.read_text() != self.text(tree):
            item.status, item.reason = STALE, "the data say otherwise now"
        return [item]

    def make(self, tree: Tree, items: list[Item]) -> list[Item]:
        atomic_write_text(tree.root / self.relpath, self.text(tree))
        return self.check(tree)


class FemSummaryStage(_PageStage):
    name = "fem-summary"
    relpath = "calibration/fem_sweeps/summary.md"

    def text(self, tree: Tree) -> str:
        return summary_markdown(tree.sweeps)


def _cols(tree: Tree, spec: SweepSpec) -> dict[str, np.ndarray] | None:
    path = sweep_path(tree, spec)
    if not path.exists():
        return None

    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    return {
        k: np.array([float(r[k]) if r[k] not in ("", None) else np.nan for r in rows]) for k in rows[0] if k != "case"
    }


def _at(cols: dict[str, np.ndarray], key: str, p_kpa: float) -> float:
    i = int(np.argmin(np.abs(cols["pressure_kpa"] - p_kpa)))
    return float(cols[key][i])


def _onset(cols: dict[str, np.ndarray] | None) -> str:
    if cols is None:
        return "not shipped"
    on = cols["in_contact"] > 0
    return f"{cols['pressure_kpa'][np.argmax(on)]:g}" if on.any() else "none to 60"


def _r2_to_15kpa(cols: dict[str, np.ndarray]) -> float:
    m = cols["pressure_kpa"] <= 15
    p, u = cols["pressure_kpa"][m], cols["avg_total_deformation_mm"][m]
    slope, intercept = np.polyfit(p, u, 1)
    return float(1 - np.sum((u - (slope * p + intercept)) ** 2) / np.sum((u - u.mean()) ** 2))


def _paper_row(tree: Tree) -> str:
    balls = {rs: _cols(tree, SweepSpec("paper", rs)) for rs in (30.0, 35.0, 40.0)}
    free = _cols(tree, SweepSpec("paper", None))
    if free is None or any(c is None for c in balls.values()):
        return "| FEM against the paper (`calibration/fem_sweeps/`) | not all sweeps shipped |"
    onsets = " / ".join(_onset(c) for c in balls.values())
    rs40 = balls[40.0]
    assert rs40 is not None
    dmax = _at(rs40, "max_total_deformation_mm", 60)
    r2 = min(_r2_to_15kpa(c) for c in [free, *balls.values()] if c is not None)
    rel = dmax / PAPER_MAX_DEFORMATION_RS40_60KPA_MM - 1
    return (
        f"| FEM against the paper (`calibration/fem_sweeps/`) | contact onset {onsets} kPa at RS 30 / 35 / 40 mm "
        f"(paper: first contact at 20 / 35 / 45 kPa in its 5 kPa steps); max total deformation at 60 kPa, RS 40 mm "
        f"{dmax:.2f} mm (paper {PAPER_MAX_DEFORMATION_RS40_60KPA_MM:.2f} mm, {rel * 100:+.1f} %); average "
        f"deformation linear up to 15 kPa (smallest R^2 over the four sweeps {r2:.4f}) |"
    )


def _physical_row(tree: Tree) -> str:
    free = _cols(tree, SweepSpec("physical", None))
    paper_free = _cols(tree, SweepSpec("paper", None))
    if free is None or paper_free is None:
        return "| FEM, physical load case (`calibration/fem_sweeps/physical/`) | not shipped |"
    tip, tip_paper = _at(free, "tip_dx_mm", 60), _at(paper_free, "tip_dx_mm", 60)
    overlap_um = 1000 * np.nanmax(free["self_contact_overlap_max_mm"])
    onsets = ", ".join(f"RS {rs:g} mm: {_onset(_cols(tree, SweepSpec('physical', rs)))}" for rs in (30.0, 35.0, 40.0))
    parts = [
        f"with the rib walls' self-contact the free tip moves {tip:.1f} mm inward at 60 kPa ({tip_paper:.1f} mm "
        f"without; largest wall overlap {overlap_um:.1f} um)",
        f"first contact (kPa) {onsets}",
    ]
    rs30 = _cols(tree, SweepSpec("physical", 30.0))
    if rs30 is not None:
        parts.append(f"{_at(rs30, 'contact_force_n', 60):.2f} N per finger at 60 kPa (RS 30 mm)")
    fb = _cols(tree, SweepSpec("physical", 30.0, "free"))
    if fb is not None:
        parts.append(f"the free steel ball rises {_at(fb, 'ball_rise_mm', 60):.3f} mm at 60 kPa (RS 30 mm)")
    fb_paper = _cols(tree, SweepSpec("paper", 30.0, "free"))
    if fb_paper is not None:
        parts.append(f"in the paper's case it rises {_at(fb_paper, 'ball_rise_mm', 20):.3f} mm at 20 kPa")
    return "| FEM, physical load case (`calibration/fem_sweeps/physical/`, `summary.md`) | " + "; ".join(parts) + " |"


def _fits_row(tree: Tree) -> str:
    cells = []
    for target in fit_targets():
        path = tree.fitted / target.file_name
        if not path.exists():
            cells.append(f"{target.finger_model}: no fitted file")
            continue
        doc = json.loads(path.read_text())
        tip_err = max(
            abs(r[k]["model"] - r[k]["sweep"])
            for r in doc["residuals"]
            if r["case"] == "free"
            for k in ("tip_dx_mm", "tip_dz_mm")
        )
        force_err = max(
            (
                abs(r["contact_force_n"]["model"] - r["contact_force_n"]["sweep"])
                for r in doc["residuals"]
                if "contact_force_n" in r
            ),
            default=0.0,
        )
        onsets = " / ".join(f"{v['model_kpa']:g}" for v in doc["contact_onset_kpa"].values())
        cells.append(
            f"{target.finger_model} (`{target.file_name}`): largest free tip error {tip_err:.2f} mm, contact onsets "
            f"{onsets} kPa, contact force within {force_err:.3f} N"
        )
    free = read_sweep(sweep_path(tree, SweepSpec("paper", None)))
    tol_mm = 0.02 * float(np.linalg.norm(free.tip_disp_m[-1])) * 1000
    return (
        "| MuJoCo fingers against the FEM (`calibration/fitted/`) | "
        + "; ".join(cells)
        + f" (2 % of the FEM's 60 kPa tip displacement is {tol_mm:.2f} mm) |"
    )


class ResultsStage(_PageStage):
    name = "results"
    relpath = "docs/results.md"

    def text(self, tree: Tree) -> str:
        lines = [
            "# Results from the shipped data",
            "",
            "Generated by `softgrip rebuild` from the shipped FEM sweeps (`calibration/fem_sweeps/`) and fitted",
            "files (`calibration/fitted/`); `tests/test_pipeline.py` fails when it is stale. Measured speeds",
            "are in the README (they come from benchmark scripts, not from data).",
            "",
            "| what | result |",
            "| --- | --- |",
            _paper_row(tree),
            _physical_row(tree),
            _fits_row(tree),
        ]
        return "\n".join(lines) + "\n"


def page_paths() -> tuple[Path, ...]:
    return (Path(FemSummaryStage.relpath), Path(ResultsStage.relpath))
