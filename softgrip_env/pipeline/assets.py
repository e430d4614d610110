"""Stage ``assets``: the generated MJCF scenes and meshes in ``assets/softgrip/``.

They are regenerated into a temporary folder (``softgrip build-assets``, a few seconds) and
compared byte for byte. Generated files the generator no longer writes (scene XML at the top,
anything in ``meshes/``) are stale too; the folder's hand-written files (README, licence,
changelog, picture) are not the pipeline's.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

from softgrip_env.io_utils import atomic_write_bytes
from softgrip_env.pipeline.runner import CURRENT, MISSING, STALE, Item, Tree


def _generate(out: Path) -> dict[str, bytes]:
    from softgrip_env.commands.build_assets import write_assets  # each stage loads its subsystem only when it runs

    written = write_assets(out)
    return {str(p.relative_to(out)): p.read_bytes() for p in written}


def _compare(tree: Tree, fresh: dict[str, bytes]) -> list[Item]:
    items = []
    for rel, data in sorted(fresh.items()):
        path = tree.assets / rel
        item = Item("assets", tree.rel(path), CURRENT, cost="seconds")
        if not path.exists():
            item.status, item.reason = MISSING, "not generated yet"
        elif path.read_bytes() != data:
            item.status, item.reason = STALE, "differs from what the builder writes now"
        items.append(item)
    if tree.assets.exists():
        generated = [*tree.assets.glob("*.xml"), *(tree.assets / "meshes").rglob("*")]
        for path in sorted(p for p in generated if p.is_file()):
            rel = str(path.relative_to(tree.assets))
            if rel not in fresh:
                items.append(Item("assets", tree.rel(path), STALE, "no longer generated", "seconds"))
    return items


class AssetsStage:
    name = "assets"

    def check(self, tree: Tree) -> list[Item]:
        with tempfile.TemporaryDirectory(prefix="softgrip-assets-") as tmp:
            return _compare(tree, _generate(Path(tmp)))

    def make(self, tree: Tree, items: list[Item]) -> list[Item]:
        with tempfile.TemporaryDirectory(prefix="softgrip-assets-") as tmp:
            fresh = _generate(Path(tmp))
            for rel, data in fresh.items():
                path = tree.assets / rel
                if not path.exists() or path.read_bytes() != data:
                    atomic_write_bytes(path, data)
            for i in items:
                path = tree.root / i.name
                if i.reason == "no longer generated" and path.exists():
                    path.unlink()
            if (tree.assets / "meshes").exists() and not any((tree.assets / "meshes").iterdir()):
                shutil.rmtree(tree.assets / "meshes")
            return _compare(tree, fresh)
