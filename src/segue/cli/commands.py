"""The ``segue`` command line: a thin typer layer over the Python API.

Conventions for every command: input files first, ``-o OUT`` for the result, frames as 0-based indices of
the input, ``--json`` for machine-readable output. Bad input exits with code 2 and one line on stderr
naming the problem, never a traceback.
"""

from __future__ import annotations

import json
import warnings
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator, Optional

import typer
from typer.core import TyperCommand

from ..balance.settings import BalanceSettings
from ..feet.settings import PlantSettings
from ..io.bvh import read_bvh, write_bvh
from ..io.files import check_not_input
from ..synthesis.checks import (DEFAULT_BALANCE, DEFAULT_BALANCE_TARGET, DEFAULT_INBETWEEN_METHOD, DEFAULT_METHOD,
                                METHODS)
from ..synthesis.settings import BlendSettings
from ..version import __version__
from .info import show_info
from .jobs import (balance_clip, clean_up, convert_clip, measure_clip, motion_library, parse_frames, report_text,
                   support_option, support_points_of, transition_clips)
from .output import console, errors, fail, print_line, user_errors

app = typer.Typer(
    name="segue",
    help="Motion transitions with balance control, for motion-capture clips (BVH).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def version_callback(value: bool) -> None:
    """``--version``: print ``segue <version>`` and exit."""
    if value:
        typer.echo(f"segue {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: Optional[bool] = typer.Option(
        None, "--version", callback=version_callback, is_eager=True, help="Show the version and exit."
    ),
) -> None:
    """segue: motion transitions with balance control."""


@app.command()
@user_errors
def info(
    files: list[Path] = typer.Argument(..., help="BVH files.", exists=False),
    as_json: bool = typer.Option(False, "--json", help="Print JSON."),
    mapping: Optional[Path] = typer.Option(
        None, "--map", help="Body-map file (JSON) naming the joints the name rules and geometry get wrong."
    ),
) -> None:
    """Joints, frames, fps, duration, channel orders, up axis, height and units, and the body map."""
    show_info(files, as_json, mapping)


@app.command()
@user_errors
def convert(
    source: Path = typer.Argument(..., help="Input BVH file."),
    output: Path = typer.Option(..., "-o", "--output", help="Output BVH file (never the input)."),
    frames: Optional[str] = typer.Option(
        None, "--frames", help="Frames to keep, START:STOP or START:STOP:STEP (0-based, STOP excluded)."
    ),
    fps: Optional[float] = typer.Option(None, "--fps", help="Resample to this frame rate."),
    precision: int = typer.Option(6, "--precision", help="Decimals of the channel values."),
) -> None:
    """Trim, resample and rewrite a BVH file (same skeleton and channel layout)."""
    motion = convert_clip(read_bvh(source), frames=frames, fps=fps)
    write_bvh(motion, output, precision=precision, inputs=(source,))
    console().print(f"wrote {output}: {motion.num_frames} frames at {motion.fps:.6g} fps", soft_wrap=True)


def parse_size(text: str | None) -> tuple[int, int] | None:
    """An image size ``(width, height)`` in pixels from ``WxH``, e.g. ``1280x720`` (None for None).

    Raises
    ------
    ValueError
        For text of another form or a size that is not positive.
    """
    if text is None:
        return None
    pieces = text.lower().split("x")
    try:
        width, height = (int(p) for p in pieces)
    except ValueError:
        raise ValueError(f"size {text!r}: expected WIDTHxHEIGHT in pixels, as in 1280x720") from None
    if width <= 0 or height <= 0:
        raise ValueError(f"size {text!r}: width and height must be positive")
    return width, height


@contextmanager
def progress_bar(description: str, quiet: bool = False) -> Iterator[Optional[Callable[[int, int], None]]]:
    """A rich progress bar on stderr, shown from the first update and gone when done.

    Parameters
    ----------
    description : str
        The text before the bar.
    quiet : bool
        Show nothing.

    Yields
    ------
    callable or None
        ``progress(done, total)``; None when ``quiet`` or when stderr is not a terminal.
    """
    if quiet or not errors().is_terminal:
        yield None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    columns = (TextColumn(description), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn())
    bar = Progress(*columns, console=errors(), transient=True)
    task = bar.add_task(description, total=None)

    def update(done: int, total: int) -> None:
        if not bar.live.is_started:
            bar.start()
        bar.update(task, completed=done, total=total)

    try:
        yield update
    finally:
        if bar.live.is_started:
            bar.stop()


def read_inputs(files: list[Path], frames: Optional[str] = None, overlays: list[Path] = ()) -> tuple:
    """BVH files, a frame selection and overlay files, read for a command.

    Parameters
    ----------
    files : list of Path
        BVH files.
    frames : str, optional
        ``--frames`` (:func:`parse_frames`), against the first motion.
    overlays : list of Path
        One ``.npz`` overlay file per motion, in order, or none.

    Returns
    -------
    tuple
        ``({name: Motion}, slice or None, {name: Overlays} or None)``: motions named by file stem (by path
        where stems repeat).

    Raises
    ------
    ValueError
        When a file is given twice or the overlay files do not match the motions.
    """
    from ..render import load_overlays

    stems = [path.stem for path in files]
    names = [stem if stems.count(stem) == 1 else str(path) for stem, path in zip(stems, files)]
    if len(set(names)) != len(names):
        raise ValueError("the same file is given twice")
    motions = {name: read_bvh(path) for name, path in zip(names, files)}
    chosen = parse_frames(frames, motions[names[0]].num_frames) if frames else None
    if overlays and len(overlays) != len(names):
        raise ValueError(f"{len(overlays)} --overlays files for {len(names)} motions: give one per motion, in order")
    loaded = {name: load_overlays(path) for name, path in zip(names, overlays)} if overlays else None
    return motions, chosen, loaded


