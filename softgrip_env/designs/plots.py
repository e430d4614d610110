"""The study's two plots: grip capacity against pressure per design, and the Pareto front of capacity
against peak finger stress. matplotlib (the ``plot`` extra) is imported when a plot is drawn."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from softgrip_env.designs.table import pareto_front
from softgrip_env.io_utils import atomic_save_png


def _pyplot() -> Any:
    import matplotlib  # matplotlib: the plot extra

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # matplotlib: the plot extra

    return plt


def plot_capacity(rows: list[dict[str, Any]], path: Path) -> Path:
    """One panel per object; a line per design and spacing: capacity (kg) against pressure (kPa).

    Censored capacities (the bisection's upper end was lifted) are drawn as open markers."""
    plt = _pyplot()
    objects = sorted({r["object"] for r in rows})
    fig, axes = plt.subplots(1, len(objects), figsize=(5.5 * len(objects), 4.2), squeeze=False)
    for ax, obj in zip(axes[0], objects, strict=True):
        lines: dict[tuple[str, float], list[dict[str, Any]]] = {}
        for r in rows:
            if r["object"] == obj and r["applicable"]:
                lines.setdefault((r["design"], r["spacing_mm"]), []).append(r)
        for (design, spacing), pts in sorted(lines.items()):
            pts.sort(key=lambda r: r["pressure_kpa"])
            p = [r["pressure_kpa"] for r in pts]
            c = [r["capacity_kg"] for r in pts]
            line = ax.plot(p, c, "-o", label=f"{design}, RS {spacing:g} mm")[0]
            cens = [(x, y) for x, y, r in zip(p, c, pts, strict=True) if r["capacity_censored"]]
            if cens:
                ax.plot(*zip(*cens, strict=True), "o", mfc="white", color=line.get_color())
        _label(ax, f"grip capacity: {obj}", "chamber pressure (kPa)")
    return _save(plt, fig, path)


def plot_pareto(rows: list[dict[str, Any]], path: Path) -> Path:
    """One panel per object: every (design, spacing, pressure) with a finger stress, capacity against
    peak finger stress, and the Pareto front (most capacity for the least stress) joined by a line."""
    plt = _pyplot()
    pts_all = [r for r in rows if r["applicable"] and r["finger_vm_max_kpa"] is not None]
    objects = sorted({r["object"] for r in pts_all}) or ["no stresses"]
    fig, axes = plt.subplots(1, len(objects), figsize=(5.5 * len(objects), 4.2), squeeze=False)
    for ax, obj in zip(axes[0], objects, strict=True):
        pts = [r for r in pts_all if r["object"] == obj]
        for d in sorted({r["design"] for r in pts}):
            mine = [r for r in pts if r["design"] == d]
            ax.plot([r["finger_vm_max_kpa"] for r in mine], [r["capacity_kg"] for r in mine], "o", alpha=0.7, label=d)
        front = pareto_front([(r["capacity_kg"], r["finger_vm_max_kpa"]) for r in pts])
        if front:
            ax.plot(
                [pts[i]["finger_vm_max_kpa"] for i in front],
                [pts[i]["capacity_kg"] for i in front],
                "k--",
                lw=1,
                label="Pareto front",
            )
        _label(ax, f"capacity against peak finger stress: {obj}", "peak finger von Mises stress (kPa)")
    return _save(plt, fig, path)


def _label(ax, title: str, xlabel: str) -> None:
    """Title, axes (the mass is always on y), grid and legend of one panel."""
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("largest liftable mass (kg)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)


def _save(plt, fig, path: Path) -> Path:
    fig.tight_layout()
    atomic_save_png(fig, path)
    plt.close(fig)
    return path
