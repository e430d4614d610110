"""Offscreen frames and videos of a gripper model (an edge service: nothing here changes physics).

Rendering needs an OpenGL backend chosen *before* ``mujoco`` is imported: set ``MUJOCO_GL``
to ``osmesa`` (or ``egl``) in the environment. The CLI and the tests do that; the library
never does. imageio is imported inside the functions that write files.

Before the first renderer is made, triton's LLVM (if torch is installed) is loaded ahead of the
one Mesa's driver brings in, so that a training script can import torch after rendering
(:mod:`softgrip_env._llvm_preload`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np

from softgrip_env._llvm_preload import preload_for_rendering
from softgrip_env.io_utils import AtomicOutput


class FrameRenderer:
    """A ``mujoco.Renderer`` per size, with named cameras and optional fast (shadow-free) mode.

    Args:
        model: compiled model.
        width, height: frame size in pixels (multiples of 16 keep video encoders happy).
        fast: turn off shadows and reflections (about 10x faster on a CPU renderer).
    """

    def __init__(self, model: mujoco.MjModel, width: int = 640, height: int = 480, *, fast: bool = False):
        self.model = model
        preload_for_rendering()  # before the GL context: EGL and GLX load Mesa's LLVM there
        self._renderer = mujoco.Renderer(model, height=height, width=width)
        if fast:
            self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
            self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        self._depth = False

    def rgb(self, data: mujoco.MjData, camera: str | int = "front") -> np.ndarray:
        """An RGB frame, shape (height, width, 3), uint8."""
        self._set_depth(False)
        self._renderer.update_scene(data, camera=camera)
        return self._renderer.render().copy()

    def depth(self, data: mujoco.MjData, camera: str | int = "front") -> np.ndarray:
        """A depth frame in metres, shape (height, width), float32."""
        self._set_depth(True)
        self._renderer.update_scene(data, camera=camera)
        return self._renderer.render().astype(np.float32)

    def rgb_tiled(self, data: mujoco.MjData, cameras: Sequence[str]) -> np.ndarray:
        """Frames of several cameras side by side, shape (height, width * len(cameras), 3)."""
        return np.concatenate([self.rgb(data, c) for c in cameras], axis=1)

    def _set_depth(self, on: bool) -> None:
        if on != self._depth:
            if on:
                self._renderer.enable_depth_rendering()
            else:
                self._renderer.disable_depth_rendering()
            self._depth = on

    def close(self) -> None:
        self._renderer.close()

    def __enter__(self) -> FrameRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_video(frames: Sequence[np.ndarray] | np.ndarray, path: str | Path, fps: float) -> Path:
    """Write frames as an H.264 MP4 (imageio-ffmpeg) or, for ``.gif``, an animated GIF; atomically."""
    import imageio.v3 as iio  # only the writers need imageio

    path = Path(path)
    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8:
        raise ValueError(f"frames must be uint8 of shape (n, h, w, 3), got {frames.dtype} {frames.shape}")
    with AtomicOutput(path) as tmp:
        if path.suffix.lower() == ".gif":
            iio.imwrite(tmp, frames, extension=".gif", duration=1000.0 / fps, loop=0)
        else:
            iio.imwrite(
                tmp,
                frames,
                extension=path.suffix,
                fps=fps,
                codec="libx264",
                macro_block_size=1,
                plugin="FFMPEG",
            )
    return path


def write_png(frame: np.ndarray, path: str | Path) -> Path:
    """Write one RGB frame as PNG, atomically."""
    import imageio.v3 as iio  # only the writers need imageio

    path = Path(path)
    with AtomicOutput(path) as tmp:
        iio.imwrite(tmp, frame, extension=".png")
    return path