OVERLAYS_HELP = (
    "Overlays .npz per input file, in order (arrays com (F,3), support (F,V,3), contacts (F,P), contact_points (P,))."
)


BALANCE_HELP = (f"Balance the new frames (default: {'on' if DEFAULT_BALANCE else 'off'} where the skeleton has "
                "legs); --no-balance keeps them as the method and the support feet made them.")
BALANCE_TARGET_HELP = ("Balance target: zmp (dynamic balance: the body follows a COM path planned for a ZMP "
                       "reference over the support feet) or com (static balance: balance poses at key frames).")


SUPPORT_POINTS_HELP = ("JSON file of extra support points for the balance (a seat, a hand on a table), as "
                       "segue.balance.support.read_support_points reads it.")


REPORT_HELP = "Write an HTML report (index.html, report.json) into this folder."


QUIET_HELP = "Print nothing but warnings and errors (on stderr)."


#: options the edit commands (transition, inbetween, balance, cleanup) share.
REPORT_OPTION = typer.Option(None, "--report", help=REPORT_HELP)


QUIET_OPTION = typer.Option(False, "--quiet", "-q", help=QUIET_HELP)


#: the transition's and the in-betweening's blend time (:class:`segue.synthesis.settings.BlendSettings`).
BLEND_TIME_OPTION = typer.Option(
    None, "--blend-time", help="Seconds over which inertialize (and match's warp) decays a seam's velocity offset "
    f"(default {BlendSettings().blend_time:g}).")


def _blend_time(seconds: float | None) -> float:
    """The blend time a command used: ``--blend-time``, else the default of :class:`BlendSettings`."""
    return BlendSettings().blend_time if seconds is None else seconds


def _given(path: Path | None, absent: str) -> str:
    """A file option for a report's settings: the path, or what stands in for it when left out."""
    return str(path) if path is not None else absent


def _edit_report(write: Callable[..., Path], folder: Path, quiet: bool, *args, **kwargs) -> Path:
    """``write(folder, *args, **kwargs)``, one of the report writers of :mod:`segue.render.edit_report`, with a
    progress bar; returns the page."""
    with progress_bar(f"writing {folder}", quiet) as progress:
        return write(folder, *args, progress=progress, **kwargs)


def _check_report(report: Path | None, inputs: tuple[Path, ...]) -> None:
    """Refuse a report folder that is an input file (before any work is done)."""
    if report is not None and report.exists() and not report.is_dir():
        raise ValueError(f"{report}: the report goes into a folder, not a file")
    if report is not None:
        check_not_input(report / "index.html", inputs)


def say(quiet: bool, text: str) -> None:
    """Print one plain line unless ``quiet``."""
    if not quiet:
        print_line(text)


@app.command("render")
@user_errors
def render_command(
    files: list[Path] = typer.Argument(..., help="BVH files: one row of a strip or one panel of an animation each."),
    output: Path = typer.Option(..., "-o", "--output", help="Output: .png (strip of poses), .gif or .mp4 (animation)."),
    frames: Optional[str] = typer.Option(
        None,
        "--frames",
        help="Frames START:STOP[:STEP] (0-based, STOP excluded). A strip shows --poses poses spread over "
        "START:STOP, or every STEP-th frame when STEP is given; an animation plays every frame near 30 fps.",
    ),
    size: Optional[str] = typer.Option(None, "--size", help="Image size WxH in pixels (MP4: even numbers)."),
    overlay: bool = typer.Option(False, "--overlay", help="Strip: poses overlaid, fading. Animation: a fading trail."),
    layout: str = typer.Option("auto", "--layout", help="Strip layout: auto, spread, path or overlay."),
    view: str = typer.Option("side", "--view", help="Camera: side or three-quarter."),
    poses: int = typer.Option(8, "--poses", help="Poses of a strip (spread over --frames when it has no STEP)."),
    overlays: list[Path] = typer.Option([], "--overlays", help=OVERLAYS_HELP),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Print nothing but errors."),
) -> None:
    """Draw motions as a paper-style strip of poses (PNG) or an animation (GIF, MP4), side by side."""
    from ..render import Animation, render

    motions, chosen, loaded = read_inputs(files, frames, overlays)
    with progress_bar(f"rendering {output.name}", quiet) as progress:
        drawn = render(motions, output, frames=chosen, view=view, size=parse_size(size), overlay=overlay,
                       layout=layout, poses=poses, overlays=loaded, inputs=files, progress=progress)
    if not quiet:
        width, height = drawn.figure.canvas.get_width_height()
        animated = isinstance(drawn, Animation)
        what = f"{len(drawn)} frames at {drawn.fps:.4g} fps" if animated else f"{len(drawn.frames[0])} poses"
        console().print(
            f"wrote {output}: {what}, {width}x{height}", highlight=False, markup=False, emoji=False, soft_wrap=True
        )


