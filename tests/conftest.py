"""Shared test fixtures: where the shared mocap corpus is, and skipping cleanly where it is absent."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

SHARED = Path(os.environ.get("SEGUE_SHARED_MOCAP", Path(__file__).resolve().parents[1].parent / "shared" / "mocap"))
MALFORMED = "rgbd__head_malformed.bvh"


def shared_files(include_odd: bool = True) -> list[Path]:
    """Every BVH file of the shared corpus that must load (the malformed one excluded)."""
    if not SHARED.is_dir():
        return []
    files = sorted(SHARED.glob("*.bvh"))
    if include_odd:
        files += sorted(p for p in (SHARED / "odd").glob("*.bvh") if p.name != MALFORMED)
    return files


def shared(name: str) -> Path:
    """Path of a shared clip (``'odd/…'`` for the odd folder); skips the test if the corpus is absent."""
    path = SHARED / name
    if not path.exists():
        pytest.skip(f"shared mocap corpus not found at {SHARED} (set SEGUE_SHARED_MOCAP)")
    return path


def corpus_params(include_odd: bool = True):
    """``pytest.mark.parametrize`` values over the shared files, or one skipped value if the corpus is absent."""
    files = shared_files(include_odd)
    if not files:
        return [pytest.param(None, marks=pytest.mark.skip(reason=f"shared mocap corpus not found at {SHARED}"))]
    return [pytest.param(p, id=p.name) for p in files]
