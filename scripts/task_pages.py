"""Write docs/tasks.md, the page of every registered task (softgrip_env/experiments/task_pages.py), with
the trained baselines of docs/baselines/baselines.json.

python scripts/task_pages.py
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")  # nothing renders here

from softgrip_env.experiments.task_pages import task_page  # noqa: E402
from softgrip_env.io_utils import atomic_write_text  # noqa: E402

DOCS = Path(__file__).resolve().parents[1] / "docs"
PAGE = DOCS / "tasks.md"
BASELINES = DOCS / "baselines" / "baselines.json"


def main() -> int:
    baselines = json.loads(BASELINES.read_text()) if BASELINES.exists() else None
    atomic_write_text(PAGE, task_page(baselines=baselines))
    print(f"wrote {PAGE.name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