@app.command()
@user_errors
def report(
    files: list[Path] = typer.Argument(..., help="BVH files, e.g. the original then the result."),
    output: Path = typer.Option(..., "-o", "--output", help="Output folder (index.html and report.json)."),
    title: Optional[str] = typer.Option(None, "--title", help="Page title (default: the file names)."),
    frames: Optional[str] = typer.Option(None, "--frames", help="Strip frames START:STOP:STEP (default 8 poses)."),
    overlays: list[Path] = typer.Option([], "--overlays", help=OVERLAYS_HELP),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Print nothing but errors."),
) -> None:
    """Write a self-contained HTML report of motions: facts, foot heights, strips and a player."""
    from ..render import foot_height_plots, write_report

    motions, chosen, loaded = read_inputs(files, frames, overlays)
    plots = foot_height_plots(motions, loaded)
    settings = {"files": [str(f) for f in files]}
    with progress_bar(f"writing {output}", quiet) as progress:
        page = write_report(output, title or " vs ".join(motions), motions, settings=settings, plots=plots,
                            overlays=loaded, strip_frames=chosen, inputs=files, progress=progress)
    if not quiet:
        console().print(f"wrote {page}", highlight=False, markup=False, emoji=False, soft_wrap=True)


@app.command()
@user_errors
def view(
    files: list[Path] = typer.Argument(..., help="BVH files to show together."),
    overlays: list[Path] = typer.Option([], "--overlays", help=OVERLAYS_HELP),
    host: str = typer.Option("127.0.0.1", "--host", help="Address to serve on (127.0.0.1: this machine only)."),
    port: int = typer.Option(8080, "--port", help="Port (taken: the next free one; 0: any free port)."),
) -> None:
    """Serve an interactive 3D viewer in the browser (needs the viewer extra, viser); Ctrl-C stops it."""
    try:
        from ..render.viewer import Viewer
    except ImportError as error:
        fail(str(error))
    motions, _, loaded = read_inputs(files, overlays=overlays)
    try:
        viewer = Viewer(motions, loaded, host=host, port=port)
    except ImportError as error:
        fail(str(error))
    viewer.serve_forever(ready=lambda: console().print(
        f"segue viewer at {viewer.url} (Ctrl-C stops it)", highlight=False, markup=False, soft_wrap=True))


@app.command("balance")
@user_errors
def balance_command(
    source: Path = typer.Argument(..., help="Input BVH file."),
    output: Path = typer.Option(..., "-o", "--output", help="Output BVH file (never the input)."),
    frames: Optional[str] = typer.Option(
        None, "--frames", help="Window to balance, A:B (0-based, B excluded); it joins the rest unchanged. Default: all."
    ),
    support_points: Optional[Path] = typer.Option(
        None, "--support-points", help="JSON file of extra support points (a hand on a table, a seat)."
    ),
    key_frames: Optional[str] = typer.Option(
        None, "--key-frames", help="Frames to balance besides the automatic ones, comma-separated (0-based)."
    ),
    target: str = typer.Option("com", "--balance", help="com (static balance) or zmp (dynamic balance)."),
    contacts_file: Optional[Path] = typer.Option(
        None, "--contacts", help="Foot contacts file (JSON or CSV, as segue contacts writes); detected when left out."
    ),
    limits_file: Optional[Path] = typer.Option(
        None, "--limits", help="Joint limits JSON file; default: the clip's own ranges widened by 10 degrees."
    ),
    term: str = typer.Option("distance", "--term", help="distance (outside the polygon shrunk by a margin) or area (the paper's)."),
    max_keys: Optional[int] = typer.Option(None, "--max-keys", help="Most automatic key frames (default: no cap)."),
    arms: bool = typer.Option(False, "--arms", help="Let the arms move as well as the root, spine and legs."),
    jerk_tolerance: float = typer.Option(
        BalanceSettings().jerk_tolerance, "--jerk-tolerance",
        help="A pass is kept only if it raises the window's mean jerk by at most this fraction."),
    as_json: bool = typer.Option(False, "--json", help="Print the report as JSON."),
    report_dir: Optional[Path] = REPORT_OPTION,
    quiet: bool = QUIET_OPTION,
) -> None:
    """Balance a clip: at key frames move the COM (or ZMP) into the support polygon, spread the change smoothly."""
    check_not_input(output, (source,))
    _check_report(report_dir, (source, output))
    done = balance_clip(read_bvh(source), frames=frames, support_points=support_points, key_frames=key_frames,
                        target=target, contacts_file=contacts_file, limits_file=limits_file, term=term,
                        max_keys=max_keys, arms=arms, jerk_tolerance=jerk_tolerance)
    motion, report, contacts, model, points = done.source, done.report, done.contacts, done.model, done.points
    start, stop = done.window
    write_bvh(report.motion, output, inputs=(source,))
    if report_dir is not None:
        shown = {"input": str(source), "frames": f"{start}:{stop}", "balance target": target, "term": term,
                 "key frames given": key_frames or "none", "max keys": max_keys or "no cap", "arms": arms,
                 "jerk tolerance": jerk_tolerance, "contacts": _given(contacts_file, "detected"),
                 "limits": _given(limits_file, "data (the clip's ranges widened by 10°)"),
                 "support points": _given(support_points, "none")}
        from ..render.edit_report import write_edit_report

        page = _edit_report(write_edit_report, report_dir, quiet or as_json, f"Balance {source.name}",
                            {"original": motion, "result": report.motion}, contacts, character=model.character,
                            windows=[(start, stop - 1)], balance=[report], support_points=points, settings=shown,
                            inputs=(source, output))
    if as_json:
        print(json.dumps(report.summary(), indent=2))
        return
    say_balance_window(report, output, quiet)
    if report_dir is not None:
        say(quiet, f"wrote {page}")


