"""Independent references for the tests: a tiny line-based BVH parser and forward kinematics with scipy.

Nothing here uses segue: the parser reads a file line by line (one keyword per line, as exporters write
them), and forward kinematics composes scipy ``Rotation`` objects joint by joint from the raw channel values.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation


@dataclass
class RawJoint:
    name: str
    parent: int
    offset: np.ndarray
    channels: list[str] = field(default_factory=list)


@dataclass
class RawBVH:
    joints: list[RawJoint]
    end_sites: list[tuple[int, np.ndarray]]  # (parent joint, offset)
    frame_time: float
    values: np.ndarray  # (F, C) channel values as written


def parse_raw(path: str | Path) -> RawBVH:
    """Parse a BVH file line by line: ``ROOT``/``JOINT``/``End`` lines, braces, ``OFFSET``, ``CHANNELS``."""
    lines = Path(path).read_text(encoding="utf-8", errors="replace").splitlines()
    joints: list[RawJoint] = []
    end_sites: list[tuple[int, np.ndarray]] = []
    stack: list[int | None] = []  # joint index per open brace, None for an End Site
    pending: int | None = None
    row = 0
    for row, line in enumerate(lines):
        words = line.split()
        if not words:
            continue
        keyword = words[0].upper()
        if keyword == "MOTION":
            break
        if keyword in ("ROOT", "JOINT"):
            parent = next((j for j in reversed(stack) if j is not None), -1)
            joints.append(RawJoint(line.strip().split(None, 1)[1], parent, np.zeros(3)))
            pending = len(joints) - 1
        elif keyword == "END":
            pending = None
        elif keyword == "{":
            stack.append(pending)
        elif keyword == "}":
            stack.pop()
        elif keyword == "OFFSET":
            offset = np.array([float(v) for v in words[1:4]])
            if stack and stack[-1] is None:
                parent = next(j for j in reversed(stack) if j is not None)
                end_sites.append((parent, offset))
            else:
                joints[stack[-1]].offset = offset
        elif keyword == "CHANNELS":
            joints[stack[-1]].channels = words[2 : 2 + int(words[1])]
    frame_time = 0.0
    start = row + 1
    for start in range(row + 1, len(lines)):
        if lines[start].strip().lower().startswith("frame time"):
            frame_time = float(lines[start].split(":")[1])
            break
    values = np.array([[float(v) for v in line.split()] for line in lines[start + 1 :] if line.strip()])
    return RawBVH(joints, end_sites, frame_time, values.reshape(len(values), -1))


def local_transforms(raw: RawBVH) -> tuple[list[Rotation], np.ndarray]:
    """Per joint, the local rotation of every frame (one scipy Rotation of F frames) and translations ``(F, J, 3)``.

    Local rotation = scipy ``from_euler`` of the joint's rotation channels in their listed order (upper-case
    sequence: intrinsic); local translation = its OFFSET with its position channels in place.
    """
    frames = len(raw.values)
    rotations: list[Rotation] = []
    translations = np.zeros((frames, len(raw.joints), 3))
    column = 0
    for j, joint in enumerate(raw.joints):
        translations[:, j] = joint.offset
        order, angles = "", []
        for channel in joint.channels:
            values = raw.values[:, column]
            column += 1
            if channel.lower().endswith("position"):
                translations[:, j, "xyz".index(channel[0].lower())] = values
            else:
                order += channel[0].upper()
                angles.append(values)
        rotations.append(
            Rotation.from_euler(order, np.stack(angles, axis=-1), degrees=True) if order else Rotation.identity(frames)
        )
    return rotations, translations


def reference_fk(raw: RawBVH) -> tuple[list[Rotation], np.ndarray, np.ndarray]:
    """World rotations (one scipy Rotation of F frames per joint), positions ``(F, J, 3)`` and End Sites ``(F, E, 3)``."""
    local_rot, local_pos = local_transforms(raw)
    world_rot: list[Rotation] = []
    world_pos = np.zeros_like(local_pos)
    for j, joint in enumerate(raw.joints):
        if joint.parent < 0:
            world_rot.append(local_rot[j])
            world_pos[:, j] = local_pos[:, j]
        else:
            parent_r = world_rot[joint.parent]
            world_rot.append(parent_r * local_rot[j])
            world_pos[:, j] = world_pos[:, joint.parent] + parent_r.apply(local_pos[:, j])
    sites = np.zeros((len(raw.values), len(raw.end_sites), 3))
    for e, (parent, offset) in enumerate(raw.end_sites):
        sites[:, e] = world_pos[:, parent] + world_rot[parent].apply(offset)
    return world_rot, world_pos, sites


def sources_table(shared: Path) -> dict[str, dict[str, str]]:
    """The rows of the corpus's SOURCES.md tables, by file name (``'odd/…'`` for the odd folder), by column."""
    rows: dict[str, dict[str, str]] = {}
    header: list[str] = []
    for line in (shared / "SOURCES.md").read_text(encoding="utf-8").splitlines():
        if not line.startswith("|"):
            header = []
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if not header:
            header = cells
        elif not set(cells[0]) <= set("-: "):
            rows[cells[0].strip("`")] = dict(zip(header, cells))
    return rows
