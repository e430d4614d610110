"""The pipeline's bookkeeping: what a stage reports about its files, and running stages in order."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

CURRENT = "current"
"""The file is what the code makes from today's inputs."""
STALE = "stale"
"""The file exists but was made from other inputs (or other settings)."""
MISSING = "missing"
"""The file does not exist."""
BLOCKED = "blocked"
"""The file cannot be checked or made until a stale input earlier in the pipeline is remade."""
NEEDS_CHANGE = "needs code change"
"""The data moved, and a value in the code (a task constant, a default file) must follow it by hand."""


@dataclass
class Item:
    """One derived file (or value) and its state.

    Attributes:
        stage: the stage that owns it.
        name: the file, relative to the repository root, or the constant's name.
        status: :data:`CURRENT`, :data:`STALE`, :data:`MISSING`, :data:`BLOCKED` or :data:`NEEDS_CHANGE`.
        reason: why, in a few words (empty when current).
        cost: what remaking it takes, for the plan (e.g. ``"FEM sweep, minutes"``).
    """

    stage: str
    name: str
    status: str
    reason: str = ""
    cost: str = ""

    @property
    def ok(self) -> bool:
        return self.status == CURRENT


@dataclass
class Tree:
    """The source tree the pipeline works on (a checkout; tests use a copy).

    Attributes:
        root: the repository root (``calibration/``, ``assets/``, ``docs/`` below it).
        run_fem: whether stale FEM sweeps are solved again (minutes each) or only reported.
        progress: show progress bars.
    """

    root: Path
    run_fem: bool = False
    progress: bool = True
    log: Callable[[str], None] = field(default=print, repr=False)

    @property
    def calibration(self) -> Path:
        return self.root / "calibration"

    @property
    def sweeps(self) -> Path:
        return self.calibration / "fem_sweeps"

    @property
    def fitted(self) -> Path:
        return self.calibration / "fitted"

    @property
    def assets(self) -> Path:
        return self.root / "assets" / "softgrip"

    def rel(self, path: Path) -> str:
        """``path`` relative to the root, for messages."""
        try:
            return str(path.relative_to(self.root))
        except ValueError:
            return str(path)


class Stage(Protocol):
    """One step of the pipeline."""

    name: str

    def check(self, tree: Tree) -> list[Item]:
        """The state of every file the stage owns (cheap: hashes and comparisons)."""
        ...

    def make(self, tree: Tree, items: list[Item]) -> list[Item]:
        """Remake the files that are not current; returns their new state."""
        ...


def run(tree: Tree, stages: Sequence[Stage], *, make: bool) -> list[Item]:
    """Check each stage in order and, with ``make``, remake what is not current before the next
    stage is checked (a stage downstream of a stale one sees the remade inputs)."""
    report: list[Item] = []
    for stage in stages:
        items = stage.check(tree)
        if make and any(not i.ok for i in items):
            items = stage.make(tree, items)
        report += items
    return report


def format_report(items: Sequence[Item], *, all_items: bool = False) -> str:
    """A plain-text report: per stage the count of current files, then one line per file that is
    not current (every file with ``all_items``)."""
    width = max((len(i.name) for i in items), default=10)
    lines = []
    for stage in dict.fromkeys(i.stage for i in items):
        mine = [i for i in items if i.stage == stage]
        lines.append(f"{stage}: {sum(i.ok for i in mine)} of {len(mine)} current")
        for i in mine:
            if all_items or not i.ok:
                extra = f"  ({i.reason})" if i.reason else ""
                lines.append(f"  {i.name:<{width}}  {i.status}{extra}")
    return "\n".join(lines)