def say_balance_window(report, output: Path, quiet: bool) -> None:
    """What ``segue balance`` prints: the window and its key frames, the COM and the ZMP outside the support
    polygon before -> after (share of the supported frames, mean distance in cm for a 1.7 m person), and the
    frames skipped with why.

    Parameters
    ----------
    report : BalanceReport
        What :func:`segue.balance.window.balance_window` did.
    output : Path
        The file written.
    quiet : bool
        Print nothing.
    """
    from ..character.scene import REFERENCE_HEIGHT_M

    moved = sum(result.accepted for result in report.results)
    say(quiet, f"wrote {output}: frames {report.start}..{report.stop} balanced at {len(report.key_frames)} key "
               f"frames ({moved} moved)")
    cm = 100 * REFERENCE_HEIGHT_M
    for name in ("com", "zmp"):
        before, after = report.before[name], report.after[name]
        say(quiet,
            f"  {name.upper()} outside the support polygon: {before['share_outside']:.0%} -> "
            f"{after['share_outside']:.0%} of {before['frames']} supported frames, mean "
            f"{before['mean_outside'] * cm:.1f} -> {after['mean_outside'] * cm:.1f} cm "
            f"(for a {REFERENCE_HEIGHT_M:g} m person)")
    for frame, reason in report.skipped:
        say(quiet, f"  frame {frame}: {reason}")
    for channel, frames in report.limited.items():
        say(quiet, f"  joint limit of {channel} stops the balance at key frames {', '.join(map(str, frames))}")


@app.command()
@user_errors
def demo(
    output: Path = typer.Option(Path("segue-demo"), "-o", "--output", help="Folder for the outputs."),
    quiet: bool = QUIET_OPTION,
) -> None:
    """Run segue's main job on the bundled clips (GAMES-105 walk -> idle, support feet and dynamic balance)
    and write the BVH, the report and a GIF into a folder."""
    from ..character.scene import REFERENCE_HEIGHT_M
    from ..metrics.settings import MeasureSettings
    from .demo import BALANCE_TARGET, CLIPS, run_demo

    if output.exists() and not output.is_dir():
        raise ValueError(f"{output}: expected a folder for the demo's outputs")
    with progress_bar("segue demo", quiet) as progress:
        made = run_demo(output, None if progress is None else lambda step, done, total: progress(done, total))
    result, cut = made.result, made.result.cut
    say(quiet, f"transition {CLIPS[0]} -> {CLIPS[1]}: A frame {cut.from_frame} -> {cut.length} new frames "
               f"({result.method}, support feet held by the limb IK, balanced) -> B frame {cut.to_frame}")
    for what, path in made.files.items():
        say(quiet, f"wrote {path} ({what})")
    tolerance = MeasureSettings().balance_tolerance
    for name, report in made.metrics.items():
        skate = report["foot_skate"]["all"]
        jumps = ", ".join(f"{jump['per_s_cm']:.1f} cm/s (ratio {jump['ratio']:.1f})"
                          for jump in (entry["velocity_jump"] for entry in report["seams"].values()))
        target = report["balance"][BALANCE_TARGET]
        say(quiet, f"{name}: foot skate {skate['mean_per_s_cm']:.2f} cm/s during contacts; velocity jumps at the seams "
                   f"{jumps}; {BALANCE_TARGET.upper()} more than {100 * tolerance:g} % of the body height (the "
                   f"measure's validated tolerance) outside the support polygon on {target['beyond'][f'{tolerance:g}']:.0%} "
                   f"of the supported frames, outside at all on {target['share_outside']:.0%} (by "
                   f"{target['mean_outside_cm']:.1f} cm on average where outside)")
    from ..balance.report import balance_summary

    cm = 100 * REFERENCE_HEIGHT_M
    say(quiet, f"new frames, {balance_summary([result.balance], cm)}")
    moved = [(frame, r) for frame, r in zip(result.balance.key_frames, result.balance.results) if r.accepted]
    if moved:
        say(quiet, "  balance poses at frames " + ", ".join(
            f"{frame} ({_side_of_edge(r.distance_before * cm)} -> {_side_of_edge(r.distance_after * cm)})"
            for frame, r in moved) + f": the {BALANCE_TARGET.upper()} brought over the support polygon, the "
            "displacement spread over the new frames, the support feet put back by the leg IK")
    say(quiet, f"ratio: a seam's velocity jump over the typical change nearby, or over {MeasureSettings().seam_velocity_floor * cm:.1f} "
               "cm/s if that is larger (about 1: no pop)")
    say(quiet, f"lengths for a {REFERENCE_HEIGHT_M:g} m person; open {made.files['report']} in a browser")


def _side_of_edge(distance_cm: float) -> str:
    """A signed distance to the support polygon's edge (cm, positive outside) in words."""
    return f"{distance_cm:.1f} cm outside" if distance_cm > 0 else f"{-distance_cm:.1f} cm inside"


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


def _flatten(data: dict, prefix: str = "") -> list[tuple[str, object]]:
    """``[("a.b", value), ...]`` of a nested dict, for tables."""
    rows: list[tuple[str, object]] = []
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            rows += _flatten(value, name + ".")
        else:
            rows.append((name, value))
    return rows


def print_report(report: dict, title: str) -> None:
    """Print a report of named sections (``{section: {key: value}}``, nested keys flattened to ``a.b``) as one
    table per section, under ``title``."""
    from rich.table import Table

    console().print(title, markup=False, highlight=False)
    for section, values in report.items():
        table = Table(title=section, show_header=False, title_justify="left")
        for key, value in _flatten(values):
            table.add_row(key, f"{value:.6g}" if isinstance(value, float) else str(value))
        if not values:
            table.add_row("(nothing to report)", "")
        console().print(table)


STEPS_HELP = ("Plan footsteps where the body travels over the new frames and the method blended (a matched "
              "segment keeps its own); --no-steps holds only the sources' contacts.")


