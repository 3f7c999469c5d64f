"""``segue info``: the facts of BVH files (joints, frames, fps, duration, channel orders, up axis, height and
units, the body map), as a table or JSON. Without typer, so that :func:`segue.cli.run` answers ``segue info
FILE ...`` at once, the same bytes as the typer command (:func:`segue.cli.commands.info`) prints."""

from __future__ import annotations

import json
from pathlib import Path

from ..character.bodymap import BodyMapError, find_body_map
from ..character.scene import infer_scene
from ..io.bvh import read_bvh
from .output import console


def describe(path: Path, mapping: Path | None = None) -> dict:
    """The facts ``segue info`` shows about one BVH file.

    Parameters
    ----------
    path : Path
        The file.
    mapping : Path, optional
        A body-map file (JSON); its errors are raised, while without one a skeleton without a body map only
        gets ``body_map_error``.

    Returns
    -------
    dict
        Plain JSON values: joints, End Sites, channels, roots, frames, fps, duration (s), rotation orders,
        the scene (up axis, floor, body height, units) and the body map by joint names.
    """
    motion = read_bvh(path)
    skeleton = motion.skeleton
    try:
        body = find_body_map(motion, mapping)
        body_error = None
    except BodyMapError as error:
        if mapping is not None:
            raise
        body, body_error = None, str(error)
    scene = infer_scene(motion, body)
    orders: dict[str, int] = {}
    for j in range(skeleton.num_joints):
        order = skeleton.rotation_order(j) or "none"
        orders[order] = orders.get(order, 0) + 1
    return {
        "file": str(path),
        "joints": skeleton.num_joints,
        "end_sites": skeleton.num_end_sites,
        "channels": skeleton.num_channels,
        "roots": [skeleton.names[r] for r in skeleton.roots],
        "frames": motion.num_frames,
        "fps": motion.fps,
        "duration_s": motion.duration,
        "rotation_orders": orders,
        "scene": scene.as_dict(),
        "body_map": body.named(skeleton) if body else None,
        "body_map_error": body_error,
    }


def show_info(files: list[Path], as_json: bool = False, mapping: Path | None = None) -> None:
    """Print the facts of each file (:func:`describe`): one table each, or JSON (a list for several files).

    Parameters
    ----------
    files : list of Path
        BVH files.
    as_json : bool
        Print JSON instead of tables.
    mapping : Path, optional
        A body-map file (JSON) for every file.
    """
    from rich.table import Table

    facts = [describe(path, mapping) for path in files]
    if as_json:
        print(json.dumps(facts if len(facts) > 1 else facts[0], indent=2))
        return
    for fact in facts:
        scene = fact["scene"]
        table = Table(title=fact["file"], show_header=False, title_justify="left")
        table.add_row("joints", f"{fact['joints']} ({fact['end_sites']} End Sites, {fact['channels']} channels)")
        table.add_row("roots", ", ".join(fact["roots"]))
        table.add_row("frames", f"{fact['frames']} at {fact['fps']:.6g} fps ({fact['duration_s']:.2f} s)")
        table.add_row("rotation orders", ", ".join(f"{o}×{n}" for o, n in fact["rotation_orders"].items()))
        table.add_row("up, facing", f"{scene['up']}, facing {direction_name(scene['forward'])} (frame 0)")
        if fact["body_map"]:
            table.add_row(
                "height",
                f"{scene['height']:.4g} file units ≈ {scene['height_m']:.2f} m (unit guess: {scene['unit']}); "
                f"floor at {scene['floor']:.3g}",
            )
            body = fact["body_map"]
            table.add_row("body map", f"found by {body['method']}")
            for part in ("pelvis", "spine", "neck", "head"):
                value = body[part]
                table.add_row(part, (", ".join(value) or "—") if isinstance(value, list) else str(value))
            for limb in ("left_leg", "right_leg", "left_arm", "right_arm"):
                members = [v for k, v in body[limb].items() if v is not None and k != "girdle"]
                girdle = body[limb]["girdle"]
                table.add_row(limb.replace("_", " "), (f"({girdle}) " if girdle else "") + " → ".join(members))
        else:
            table.add_row("extent", f"{scene['height']:.4g} file units along the up axis (not a body: no unit guess)")
            table.add_row("body map", fact["body_map_error"])
        console().print(table)




def direction_name(vector: list[float]) -> str:
    """``'+Z'`` for a unit direction ``(3,)`` within 18° of an axis, else the rounded vector."""
    axis = max(range(3), key=lambda i: abs(vector[i]))
    if abs(vector[axis]) >= 0.95:
        return ("+" if vector[axis] > 0 else "-") + "XYZ"[axis]
    return "(" + ", ".join(f"{v:.2f}" for v in vector) + ")"
