"""softgrip_env: a MuJoCo 4 + Gymnasium three-finger soft pneumatic gripper, calibrated to an embedded FEM.

``import softgrip_env`` makes the Gymnasium tasks available and stays light:

* the tasks are registered as soon as gymnasium is imported in the process: at once when it
  already is, otherwise by :mod:`softgrip_env._gym_hook` when it is first imported. So
  ``import softgrip_env; import gymnasium as gym; gym.make("SoftGrip/...")`` works in either
  order, and a user of :mod:`softgrip_env.fem` (which needs no Gymnasium) never loads it;
* the public names below are imported on first use, so ``MUJOCO_GL`` can still be chosen after
  importing the package (mujoco reads it when it is imported);
* torch (triton) and OpenGL rendering can share the process in any import order: when mujoco is
  imported under ``MUJOCO_GL=osmesa``, or a renderer is made, triton's LLVM is loaded before Mesa's
  (:mod:`softgrip_env._llvm_preload` says why).
"""

from __future__ import annotations

import importlib
from typing import Any

from softgrip_env._gym_hook import register_when_gymnasium_loads
from softgrip_env._llvm_preload import preload_before_mujoco_import
from softgrip_env._version import __version__

__all__ = ["ActuationParams", "FingerGeometry", "GripperGeometry", "__version__", "build_model"]

_LAZY = {
    "FingerGeometry": "softgrip_env.geometry.finger",
    "GripperGeometry": "softgrip_env.geometry.gripper",
    "ActuationParams": "softgrip_env.mjcf.actuation",
    "build_model": "softgrip_env.mjcf.builder",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'softgrip_env' has no attribute {name!r}")


register_when_gymnasium_loads()
preload_before_mujoco_import()