@app.command()
@user_errors
def transition(
    first: Path = typer.Argument(..., help="Clip A (BVH)."),
    second: Path = typer.Argument(..., help="Clip B (BVH), same skeleton as A."),
    output: Path = typer.Option(..., "-o", "--output", help="Output BVH file (never an input)."),
    from_frame: Optional[int] = typer.Option(None, "--from", help="Last frame of A kept (searched if left out)."),
    to_frame: Optional[int] = typer.Option(None, "--to", help="First frame of B kept (searched if left out)."),
    length: Optional[int] = typer.Option(
        None, "--length", help="New frames between them (from the root speeds if left out)."),
    method: str = typer.Option(DEFAULT_METHOD, "--method", help=f"One of: {', '.join(METHODS)}."),
    support: Optional[str] = typer.Option(
        None, "--support", help="Support feet over the frames of the transition, 0 (last of A) to length + 1 "
        "(first of B), inclusive: left:0-12,right:8-30. Default: the sources' contacts carried through the "
        "blend; 'none' to leave the feet as the method makes them."),
    steps: bool = typer.Option(True, "--steps/--no-steps", help=STEPS_HELP),
    balance: Optional[bool] = typer.Option(None, "--balance/--no-balance", show_default=False, help=BALANCE_HELP),
    balance_target: str = typer.Option(DEFAULT_BALANCE_TARGET, "--balance-target", help=BALANCE_TARGET_HELP),
    support_points: Optional[Path] = typer.Option(None, "--support-points",
                                                  help=SUPPORT_POINTS_HELP + " Frames of the output."),
    blend_time: Optional[float] = BLEND_TIME_OPTION,
    report: Optional[Path] = REPORT_OPTION,
    quiet: bool = QUIET_OPTION,
    library: list[Path] = typer.Option(
        [], "--library", help="Motion library searched by --method match besides A and B: a saved library (segue "
        "library build), or clips of the same skeleton, BVH files or folders of them (repeatable)."),
) -> None:
    """A up to --from, new frames, then B from --to on, B turned and moved to continue from A."""
    from ..character.scene import REFERENCE_HEIGHT_M

    check_not_input(output, (first, second))
    _check_report(report, (first, second, output))
    made = transition_clips(read_bvh(first), read_bvh(second), from_frame=from_frame, to_frame=to_frame,
                            length=length, method=method, support=support, steps=steps, balance=balance,
                            balance_target=balance_target, support_points=support_points, blend_time=blend_time,
                            library=library)
    result, points = made.result, made.points
    write_bvh(result.motion, output, inputs=(first, second))
    cut = result.cut
    say(quiet, f"cut: A frame {cut.from_frame} -> {cut.length} new frames ({method}) -> B frame {cut.to_frame}")
    if cut.reason != "given":
        say(quiet, f"why: {cut.reason}")
    say(quiet, f"wrote {output}: {result.motion.num_frames} frames at {result.motion.fps:.6g} fps, "
               f"new frames {result.generated.start}-{result.generated.stop - 1}")
    if result.balance is not None:
        from ..balance.report import balance_summary

        say(quiet, balance_summary([result.balance], 100 * REFERENCE_HEIGHT_M))
    if report is not None:
        from ..render.edit_report import write_transition_report

        settings = {"A": str(first), "B": str(second), "from": cut.from_frame, "to": cut.to_frame,
                    "length": cut.length, "cut": cut.reason, "method": method, "support": support or "from the sources",
                    "steps": steps, "balance": result.balance is not None, "balance target": balance_target,
                    "blend time (s)": _blend_time(blend_time),
                    "support points": _given(support_points, "none")}
        page = _edit_report(write_transition_report, report, quiet, f"Transition {first.name} → {second.name}",
                            result, support_points=points, settings=settings, inputs=(first, second, output))
        say(quiet, f"wrote {page}")


