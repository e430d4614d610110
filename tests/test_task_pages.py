"""docs/tasks.md is what the tasks make of themselves now (softgrip_env/experiments/task_pages.py)."""

from __future__ import annotations

import json
from pathlib import Path

from softgrip_env.envs.registration import ENV_IDS
from softgrip_env.experiments.task_pages import task_page

PAGE = Path(__file__).resolve().parents[1] / "docs" / "tasks.md"
BASELINES = PAGE.parent / "baselines" / "baselines.json"


def test_the_task_page_is_current():
    """Made again from the registered tasks (registration, spaces, reward weights, docstrings) and
    from the reference policies' seeded episodes, the page equals the shipped one to the byte: a
    change to any of them that was not written to the page (``python scripts/task_pages.py``)
    fails here. Every registered task has its section."""
    text = task_page(baselines=json.loads(BASELINES.read_text()))
    for env_id in ENV_IDS:
        assert f"## `{env_id}`" in text
    assert PAGE.read_text() == text
