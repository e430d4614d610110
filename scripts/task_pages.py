"""Write docs/tasks.md, the page of every registered task (softgrip_env/experiments/task_pages.py).

python scripts/task_pages.py
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")  # nothing renders here

from softgrip_env.experiments.task_pages import task_page  # noqa: E402
from softgrip_env.io_utils import atomic_write_text  # noqa: E402

PAGE = Path(__file__).resolve().parents[1] / "docs" / "tasks.md"


def main() -> int:
    atomic_write_text(PAGE, task_page())
    print(f"wrote {PAGE.name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
