"""Execution engines of a design study: sequential in this process, or Ray (local instance or a cluster).

An engine runs one stage's tasks (:class:`Task`) with a task function and hands each result to a
callback as it finishes; the study stores it in the cache there, so the order in which tasks
finish changes nothing in the results.

* :class:`SequentialEngine`: one task after the other in this process; the default when Ray is
  not installed.
* :class:`RayEngine`: each task is a Ray task with its resource needs (``num_cpus``, ``memory``
  in bytes, both scheduling reservations) and ``max_retries``: a task whose worker process dies
  (killed, out of memory, its node lost) is run again, up to that many times, and the study
  completes. An exception raised by the task itself (an FEM that does not converge, a fit the
  calibration refuses) is not retried: it is deterministic and would fail again; it ends the
  study with its message. Without an address Ray starts a local instance on this machine's
  cores (``num_cpus``, default all of them); with one (``ray://...`` or ``host:port``) it joins
  that cluster, whose nodes must have this package installed. Ray is the optional ``cluster``
  extra, imported when the engine starts.

Progress is shown per stage with tqdm (on stderr).
"""

from __future__ import annotations

import importlib.util
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from tqdm.auto import tqdm

ENGINES = ("sequential", "ray")
"""Engine names of ``softgrip design-study --engine``."""

DEFAULT_MAX_RETRIES = 3
"""Times a Ray task whose worker died is run again before the study fails."""


@dataclass(frozen=True)
class Task:
    """One unit of work of a stage.

    Attributes:
        stage: ``"sweep"``, ``"fit"`` or ``"evaluate"``.
        key: content hash of its inputs (:func:`softgrip_env.designs.cache.task_key`).
        label: what it is, for progress and messages.
        payload: the inputs the task function reads (picklable).
        num_cpus: cores it needs (dimensionless count).
        memory_bytes: memory it needs (bytes).
    """

    stage: str
    key: str
    label: str
    payload: dict[str, Any] = field(repr=False)
    num_cpus: float = 1.0
    memory_bytes: int = 512 * 2**20


TaskFn = Callable[[Task], dict[str, Any]]
OnDone = Callable[[Task, dict[str, Any]], None]


def ray_available() -> bool:
    """Whether Ray (the ``cluster`` extra) can be imported."""

    return importlib.util.find_spec("ray") is not None


def default_engine_name() -> str:
    """``"ray"`` when Ray is installed, else ``"sequential"``."""
    return "ray" if ray_available() else "sequential"


def _invoke(fn: TaskFn, task: Task) -> dict[str, Any]:
    return fn(task)


class SequentialEngine:
    """Every task in this process, one after the other."""

    name = "sequential"

    def __init__(self, *, progress: bool = True):
        self.progress = progress

    def run(self, tasks: list[Task], fn: TaskFn, on_done: OnDone, desc: str) -> None:
        with tqdm(total=len(tasks), desc=desc, unit="task", disable=not self.progress, file=sys.stderr) as bar:
            for task in tasks:
                bar.set_postfix_str(task.label)
                on_done(task, fn(task))
                bar.update(1)

    def close(self) -> None:
        pass

    def describe(self) -> dict[str, Any]:
        return {"engine": self.name}


class RayEngine:
    """Tasks as Ray tasks (module docstring).

    Args:
        address: a cluster to join; None starts a local instance (or uses one already started
            in this process).
        num_cpus: cores of the local instance; None: all of this machine's. Ignored with an address.
        max_retries: reruns of a task whose worker died.
        progress: show a progress bar per stage.
    """

    name = "ray"

    def __init__(
        self,
        *,
        address: str | None = None,
        num_cpus: int | None = None,
        max_retries: int = DEFAULT_MAX_RETRIES,
        progress: bool = True,
    ):
        import ray  # ray: the cluster extra

        self._ray = ray
        self.address = address
        self.max_retries = max_retries
        self.progress = progress
        self._owns = False
        if not ray.is_initialized():
            kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
            if address is not None:
                ray.init(address=address, **kwargs)
            else:
                ray.init(num_cpus=num_cpus, **kwargs)
            self._owns = True
        self._remote: Any = None

    def run(self, tasks: list[Task], fn: TaskFn, on_done: OnDone, desc: str) -> None:
        ray = self._ray
        if self._remote is None:
            # one remote function that calls the task function it is given: any callable (a
            # functools.partial included) can then be a task function
            self._remote = ray.remote(_invoke)
        remote = self._remote
        pending = {
            remote.options(
                num_cpus=t.num_cpus,
                memory=t.memory_bytes,
                max_retries=self.max_retries,
                retry_exceptions=False,
                name=f"{t.stage}:{t.label}"[:200],
            ).remote(fn, t): t
            for t in tasks
        }
        with tqdm(total=len(tasks), desc=desc, unit="task", disable=not self.progress, file=sys.stderr) as bar:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    task = pending.pop(ref)
                    try:
                        result = ray.get(ref)
                    except ray.exceptions.RayTaskError as exc:
                        for other in pending:
                            ray.cancel(other)
                        cause = exc.cause if getattr(exc, "cause", None) is not None else exc
                        if isinstance(cause, ValueError):
                            raise ValueError(f"{task.stage} task {task.label}: {cause}") from cause
                        raise RuntimeError(f"{task.stage} task {task.label} failed: {cause}") from cause
                    on_done(task, result)
                    bar.set_postfix_str(task.label)
                    bar.update(1)

    def close(self) -> None:
        if self._owns and self._ray.is_initialized():
            self._ray.shutdown()
            self._owns = False

    def describe(self) -> dict[str, Any]:
        res = self._ray.cluster_resources()
        nodes = [n for n in self._ray.nodes() if n.get("Alive")]
        return {
            "engine": self.name,
            "address": self.address,
            "nodes": len(nodes),
            "cpus": res.get("CPU"),
            "max_retries": self.max_retries,
        }


def make_engine(
    name: str, *, address: str | None = None, num_cpus: int | None = None, progress: bool = True
) -> SequentialEngine | RayEngine:
    """The engine called ``name`` (:data:`ENGINES`).

    Raises:
        ValueError: an unknown name, or an address given to the sequential engine.
        ModuleNotFoundError: ``ray`` asked for but not installed (the ``cluster`` extra).
    """
    if name not in ENGINES:
        raise ValueError(f"engine={name!r} is invalid: valid values are {ENGINES}")
    if name == "sequential":
        if address is not None:
            raise ValueError(f"address={address!r} needs engine='ray': the sequential engine runs in this process")
        return SequentialEngine(progress=progress)
    if not ray_available():
        raise ModuleNotFoundError("No module named 'ray': the ray engine needs the cluster extra")
    return RayEngine(address=address, num_cpus=num_cpus, progress=progress)


def timed(engine: SequentialEngine | RayEngine, tasks: list[Task], fn: TaskFn, on_done: OnDone, desc: str) -> float:
    """Run a stage and return its wall time (s)."""
    t0 = time.perf_counter()
    if tasks:
        engine.run(tasks, fn, on_done, desc)
    return time.perf_counter() - t0
