"""Saved motion libraries: the search features of method ``match`` (:class:`segue.synthesis.matching.MotionLibrary`)
computed once and kept in a folder.

A saved library is a folder of two files: ``features.npz``, the per-frame arrays of the library (float64, as
:meth:`~segue.synthesis.matching.MotionLibrary.build` made them: a library read back searches and warps exactly
as the one built from the clips), and ``manifest.json``, small and readable: the format, the segue version that
built it, the skeleton (a one-frame BVH text), the frame rate, the scene and facing the features are measured
in, the settings that weighed them, and per source clip its name, frames and, where it is a file, its size and
SHA-256. The manifest is written last: a folder with one is complete.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import zipfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..character.scene import Scene
from ..io.bvh import format_bvh, parse_bvh
from ..io.files import atomic_write, read_json
from ..model.motion import Motion
from ..version import __version__
from .matching import MotionLibrary
from .placement import Facing
from .settings import MatchSettings

#: the two files of a saved library.
FEATURES, MANIFEST = "features.npz", "manifest.json"
#: the layout of the files this version writes and reads.
FORMAT = 1


def is_saved_library(path: str | os.PathLike) -> bool:
    """Whether ``path`` is a folder holding a saved library (its manifest)."""
    return (Path(path) / MANIFEST).is_file()


def file_digest(path: str | os.PathLike) -> str:
    """The SHA-256 of a file's bytes, hexadecimal."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def save_library(library: MotionLibrary, folder: str | os.PathLike) -> Path:
    """Write a library into a folder (made if missing; a saved library there is replaced).

    Parameters
    ----------
    library : MotionLibrary
        A library of at least one frame, built from clips (:meth:`MotionLibrary.build`).
    folder : path-like
        The folder: new, empty, or a saved library.

    Returns
    -------
    Path
        The manifest written.

    Raises
    ------
    ValueError
        For an empty library, or a folder that holds other files (a folder of clips is never written into).
    """
    folder = Path(folder)
    if not len(library):
        raise ValueError(f"{folder}: the motion library has no frames to save")
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"{folder}: a motion library is saved into a folder, not a file")
    others = sorted(p.name for p in folder.iterdir() if p.name not in (FEATURES, MANIFEST)) if folder.is_dir() else []
    if others:
        raise ValueError(f"{folder}: the folder holds other files ({others[0]}, …): save the library into a new one")
    folder.mkdir(parents=True, exist_ok=True)
    conventions = library.conventions
    arrays = {name: getattr(library, name) for name in ("origins", "bounds", "rotations", "translations", "pose",
                                                           "behind", "ahead", "axes", "norms", "ground", "heading",
                                                           "allowed", "feet")}
    with atomic_write(folder / FEATURES, "wb") as handle:
        np.savez(handle, **arrays)
    first = Motion(conventions.skeleton, library.rotations[:1], library.translations[:1], conventions.fps)
    clips = []
    for name, start, stop in zip(library.names, library.bounds[:-1], library.bounds[1:]):
        clip = {"name": name, "frames": int(stop - start)}
        if os.path.isfile(name):
            clip.update(size=os.path.getsize(name), sha256=file_digest(name))
        clips.append(clip)
    facing = conventions.facing
    manifest = {
        "format": FORMAT,
        "segue": __version__,
        "frames": len(library),
        "fps": conventions.fps,
        "skeleton": format_bvh(first),
        "scene": _plain(dataclasses.asdict(conventions.scene)),
        "facing": {"joint": conventions.skeleton.names[facing.joint], "axis": [float(v) for v in facing.axis]},
        "settings": _plain(dataclasses.asdict(conventions.settings)),
        "clips": clips,
    }
    with atomic_write(folder / MANIFEST, encoding="utf-8") as handle:
        handle.write(json.dumps(manifest, indent=1) + "\n")
    return folder / MANIFEST


def build_library(clips: Sequence[Motion], folder: str | os.PathLike, *,
                  settings: MatchSettings = MatchSettings()) -> MotionLibrary:
    """``segue library build``: the library of clips (:meth:`MotionLibrary.build`: the skeleton, frame rate,
    scene and facing of the first clip) saved into ``folder`` (:func:`save_library`).

    Raises
    ------
    ValueError
        Without clips, for a clip of another skeleton, or a folder :func:`save_library` refuses.
    """
    if not clips:
        raise ValueError(f"{folder}: no clips to build the motion library of")
    library = MotionLibrary.build(clips, settings=settings)
    save_library(library, folder)
    return library


def read_manifest(folder: str | os.PathLike) -> dict:
    """The manifest of a saved library (``manifest.json``), checked to be of this version's :data:`FORMAT`.

    Raises
    ------
    ValueError
        Naming the folder, where it holds no manifest or one of another format.
    """
    folder = Path(folder)
    if not is_saved_library(folder):
        raise ValueError(f"{folder}: not a saved motion library (no {MANIFEST}; build one with segue library build)")
    manifest = read_json(folder / MANIFEST, "the motion library's manifest")
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise ValueError(f"{folder}: a motion library of format {manifest.get('format') if isinstance(manifest, dict) else '?'}"
                         f", this segue reads format {FORMAT}: build it again with segue library build")
    return manifest


def load_library(folder: str | os.PathLike) -> MotionLibrary:
    """Read a saved library.

    Parameters
    ----------
    folder : path-like
        A folder :func:`save_library` wrote.

    Returns
    -------
    MotionLibrary
        The library, with the arrays it was saved with.

    Raises
    ------
    ValueError
        Naming the folder, where it is not a saved library of this format or its files are damaged.
    """
    folder = Path(folder)
    manifest = read_manifest(folder)
    try:
        skeleton = parse_bvh(manifest["skeleton"], f"{folder / MANIFEST} (skeleton)").skeleton
        scene = manifest["scene"]
        scene = Scene(**{**scene, "forward": np.asarray(scene["forward"], dtype=float)})
        facing = Facing(skeleton.index(manifest["facing"]["joint"]), np.asarray(manifest["facing"]["axis"], dtype=float),
                        scene)
        settings = MatchSettings(**{**manifest["settings"], "stretch": tuple(manifest["settings"]["stretch"])})
        names = [clip["name"] for clip in manifest["clips"]]
        with np.load(folder / FEATURES) as arrays:
            library = MotionLibrary.restore(skeleton, scene, facing, manifest["fps"], settings, names,
                                            arrays["origins"], arrays["bounds"], {k: arrays[k] for k in arrays.files})
    except (KeyError, TypeError, ValueError, OSError, EOFError, zipfile.BadZipFile) as error:
        raise ValueError(f"{folder}: the saved motion library is damaged ({error!r}): build it again") from None
    if len(library) != manifest["frames"]:
        raise ValueError(f"{folder}: the features hold {len(library)} frames, the manifest says {manifest['frames']}")
    return library


def _plain(value):
    """Numbers, strings, lists and dicts of a dataclass's fields as JSON takes them."""
    if isinstance(value, dict):
        return {key: _plain(item) for key, item in value.items()}
    if isinstance(value, (tuple, list, np.ndarray)):
        return [_plain(item) for item in value]
    if isinstance(value, np.generic):
        return value.item()
    return value