@app.command(cls=_GapPairs)
@user_errors
def inbetween(
    source: Path = typer.Argument(..., help="Input BVH file."),
    output: Path = typer.Option(..., "-o", "--output", help="Output BVH file (never the input)."),
    gap: list[int] = typer.Option(..., "--gap", metavar="A B",
                                  help="Regenerate the frames strictly between frames A and B (repeatable)."),
    method: str = typer.Option(DEFAULT_INBETWEEN_METHOD, "--method", help=f"One of: {', '.join(METHODS)}."),
    support: Optional[str] = typer.Option(
        None, "--support", help="Support feet, frames of the clip inside the gaps, inclusive: left:41-55,"
        "right:60-70. Default: the sources' contacts carried through the blend; 'none' to leave the feet as "
        "the method makes them."),
    steps: bool = typer.Option(True, "--steps/--no-steps", help=STEPS_HELP),
    balance: Optional[bool] = typer.Option(None, "--balance/--no-balance", show_default=False, help=BALANCE_HELP),
    balance_target: str = typer.Option(DEFAULT_BALANCE_TARGET, "--balance-target", help=BALANCE_TARGET_HELP),
    support_points: Optional[Path] = typer.Option(None, "--support-points", help=SUPPORT_POINTS_HELP),
    blend_time: Optional[float] = BLEND_TIME_OPTION,
    report: Optional[Path] = REPORT_OPTION,
    quiet: bool = QUIET_OPTION,
    library: list[Path] = typer.Option(
        [], "--library", help="Motion library searched by --method match besides the clip itself: a saved library "
        "(segue library build), or clips of the same skeleton, BVH files or folders of them (repeatable)."),
) -> None:
    """Regenerate the frames inside each gap from the frames around it; the rest is kept exactly."""
    from ..character.scene import REFERENCE_HEIGHT_M
    from ..synthesis.inbetween import inbetween_result
    from ..synthesis.matching import GapMatcher, MatchFallback

    check_not_input(output, (source,))
    _check_report(report, (source, output))
    gaps = _gap_pairs(gap)
    points = support_points_of(support_points)
    motion = read_bvh(source)
    clips = motion_library(library, motion)
    if method == "match":
        clips = GapMatcher.for_inbetween(motion, gaps, clips, blend_time=blend_time)  # records what filled each gap
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MatchFallback)  # said below, with the matches
        result = inbetween_result(motion, gaps, method, support_option(support), steps=steps, balance=balance,
                                  balance_target=balance_target, support_points=points, blend_time=blend_time,
                                  library=clips)
    for fill in getattr(clips, "fills", ()):
        say(quiet, fill.reason)
    write_bvh(result.motion, output, inputs=(source,))
    say(quiet, f"wrote {output}: {len(gaps)} gap(s) filled ({method}), {result.motion.num_frames} frames")
    if result.balance:
        from ..balance.report import balance_summary

        say(quiet, balance_summary(result.balance, 100 * REFERENCE_HEIGHT_M))
    if report is not None:
        from ..render.edit_report import write_inbetween_report

        settings = {"input": str(source), "gaps": [f"{a}-{b}" for a, b in result.gaps], "method": method,
                    "support": support or "from the sources", "steps": steps, "balance": bool(result.balance),
                    "balance target": balance_target, "blend time (s)": _blend_time(blend_time),
                    "support points": _given(support_points, "none")}
        page = _edit_report(write_inbetween_report, report, quiet, f"In-betweening {source.name}", motion, result,
                            support_points=points, settings=settings, inputs=(source, output))
        say(quiet, f"wrote {page}")


