"""Stage ``sweeps``: the shipped FEM sweeps of both load cases.

A sweep is current when its JSON sidecar records the configuration fingerprint
(:meth:`softgrip_env.fem.sweep_config.SweepConfig.fingerprint`: geometry, material, mesh, load case,
pressures, solver settings) that its :class:`~softgrip_env.fem.shipped.SweepSpec` gives with
today's code. Changes to the FEM code that leave the configuration alone are caught by the
golden coarse set (``tests/test_fem_golden.py``), not here: re-solving every shipped sweep on
each FEM commit would cost an hour.
"""

from __future__ import annotations

import json
from pathlib import Path

from softgrip_env.fem.shipped import VALIDATION, SweepSpec, shipped_set
from softgrip_env.pipeline.runner import CURRENT, MISSING, STALE, Item, Tree

LOAD_CASE_FOLDERS = {"paper": "", "physical": "physical"}
"""Folder of each load case's shipped sweeps, under ``calibration/fem_sweeps/``."""


def sweep_path(tree: Tree, spec: SweepSpec) -> Path:
    """Where ``spec``'s shipped CSV lives."""
    if spec in VALIDATION:
        return tree.sweeps / "validation" / spec.golden_name
    return tree.sweeps / LOAD_CASE_FOLDERS[spec.load_case] / spec.file_name


def shipped_specs() -> tuple[SweepSpec, ...]:
    """Every shipped sweep: the paper's case, the physical one, then the validation sweeps."""
    return tuple(s for lc in LOAD_CASE_FOLDERS for s in shipped_set(lc)) + VALIDATION


class SweepsStage:
    name = "sweeps"

    def check(self, tree: Tree) -> list[Item]:
        items = []
        for spec in shipped_specs():
            csv_path = sweep_path(tree, spec)
            sidecar = csv_path.with_suffix(".json")
            item = Item(self.name, tree.rel(csv_path), CURRENT, cost="FEM sweep, minutes on 2 cores")
            if not csv_path.exists() or not sidecar.exists():
                item.status, item.reason = MISSING, "not solved yet"
            else:
                recorded = json.loads(sidecar.read_text()).get("fingerprint")
                wanted = spec.config().fingerprint()
                if recorded != wanted:
                    item.status, item.reason = STALE, f"configuration fingerprint {recorded} != {wanted}"
            items.append(item)
        return items

    def make(self, tree: Tree, items: list[Item]) -> list[Item]:
        if not tree.run_fem:
            for i in items:
                if not i.ok:
                    i.reason += "; solve with --run-fem"
            return items
        from softgrip_env.fem.sweep_runner import run_and_write  # the FEM (the fem extra) loads only for a FEM run

        by_name = {tree.rel(sweep_path(tree, s)): s for s in shipped_specs()}
        for i in items:
            if i.ok:
                continue
            spec = by_name[i.name]
            tree.log(f"solving {i.name} ({spec.load_case} load case) ...")
            run_and_write(spec.config(), tree.root / i.name, progress=tree.progress)
            i.status, i.reason = CURRENT, "solved"
        return items
