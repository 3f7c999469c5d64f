"""The ``segue`` command line: a thin typer layer over the Python API.

Conventions for every command: input files first, ``-o OUT`` for the result, frames as 0-based indices of
the input, ``--json`` for machine-readable output. Bad input exits with code 2 and one line on stderr
naming the problem, never a traceback.
"""

from __future__ import annotations

import functools
import json
import sys
import warnings
from pathlib import Path
from typing import Callable, Optional

import typer
from typer.core import TyperCommand
from rich.console import Console
from rich.table import Table

from . import __version__
from .bodymap import BodyMapError, find_body_map
from .bvh import BVHError, read_bvh, write_bvh
from .files import OverwriteError
from .motion import resample
from .scene import infer_scene
from .transition import DEFAULT_METHOD, METHODS
from .transition import inbetween as make_inbetween
from .transition import transition as make_transition

app = typer.Typer(
    name="segue",
    help="Motion transitions with balance control, for motion-capture clips (BVH).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
console = Console()
errors = Console(stderr=True)

#: exceptions that mean "bad input": reported in one line, exit code 2.
USER_ERRORS = (BVHError, BodyMapError, OverwriteError, ValueError, KeyError, FileNotFoundError, IsADirectoryError)


def fail(message: str) -> None:
    """Print one line on stderr and exit with code 2."""
    errors.print(f"segue: error: {message}", markup=False, highlight=False, soft_wrap=True)
    raise typer.Exit(2)


def user_errors(command: Callable) -> Callable:
    """Turn bad-input exceptions into one line on stderr and exit code 2; warnings become one line each."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                return command(*args, **kwargs)
            except USER_ERRORS as error:
                message = error.args[0] if isinstance(error, KeyError) and error.args else str(error)
                fail(message)
            finally:
                for warning in caught:
                    errors.print(f"segue: warning: {warning.message}", markup=False, highlight=False, soft_wrap=True)

    return wrapper


def parse_frames(text: str | None, count: int) -> slice:
    """A frame slice from ``A:B`` or ``A:B:STEP`` (0-based, B exclusive, Python-style negatives allowed)."""
    if text is None:
        return slice(None)
    pieces = text.split(":")
    if not 1 <= len(pieces) <= 3:
        raise ValueError(f"frames {text!r}: expected A:B or A:B:STEP")
    try:
        values = [int(p) if p.strip() else None for p in pieces]
    except ValueError:
        raise ValueError(f"frames {text!r}: expected whole numbers, as in 10:200 or 0:100:5") from None
    if len(values) == 1:
        values = [values[0], None if values[0] is None else values[0] + 1]
    frames = slice(*values)
    start, stop, step = frames.indices(count)
    if step <= 0:
        raise ValueError(f"frames {text!r}: the step must be positive")
    if not len(range(start, stop, step)):
        raise ValueError(f"frames {text!r}: no frames selected (the clip has frames 0 to {count - 1})")
    return frames


def version_callback(value: bool) -> None:
    if value:
        console.print(f"segue {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: Optional[bool] = typer.Option(
        None, "--version", callback=version_callback, is_eager=True, help="Show the version and exit."
    ),
) -> None:
    """segue: motion transitions with balance control."""


def describe(path: Path) -> dict:
    """The facts ``segue info`` shows about one BVH file."""
    motion = read_bvh(path)
    skeleton = motion.skeleton
    try:
        body = find_body_map(skeleton)
        body_error = None
    except BodyMapError as error:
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


@app.command()
@user_errors
def info(
    files: list[Path] = typer.Argument(..., help="BVH files.", exists=False),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """Joints, frames, fps, duration, channel orders, up axis, height and units, and the body map."""
    facts = [describe(path) for path in files]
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
        table.add_row("up axis", scene["up"])
        table.add_row(
            "height", f"{scene['height']:.4g} file units ≈ {scene['height_m']:.2f} m (unit guess: {scene['unit']})"
        )
        if fact["body_map"]:
            body = fact["body_map"]
            for part in ("pelvis", "spine", "neck", "head"):
                value = body[part]
                table.add_row(part, ", ".join(value) if isinstance(value, list) else str(value))
            for limb in ("left_leg", "right_leg", "left_arm", "right_arm"):
                members = [v for k, v in body[limb].items() if v is not None and k != "girdle"]
                girdle = body[limb]["girdle"]
                table.add_row(limb.replace("_", " "), (f"({girdle}) " if girdle else "") + " → ".join(members))
        else:
            table.add_row("body map", fact["body_map_error"])
        console.print(table)


@app.command()
@user_errors
def convert(
    source: Path = typer.Argument(..., help="Input BVH file."),
    output: Path = typer.Option(..., "-o", "--output", help="Output BVH file (never the input)."),
    frames: Optional[str] = typer.Option(None, "--frames", help="Frames to keep, A:B or A:B:STEP (0-based, B excluded)."),
    fps: Optional[float] = typer.Option(None, "--fps", help="Resample to this frame rate."),
    precision: int = typer.Option(6, "--precision", help="Decimals of the channel values."),
) -> None:
    """Trim, resample and rewrite a BVH file (same skeleton and channel layout)."""
    motion = read_bvh(source)
    motion = motion[parse_frames(frames, motion.num_frames)]
    if fps is not None:
        motion = resample(motion, fps)
    write_bvh(motion, output, precision=precision, inputs=(source,))
    console.print(f"wrote {output}: {motion.num_frames} frames at {motion.fps:.6g} fps")


@app.command()
@user_errors
def demo(
    output: Path = typer.Option(Path("segue-demo"), "-o", "--output", help="Folder for the outputs."),
) -> None:
    """Run segue's main job on the bundled clips and write the results into a folder."""
    from .data import bundled

    output.mkdir(parents=True, exist_ok=True)
    for path in bundled():
        fact = describe(path)
        console.print(
            f"{path.name}: {fact['joints']} joints, {fact['frames']} frames at {fact['fps']:.6g} fps, "
            f"up {fact['scene']['up']}, height ≈ {fact['scene']['height_m']:.2f} m"
        )


class _GapPairs(TyperCommand):
    """A command whose ``--gap`` takes two values: ``--gap A B`` is read as ``--gap A --gap B``."""

    def parse_args(self, ctx, args):
        rewritten, k = [], 0
        while k < len(args):
            if args[k] == "--gap" and k + 2 < len(args) and not args[k + 2].startswith("-"):
                rewritten += ["--gap", args[k + 1], "--gap", args[k + 2]]
                k += 3
            else:
                rewritten.append(args[k])
                k += 1
        return super().parse_args(ctx, rewritten)


def _gap_pairs(values: list[int]) -> list[tuple[int, int]]:
    if len(values) % 2:
        raise ValueError("--gap takes two frame numbers: --gap A B")
    return list(zip(values[::2], values[1::2]))


@app.command()
@user_errors
def transition(
    first: Path = typer.Argument(..., help="Clip A (BVH)."),
    second: Path = typer.Argument(..., help="Clip B (BVH), same skeleton as A."),
    output: Path = typer.Option(..., "-o", "--output", help="Output BVH file (never an input)."),
    from_frame: Optional[int] = typer.Option(None, "--from", help="Last frame of A kept (searched if left out)."),
    to_frame: Optional[int] = typer.Option(None, "--to", help="First frame of B kept (searched if left out)."),
    length: Optional[int] = typer.Option(None, "--length", help="New frames between them (from the root speeds if left out)."),
    method: str = typer.Option(DEFAULT_METHOD, "--method", help=f"One of: {', '.join(METHODS)}."),
) -> None:
    """A up to --from, new frames, then B from --to on, B turned and moved to continue from A."""
    result = make_transition(read_bvh(first), read_bvh(second), from_frame, to_frame, length, method)
    write_bvh(result.motion, output, inputs=(first, second))
    cut = result.cut
    console.print(f"cut: A frame {cut.from_frame} -> {cut.length} new frames ({method}) -> B frame {cut.to_frame}")
    if cut.reason != "given":
        console.print(f"why: {cut.reason}")
    console.print(f"wrote {output}: {result.motion.num_frames} frames at {result.motion.fps:.6g} fps, "
                  f"new frames {result.generated.start}-{result.generated.stop - 1}")


@app.command(cls=_GapPairs)
@user_errors
def inbetween(
    source: Path = typer.Argument(..., help="Input BVH file."),
    output: Path = typer.Option(..., "-o", "--output", help="Output BVH file (never the input)."),
    gap: list[int] = typer.Option(..., "--gap", metavar="A B",
                                  help="Regenerate the frames strictly between frames A and B (repeatable)."),
    method: str = typer.Option(DEFAULT_METHOD, "--method", help=f"One of: {', '.join(METHODS)}."),
) -> None:
    """Regenerate the frames inside each gap from the frames around it; the rest is kept exactly."""
    gaps = _gap_pairs(gap)
    result = make_inbetween(read_bvh(source), gaps, method)
    write_bvh(result, output, inputs=(source,))
    console.print(f"wrote {output}: {len(gaps)} gap(s) filled ({method}), {result.num_frames} frames")


def run() -> None:
    """Console entry point."""
    app()


if __name__ == "__main__":
    sys.exit(run())