@app.command()
@user_errors
def contacts(
    source: Path = typer.Argument(..., help="Input BVH file."),
    output: Optional[Path] = typer.Option(
        None, "-o", "--output", help="Write the contacts (.json intervals or .csv rows)."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print the contacts as JSON."),
) -> None:
    """Detect foot contacts (heel and toe of each foot); the file can be edited and given to cleanup/metrics."""
    from ..feet.detection import detect_contacts
    from ..io.contact_files import write_contacts

    motion = read_bvh(source)
    found = detect_contacts(motion)
    if output is not None:
        write_contacts(found, output, inputs=(source,))
    if as_json:
        print(json.dumps(found.as_dict()))
    elif output is None:
        for name, spans in found.intervals().items():
            console().print(f"{name}: " + (", ".join(f"{a}:{b}" for a, b in spans) or "none"))
    else:
        console().print(f"wrote {output}")


@app.command()
@user_errors
def metrics(
    source: Path = typer.Argument(..., help="Input BVH file."),
    as_json: bool = typer.Option(False, "--json", help="Print every value as JSON."),
    every: bool = typer.Option(False, "--all", help="Print every value, one table per section."),
    seam: list[int] = typer.Option([], "--seam", help="A seam frame (the first frame after a cut); repeatable."),
    contacts_file: Optional[Path] = typer.Option(
        None, "--contacts", help="Contacts file (JSON or CSV) instead of detection."
    ),
    support_points: Optional[Path] = typer.Option(None, "--support-points", help=SUPPORT_POINTS_HELP),
) -> None:
    """Foot skate, skating ratio, ground penetration and floating, jerk, seam jumps, bone-length drift and
    balance (COM and ZMP against the support polygon) of a clip: the key metrics, or every value with --all or
    --json."""
    report = measure_clip(read_bvh(source), seam=seam, contacts_file=contacts_file, support_points=support_points)
    if as_json:
        print(report_text(report), end="")
    elif every:
        print_report(report, str(source))
    else:
        print_key_metrics(report, str(source))


def print_key_metrics(report: dict, title: str) -> None:
    """The key metrics of a report (:func:`segue.metrics.summary.key_metric_rows`) as one table: metric, value
    and unit (shares in per cent)."""
    from rich.table import Table

    from ..character.scene import REFERENCE_HEIGHT_M
    from ..metrics.summary import RATIO, SHARE, key_metric_rows

    table = Table(title=title, title_justify="left", caption_justify="left",
                  caption=f"lengths for a {REFERENCE_HEIGHT_M:g} m person; every value: --all or --json")
    table.add_column("metric")
    table.add_column("value", justify="right")
    table.add_column("unit")
    for row in key_metric_rows(report):
        value, unit = (100 * row.value, "%") if row.unit == SHARE else (row.value, "" if row.unit == RATIO else row.unit)
        table.add_row(row.label, f"{value:,.0f}" if abs(value) >= 1000 else f"{value:.3g}", unit)
    console().print(table)


@app.command()
@user_errors
def cleanup(
    source: Path = typer.Argument(..., help="Input BVH file."),
    output: Path = typer.Option(..., "-o", "--output", help="Output BVH file (never the input)."),
    contacts_file: Optional[Path] = typer.Option(
        None, "--contacts", help="Contacts file (JSON or CSV, see `segue contacts`) instead of detection."
    ),
    report_json: Optional[Path] = typer.Option(None, "--report-json", help="Write metrics before and after (JSON)."),
    blend: float = typer.Option(PlantSettings().blend_seconds, "--blend", help="Seconds over which corrections fade in and out."),
    report_dir: Optional[Path] = REPORT_OPTION,
    quiet: bool = QUIET_OPTION,
) -> None:
    """Remove foot skate: each contact holds its foot still on the ground and lets it go in the air; the legs
    are solved with the limb IK."""
    from ..io.files import atomic_write

    check_not_input(output, (source,))
    if report_json is not None:
        check_not_input(report_json, (source, output))
    _check_report(report_dir, (source, output))
    done = clean_up(read_bvh(source), contacts_file=contacts_file, blend=blend)
    motion, cleaned, found, character, report = done.source, done.result, done.contacts, done.character, done.report
    write_bvh(cleaned, output, inputs=(source,))
    if report_json is not None:
        with atomic_write(report_json, inputs=(source, output)) as handle:
            handle.write(json.dumps(report, indent=2) + "\n")
    skate = [report[when]["foot_skate"]["all"] for when in ("before", "after")]
    resting = [report[when]["foot_skate"]["resting"] for when in ("before", "after")]
    skating = [report[when]["skating"]["ratio"] for when in ("before", "after")]
    say(quiet,
        f"wrote {output}: foot skate of resting contact points {resting[0]['mean_cm']:.3g} → "
        f"{resting[1]['mean_cm']:.3g} cm per frame (mean, 1.7 m person), during contacts {skate[0]['mean_cm']:.3g} "
        f"→ {skate[1]['mean_cm']:.3g}; skating ratio {skating[0]:.3f} → {skating[1]:.3f}")
    if report_dir is not None:
        settings = {"input": str(source), "contacts": _given(contacts_file, "detected"), "blend (s)": blend}
        from ..render.edit_report import write_edit_report

        page = _edit_report(write_edit_report, report_dir, quiet, f"Footskate cleanup {source.name}",
                            {"original": motion, "result": cleaned}, found, character=character,
                            settings=settings, inputs=(source, output))
        say(quiet, f"wrote {page}")

batch_app = typer.Typer(name="batch", no_args_is_help=True, help="One command over many files, on a dask.distributed "
                        "cluster: a local one by default (docs/batch.md).")
app.add_typer(batch_app)

BATCH_INPUTS = typer.Argument(..., help="BVH files, folders of them, or glob patterns (quoted; ** for any depth).")
BATCH_OUTPUT = typer.Option(..., "-o", "--output", help="Output folder (made if missing): the outputs, named as the "
                            "inputs below their common folder, and batch.json and metrics.csv.")
WORKERS_OPTION = typer.Option(None, "--workers", min=1, help="Worker processes of the local cluster (default: the "
                              "CPU count).")
SCHEDULER_OPTION = typer.Option(None, "--scheduler", help="Run on the dask cluster of this scheduler, tcp://HOST:PORT, "
                                "instead of a local one.")
FORCE_OPTION = typer.Option(False, "--force", help="Redo the inputs whose outputs are current (skipped otherwise).")


def run_batch(command: str, jobs: list, output: Path, options: dict, workers: Optional[int], scheduler: Optional[str],
              force: bool, quiet: bool) -> None:
    """Run a batch (:func:`segue.cli.batch.plan`, :func:`segue.cli.batch.run`) with a progress bar, each failed
    input said in one line as it fails; the summary in one line at the end.

    Raises
    ------
    typer.Exit
        With code 1 when an input failed.
    """
    from .batch import plan, run

    batch = plan(command, jobs, output, options, force=force)

    def failed(name: str, error: str) -> None:
        errors().print(f"segue: failed: {error if name in error else f'{name}: {error}'}", markup=False, highlight=False, emoji=False, soft_wrap=True)

    with progress_bar(f"segue batch {command}", quiet) as progress:
        run(batch, workers=workers, scheduler=scheduler, progress=progress, failed=failed)
    if batch.counts()["failed"]:
        errors().print(batch.summary(), markup=False, highlight=False, emoji=False, soft_wrap=True)
        raise typer.Exit(1)
    say(quiet, batch.summary())


@batch_app.command("cleanup")
@user_errors
def batch_cleanup(
    inputs: list[str] = BATCH_INPUTS,
    output: Path = BATCH_OUTPUT,
    blend: float = typer.Option(PlantSettings().blend_seconds, "--blend", help="Seconds over which corrections fade "
                                "in and out."),
    workers: Optional[int] = WORKERS_OPTION,
    scheduler: Optional[str] = SCHEDULER_OPTION,
    force: bool = FORCE_OPTION,
    quiet: bool = QUIET_OPTION,
) -> None:
    """segue cleanup over many files (contacts detected on each)."""
    from .batch import file_jobs

    run_batch("cleanup", file_jobs("cleanup", inputs), output, {"blend": blend}, workers, scheduler, force, quiet)


@batch_app.command("balance")
@user_errors
def batch_balance(
    inputs: list[str] = BATCH_INPUTS,
    output: Path = BATCH_OUTPUT,
    frames: Optional[str] = typer.Option(None, "--frames", help="Window to balance in each clip, A:B (0-based, B "
                                         "excluded). Default: all."),
    support_points: Optional[Path] = typer.Option(None, "--support-points", help=SUPPORT_POINTS_HELP),
    target: str = typer.Option("com", "--balance", help="com (static balance) or zmp (dynamic balance)."),
    limits_file: Optional[Path] = typer.Option(None, "--limits", help="Joint limits JSON file; default: each clip's "
                                               "own ranges widened by 10 degrees."),
    term: str = typer.Option("distance", "--term", help="distance (outside the polygon shrunk by a margin) or area "
                             "(the paper's)."),
    max_keys: Optional[int] = typer.Option(None, "--max-keys", help="Most automatic key frames (default: no cap)."),
    arms: bool = typer.Option(False, "--arms", help="Let the arms move as well as the root, spine and legs."),
    jerk_tolerance: float = typer.Option(BalanceSettings().jerk_tolerance, "--jerk-tolerance", help="A pass is kept "
                                         "only if it raises the window's mean jerk by at most this fraction."),
    workers: Optional[int] = WORKERS_OPTION,
    scheduler: Optional[str] = SCHEDULER_OPTION,
    force: bool = FORCE_OPTION,
    quiet: bool = QUIET_OPTION,
) -> None:
    """segue balance over many files (contacts detected on each)."""
    from .batch import file_jobs

    options = {"frames": frames, "support_points": support_points, "target": target, "limits_file": limits_file,
               "term": term, "max_keys": max_keys, "arms": arms, "jerk_tolerance": jerk_tolerance}
    run_batch("balance", file_jobs("balance", inputs), output, options, workers, scheduler, force, quiet)


@batch_app.command("convert")
@user_errors
def batch_convert(
    inputs: list[str] = BATCH_INPUTS,
    output: Path = BATCH_OUTPUT,
    frames: Optional[str] = typer.Option(None, "--frames", help="Frames to keep, START:STOP or START:STOP:STEP "
                                         "(0-based, STOP excluded)."),
    fps: Optional[float] = typer.Option(None, "--fps", help="Resample to this frame rate."),
    precision: int = typer.Option(6, "--precision", help="Decimals of the channel values."),
    workers: Optional[int] = WORKERS_OPTION,
    scheduler: Optional[str] = SCHEDULER_OPTION,
    force: bool = FORCE_OPTION,
    quiet: bool = QUIET_OPTION,
) -> None:
    """segue convert over many files."""
    from .batch import file_jobs

    options = {"frames": frames, "fps": fps, "precision": precision}
    run_batch("convert", file_jobs("convert", inputs), output, options, workers, scheduler, force, quiet)


@batch_app.command("metrics")
@user_errors
def batch_metrics(
    inputs: list[str] = BATCH_INPUTS,
    output: Path = BATCH_OUTPUT,
    support_points: Optional[Path] = typer.Option(None, "--support-points", help=SUPPORT_POINTS_HELP),
    workers: Optional[int] = WORKERS_OPTION,
    scheduler: Optional[str] = SCHEDULER_OPTION,
    force: bool = FORCE_OPTION,
    quiet: bool = QUIET_OPTION,
) -> None:
    """segue metrics over many files: per input a JSON file as segue metrics --json prints it, the key metrics in
    metrics.csv."""
    from .batch import file_jobs

    run_batch("metrics", file_jobs("metrics", inputs), output, {"support_points": support_points}, workers,
              scheduler, force, quiet)


@batch_app.command("transition")
@user_errors
def batch_transition(
    pairs: Path = typer.Argument(..., help="CSV file: a header row naming the columns first and second (clips A and "
                                 "B, relative to the file's folder) and optionally from, to, length and output."),
    output: Path = BATCH_OUTPUT,
    method: str = typer.Option(DEFAULT_METHOD, "--method", help=f"One of: {', '.join(METHODS)}."),
    steps: bool = typer.Option(True, "--steps/--no-steps", help=STEPS_HELP),
    balance: Optional[bool] = typer.Option(None, "--balance/--no-balance", show_default=False, help=BALANCE_HELP),
    balance_target: str = typer.Option(DEFAULT_BALANCE_TARGET, "--balance-target", help=BALANCE_TARGET_HELP),
    blend_time: Optional[float] = BLEND_TIME_OPTION,
    library: list[Path] = typer.Option(
        [], "--library", help="Motion library searched by --method match: a saved library (segue library build), or "
        "clips of the same skeleton, BVH files or folders of them (repeatable)."),
    workers: Optional[int] = WORKERS_OPTION,
    scheduler: Optional[str] = SCHEDULER_OPTION,
    force: bool = FORCE_OPTION,
    quiet: bool = QUIET_OPTION,
) -> None:
    """segue transition over the pairs of clips of a CSV file."""
    from .batch import pair_jobs

    options = {"method": method, "steps": steps, "balance": balance, "balance_target": balance_target,
               "blend_time": blend_time, "library": library}
    run_batch("transition", pair_jobs(pairs), output, options, workers, scheduler, force, quiet)


library_app = typer.Typer(name="library", no_args_is_help=True, help="Saved motion libraries: the search features "
                          "of --method match computed once (--library LIB in transition and inbetween).")
app.add_typer(library_app)


@library_app.command("build")
@user_errors
def library_build(
    inputs: list[str] = typer.Argument(..., help="BVH files of one skeleton, folders of them, or glob patterns."),
    output: Path = typer.Option(..., "-o", "--output", help="The library's folder (new, or a saved library to "
                                "replace)."),
    workers: Optional[int] = typer.Option(None, "--workers", min=1, help="Compute the clips' features on a local "
                                          "dask cluster of this many workers (default: in this process)."),
    scheduler: Optional[str] = SCHEDULER_OPTION,
    quiet: bool = QUIET_OPTION,
) -> None:
    """Compute the search features of clips once and save them: a folder for --library. In this process, or on
    dask workers with --workers or --scheduler (the same library, array for array)."""
    from ..synthesis.library_files import build_library, save_library
    from .batch import expand_inputs, library_on_dask

    paths = expand_inputs(inputs)
    if workers is None and scheduler is None:
        library = build_library([read_bvh(path) for path in paths], output)
    else:
        library = library_on_dask(paths, workers=workers, scheduler=scheduler)
        save_library(library, output)
    say(quiet, f"wrote {output}: {len(library)} frames of {len(paths)} clips at {library.conventions.fps:g} fps")
