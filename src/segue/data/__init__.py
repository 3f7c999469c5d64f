"""Clips bundled with segue (CMU-derived and GAMES-105; sources and licences in DATA_LICENSES.md)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def bundled() -> list[Path]:
    """Paths of the bundled BVH clips, sorted by name."""
    folder = resources.files(__name__)
    return sorted(Path(str(item)) for item in folder.iterdir() if item.name.endswith(".bvh"))


def bundled_path(name: str) -> Path:
    """Path of one bundled clip, by file name with or without ``.bvh`` (e.g. ``'games105__walk60'``)."""
    wanted = name if name.endswith(".bvh") else f"{name}.bvh"
    for path in bundled():
        if path.name == wanted:
            return path
    raise FileNotFoundError(f"no bundled clip {name!r} (have: {', '.join(p.stem for p in bundled())})")
