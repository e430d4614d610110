"""What the files of a simulated lift share: time-series columns, the three-panel figure, the file set.

Both lifting runs (the pick-up of :mod:`softgrip_env.experiments.lift_outputs` and the paper's
lifting-ball case of :mod:`softgrip_env.experiments.free_ball_outputs`) record the commanded and
actual chamber pressures and the fingers' contact forces over time, draw them in a three-panel
figure (pressures on top), and write the same set: ``lift.json``, ``lift_timeseries.csv``,
``lift_plots.png``, their videos, ``report.md`` and ``manifest.json``, in that order. A run here
is anything with ``time_s`` (s), ``pressure_cmd_pa`` (Pa), ``pressure_pa`` (samples x fingers,
Pa) and ``contact_force_n`` (samples x fingers, N).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from softgrip_env import units
from softgrip_env.experiments.manifest import write_manifest
from softgrip_env.io_utils import atomic_save_png, atomic_write_json, atomic_write_text
from softgrip_env.render import write_video

__all__ = [
    "Video",
    "finish_figure",
    "pressure_force_cells",
    "pressure_force_columns",
    "start_figure",
    "two_camera_videos",
    "write_run_files",
]


class Video(NamedTuple):
    """One video of a run: file name, frames (n, height, width, 3) uint8, frame rate (1/s)."""

    name: str
    frames: np.ndarray
    fps: float


def pressure_force_columns(n_fingers: int) -> list[str]:
    """The time-series header the runs share: time, commanded and actual pressures, contact forces."""
    return [
        "time_s",
        "pressure_cmd_kpa",
        *(f"pressure{i}_kpa" for i in range(n_fingers)),
        *(f"contact_force{i}_n" for i in range(n_fingers)),
    ]


def pressure_force_cells(run: Any, k: int) -> list[str]:
    """Sample ``k`` of ``run`` in :func:`pressure_force_columns` order (s, kPa, N)."""
    return [
        f"{run.time_s[k]:.4f}",
        f"{run.pressure_cmd_pa[k] / units.KPA:.4f}",
        *(f"{v / units.KPA:.4f}" for v in run.pressure_pa[k]),
        *(f"{v:.5f}" for v in run.contact_force_n[k]),
    ]


def start_figure(run: Any) -> tuple[Any, Any, Any]:
    """A three-panel figure over time with ``run``'s commanded and actual pressures on top.

    Returns:
        ``(pyplot, figure, axes)``; the caller draws the other two panels and passes the three
        to :func:`finish_figure`.
    """
    # matplotlib is the optional plot extra: imported only when a plot is drawn
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # matplotlib: the plot extra

    fig, axes = plt.subplots(3, 1, figsize=(7.5, 8.5), sharex=True)
    axes[0].plot(run.time_s, run.pressure_cmd_pa / units.KPA, "k--", label="command")
    for i in range(run.pressure_pa.shape[1]):
        axes[0].plot(run.time_s, run.pressure_pa[:, i] / units.KPA, label=f"finger {i}")
    axes[0].set_ylabel("chamber pressure (kPa)")
    return plt, fig, axes


def finish_figure(plt: Any, fig: Any, axes: Any, title: str, path: Path) -> Path:
    """Grid and legend on every panel, the title, then save ``fig`` to ``path`` atomically and close it."""
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    atomic_save_png(fig, path, dpi=110)
    plt.close(fig)
    return path


def two_camera_videos(frames: Sequence[np.ndarray], fps: float) -> list[Video]:
    """``lift.mp4`` at full size and ``lift.gif`` at half size from the same frames."""
    stacked = np.stack(frames)
    return [Video("lift.mp4", stacked, fps), Video("lift.gif", stacked[:, ::2, ::2], fps)]


def write_run_files(
    out_dir: str | Path,
    *,
    summary: dict[str, Any],
    timeseries_csv: str,
    plot: Callable[[Path], Path],
    videos: Sequence[Video],
    report: Callable[[list[str]], str],
    study: str,
    config: Any,
    wall_time_s: float,
) -> list[Path]:
    """Write a run's file set into ``out_dir`` atomically, in order; returns the paths.

    Args:
        out_dir: the folder (path).
        summary: the ``lift.json`` document.
        timeseries_csv: the ``lift_timeseries.csv`` text.
        plot: draws ``lift_plots.png`` at the path it is given.
        videos: the videos to write.
        report: the ``report.md`` text, given the names of every file of the set.
        study: the manifest's study name.
        config: the run's configuration (SI dataclass), for the manifest.
        wall_time_s: the runs' wall time (s), for the manifest.

    Raises:
        RuntimeError: matplotlib (the ``plot`` extra) is not installed.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = [
        atomic_write_json(out / "lift.json", summary),
        atomic_write_text(out / "lift_timeseries.csv", timeseries_csv),
    ]
    try:
        written.append(plot(out / "lift_plots.png"))
    except ImportError as exc:
        raise RuntimeError("the lift plots need matplotlib: pip install 'softgrip-env[plot]'") from exc
    for video in videos:
        written.append(write_video(video.frames, out / video.name, video.fps))
    names = [p.name for p in written] + ["report.md", "manifest.json"]
    written.append(atomic_write_text(out / "report.md", report(names)))
    written.append(write_manifest(out, study, config, wall_time_s, names))
    return written
