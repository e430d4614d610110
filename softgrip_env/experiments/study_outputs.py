"""Files of the static-ball study: results.csv, contact_onset.json, the paper-style plots, report.md, manifest.

The report puts the contact-onset table beside the paper's; when a sibling folder holds a run of
the other backend (``mujoco_*`` beside ``fem``), it adds MuJoCo beside FEM for all cases with
the difference.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from softgrip_env.experiments.manifest import write_manifest
from softgrip_env.experiments.parametric_study import COLUMNS, PAPER_ONSET_KPA, StudyResult
from softgrip_env.io_utils import atomic_save_png, atomic_write_json, atomic_write_text

FEM_WORK_DIR = "fem_sweeps"
"""Where the FEM backend solves its sweeps (and keeps their checkpoints) inside the output folder."""

FIGURES = {
    "avg_total_deformation_mm": ("fig9_avg_total_deformation.png", "average total deformation (mm)", "Fig. 9"),
    "finger_vm_avg_kpa": ("fig11_finger_von_mises_avg.png", "average finger von Mises stress (kPa)", "Fig. 11"),
    "ball_stress_avg_kpa": ("fig13_ball_stress_avg.png", "average ball stress (kPa)", "Fig. 13"),
}

STUDY_FILES = (
    "results.csv",
    "contact_onset.json",
    *(name for name, _label, _fig in FIGURES.values()),
    "report.md",
    "manifest.json",
    FEM_WORK_DIR,
)
"""Every file and folder a static-ball study may write: its output set."""


def results_csv(result: StudyResult) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in result.rows:
        w.writerow(["" if r[c] is None else (f"{r[c]:.6g}" if isinstance(r[c], float) else r[c]) for c in COLUMNS])
    return buf.getvalue()


def read_results_csv(path: str | Path) -> list[dict[str, Any]]:
    """Read a results.csv back (numbers as float, empty cells as None)."""
    rows = []
    with open(path, newline="") as fh:
        for row in csv.DictReader(fh):
            rows.append({k: (None if v == "" else float(v)) for k, v in row.items()})
    return rows


def plot_figures(result: StudyResult, out_dir: Path) -> list[Path]:
    """The paper's Figs. 9, 11 and 13 in its manner: one curve per clearance ratio against pressure."""
    # matplotlib is the optional plot extra: imported only when a plot is drawn
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # matplotlib: the plot extra

    written = []
    spacings = sorted({r["spacing_mm"] for r in result.rows})
    backend = result.config.backend
    for col, (name, ylabel, fig_no) in FIGURES.items():
        values = [result.column(col, s) for s in spacings]
        if all(np.isnan(v).all() for v in values):
            continue
        fig, ax = plt.subplots(figsize=(6, 4.2))
        for s, v in zip(spacings, values, strict=True):
            cr = next(r["clearance_ratio"] for r in result.rows if r["spacing_mm"] == s)
            ax.plot(result.column("pressure_kpa", s), v, "o-", label=f"CR {100 * cr:.2f} % (RS {s:g} mm)")
        ax.set_xlabel("input pressure (kPa)")
        ax.set_ylabel(ylabel)
        note = "" if col == "avg_total_deformation_mm" or backend == "fem" else " [surrogate]"
        ax.set_title(f"{ylabel.split(' (')[0]} vs pressure ({backend}{note}; cf. Jo & Ngu {fig_no})", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        atomic_save_png(fig, out_dir / name, dpi=110)
        plt.close(fig)
        written.append(out_dir / name)
    return written


def _sibling_other_backend(out_dir: Path, backend: str) -> Path | None:
    parent = out_dir.resolve().parent
    if not parent.is_dir():
        return None
    for d in sorted(parent.iterdir()):
        if (
            d.name.startswith(".")
            or d == out_dir.resolve()
            or not (d / "results.csv").is_file()
            or not (d / "manifest.json").is_file()
        ):
            continue
        other = json.loads((d / "manifest.json").read_text()).get("backend")
        if other and other != backend:
            return d
    return None


def _comparison_section(result: StudyResult, other_dir: Path) -> list[str]:
    other = {(r["spacing_mm"], r["pressure_kpa"]): r for r in read_results_csv(other_dir / "results.csv")}
    mine_is_fem = result.config.backend == "fem"
    lines = [
        f"## MuJoCo beside FEM (other run: `{other_dir.name}`)",
        "",
        "| RS (mm) | p (kPa) | contact MuJoCo / FEM | tip MuJoCo / FEM (mm) | avg def. MuJoCo / FEM (mm) | "
        "max def. MuJoCo / FEM (mm) | force MuJoCo / FEM (N) | tip error (mm) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    errors = []
    for r in result.rows:
        o = other.get((r["spacing_mm"], r["pressure_kpa"]))
        if o is None:
            continue
        mj, fe = (o, r) if mine_is_fem else (r, o)
        err = mj["tip_disp_mm"] - fe["tip_disp_mm"]
        errors.append(err)
        lines.append(
            f"| {r['spacing_mm']:g} | {r['pressure_kpa']:g} | {int(mj['in_contact'])} / {int(fe['in_contact'])} | "
            f"{mj['tip_disp_mm']:.2f} / {fe['tip_disp_mm']:.2f} | {mj['avg_total_deformation_mm']:.2f} / "
            f"{fe['avg_total_deformation_mm']:.2f} | {mj['max_total_deformation_mm']:.2f} / "
            f"{fe['max_total_deformation_mm']:.2f} | {mj['contact_force_n']:.3f} / {fe['contact_force_n']:.3f} | "
            f"{err:+.2f} |"
        )
    if errors:
        e = np.abs(errors)
        lines += ["", f"Tip displacement error over {len(e)} cases: mean {e.mean():.2f} mm, max {e.max():.2f} mm.", ""]
    return lines


def report_markdown(result: StudyResult, out_dir: Path, figures: list[Path]) -> str:
    cfg = result.config
    title = f"{cfg.backend}" + (f", {cfg.finger_model} finger" if cfg.backend == "mujoco" else "")
    lines = [
        f"# Static-ball parametric study ({title})",
        "",
        "Jo & Ngu (2024): 12 pressures (5..60 kPa) x RS 30 / 35 / 40 mm, ball welded to the base plate.",
        "",
        f"Stresses: {result.stress_source}.",
        "",
        "## Contact onset (first pressure with contact, 5 kPa steps)",
        "",
        "| RS (mm) | this run (kPa) | paper (kPa) | same bracket |",
        "| --- | --- | --- | --- |",
    ]
    for key, paper in PAPER_ONSET_KPA.items():
        mine = result.onset_kpa.get(key)
        same = mine is not None and abs(mine - paper) < 1e-6
        lines.append(f"| {key} | {mine if mine is not None else 'none'} | {paper:g} | {'yes' if same else 'no'} |")
    lines += [""]
    for f in figures:
        lines += [f"![{f.stem}]({f.name})", ""]
    other = _sibling_other_backend(out_dir, cfg.backend)
    if other is not None:
        lines += _comparison_section(result, other)
    lines += [f"Wall time: {result.wall_time_s:.2f} s.", ""]
    return "\n".join(lines) + "\n"


def write_study_outputs(
    result: StudyResult, out_dir: str | Path, *, report_dir: str | Path | None = None
) -> list[Path]:
    """Write every file of the study into ``out_dir`` atomically (a rerun replaces them).

    ``report_dir`` is the folder the files will be read from when ``out_dir`` is a staging
    folder (:class:`~softgrip_env.io_utils.OutputFolder`): the report looks beside it for a run
    of the other backend. None: ``out_dir`` itself.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = [
        atomic_write_text(out / "results.csv", results_csv(result)),
        atomic_write_json(out / "contact_onset.json", result.onset_kpa),
    ]
    figures = plot_figures(result, out)
    written += figures
    final = Path(report_dir) if report_dir is not None else out
    written.append(atomic_write_text(out / "report.md", report_markdown(result, final, figures)))
    files = [p.name for p in written] + ["manifest.json"]
    written.append(
        write_manifest(
            out,
            "static_ball",
            result.config,
            result.wall_time_s,
            files,
            backend=result.config.backend,
            stress_source=result.stress_source,
            **result.extra,
        )
    )
    return written
