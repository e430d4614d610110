"""An installed wheel finds its assets and calibration data, away from the source tree."""

from __future__ import annotations

import os
import site
import subprocess
import sys
import venv
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

_CHECK = """
import sys, softgrip_env
from pathlib import Path
from softgrip_env import paths, build_model
pkg = Path(softgrip_env.__file__).resolve().parent
assert "site-packages" in str(pkg), pkg
assert paths.assets_dir().resolve() == pkg / "_data" / "assets", paths.assets_dir()
assert (paths.calibration_dir() / "README.md").is_file()
import mujoco
m = build_model(finger_model="chain", scene="lifting_ball")
m2 = mujoco.MjModel.from_xml_path(str(paths.assets_dir() / "softgrip" / "static_ball_rod.xml"))
print("ok", m.nbody, m2.nbody)
"""


def test_wheel_installed_into_a_fresh_venv_builds_the_model_from_its_own_data(tmp_path):
    """Build the wheel, install it (without dependencies) into a fresh venv that borrows this
    environment's third-party packages through a .pth file, and build a model from a folder
    outside the source tree, so only the installed copy of softgrip_env can be imported."""
    wheel_dir = tmp_path / "wheel"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(wheel_dir), str(REPO)],
        check=True,
        capture_output=True,
    )
    (wheel,) = wheel_dir.glob("softgrip_env-*.whl")
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    py = env_dir / "bin" / "python"
    target_site = Path(
        subprocess.run(
            [str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout.strip()
    )
    ours = [p for p in site.getsitepackages() if Path(p).is_dir()]
    (target_site / "borrowed.pth").write_text("\n".join(ours) + "\n")
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target_site), str(wheel)],
        check=True,
        capture_output=True,
    )
    run_dir = tmp_path / "elsewhere"
    run_dir.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    out = subprocess.run([str(py), "-c", _CHECK], cwd=run_dir, env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.startswith("ok")


if __name__ == "__main__":  # pragma: no cover
    pytest.main([__file__, "-q"])
