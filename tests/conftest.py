"""Test session set-up: choose an offscreen GL backend before anything imports mujoco.

mujoco reads ``MUJOCO_GL`` when it is imported, and a missing GL library makes that import
fail, so each candidate backend is probed in a subprocess. When none works, rendering tests are
skipped with the install hint, physics tests still run with ``MUJOCO_GL=disable``; with
``REQUIRE_RENDERING=1`` (as in CI) a missing backend is an error instead.

Hypothesis runs under the profile named by ``HYPOTHESIS_PROFILE``: ``scripts/run_tests.sh`` (the
README's test command, and CI) picks ``repeatable``, the same examples on every run, so a run is
repeatable; plain ``pytest`` uses ``search``, new random examples each run, which is how the
property tests keep finding new bad inputs.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from hypothesis import settings

settings.register_profile("repeatable", derandomize=True)
settings.register_profile("search", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "search"))

_PROBE = (
    "import mujoco\n"
    'm = mujoco.MjModel.from_xml_string(\'<mujoco><worldbody><light pos="0 0 1"/>'
    '<geom type="sphere" size=".1"/></worldbody></mujoco>\')\n'
    "d = mujoco.MjData(m)\n"
    "mujoco.mj_forward(m, d)\n"
    "with mujoco.Renderer(m, 16, 16) as r:\n"
    "    r.update_scene(d)\n"
    "    assert r.render().max() > 0, 'black frame'\n"
)
_HINT = "install libosmesa6 (MUJOCO_GL=osmesa) or libegl1 libegl-mesa0 libopengl0 libgl1-mesa-dri (MUJOCO_GL=egl)"


def _probe(backend: str) -> str | None:
    env = dict(os.environ, MUJOCO_GL=backend)
    env.pop("PYOPENGL_PLATFORM", None)
    try:
        proc = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired:
        return "probe timed out"
    if proc.returncode == 0:
        return None
    lines = [ln.strip() for ln in (proc.stderr + proc.stdout).splitlines() if ln.strip()]
    return lines[-1] if lines else f"exit code {proc.returncode}"


def _choose_backend() -> tuple[str | None, str]:
    asked = os.environ.get("MUJOCO_GL", "").strip().lower()
    errors = []
    for backend in [asked] if asked and asked != "disable" else ["osmesa", "egl"]:
        err = _probe(backend)
        if err is None:
            return backend, ""
        errors.append(f"MUJOCO_GL={backend}: {err}")
    return None, "; ".join(errors)


GL_BACKEND, GL_ERROR = _choose_backend()
os.environ["MUJOCO_GL"] = GL_BACKEND or "disable"
os.environ.pop("PYOPENGL_PLATFORM", None)


def pytest_report_header(config):
    return f"offscreen GL backend: {GL_BACKEND or 'none (' + GL_ERROR + ')'}"


def pytest_collection_modifyitems(config, items):
    if GL_BACKEND:
        return
    if os.environ.get("REQUIRE_RENDERING") == "1":
        raise pytest.UsageError(f"no offscreen GL backend ({GL_ERROR}); {_HINT}")
    skip = pytest.mark.skip(reason=f"no offscreen GL backend ({GL_ERROR}); {_HINT}")
    for item in items:
        if "rendering" in item.keywords:
            item.add_marker(skip)
