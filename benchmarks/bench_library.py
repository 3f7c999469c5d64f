"""Saved motion libraries: building one of 10⁶ frames, and the search per gap of method ``match`` in libraries of
10⁴, 10⁵ and 10⁶ frames.

The libraries repeat the shared GAMES-105 clips (the bundled ones without the corpus) until they hold the frames
wanted, each copy's features computed as any clip's (:meth:`segue.synthesis.matching.MotionLibrary.build`, on
one process); the largest is built again from the files on a local dask cluster of :data:`WORKERS` workers
(:func:`segue.cli.batch.library_on_dask`, what ``segue library build --workers 2`` runs) and on one process
from the files (each file read, as ``segue library build`` does: a user's library does not repeat its clips, so
its files are all read). The build of the largest is timed with its save
(:func:`segue.synthesis.library_files.save_library`) and its load. A search is one :meth:`segue.synthesis.matching.GapMatcher.fill` of a gap of the walk (its frames
around the gap, another clip's library: the search, the warp and the blend), over gaps of 20 to 60 frames; the
library's frame index (a k-d tree) is built first, timed apart. The indexed search (``exhaustive_frames`` 0:
through the index at every size; by default libraries under ``exhaustive_frames`` are searched exhaustively)
against the exhaustive search (``exhaustive_frames`` above the library's frames) on the two smaller libraries. Each case is run once per gap
(the machine is shared); the table gives the median over the gaps.

``run()`` returns the markdown section of ``docs/benchmarks.md`` (``python -m benchmarks library``).
"""

from __future__ import annotations

import gc
import os
import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from benchmarks import markdown_table, quick, shared_folder
from segue.cli.batch import library_on_dask
from segue.data import bundled
from segue.io.bvh import read_bvh
from segue.synthesis.library_files import load_library, save_library
from segue.synthesis.matching import GapMatcher, MotionLibrary
from segue.synthesis.seams import Side
from segue.synthesis.settings import Settings

ORDER = 61
#: the libraries' frames (quick: the two smallest).
SIZES = (10_000, 100_000, 1_000_000)
#: the local cluster's workers for the build on dask (the machine's two cores).
WORKERS = 2
#: the gaps of the walk searched for, (A, B).
GAPS = ((30, 52), (60, 100), (90, 130), (120, 146), (40, 90), (100, 160))


def clips() -> tuple[list, str]:
    """The GAMES-105 clips repeated, and where they came from."""
    folder = shared_folder()
    paths = sorted(folder.glob("games105__*.bvh")) if folder is not None else []
    origin = "the shared GAMES-105 clips"
    if not paths:
        paths, origin = [Path(p) for p in bundled() if "games105" in str(p)], "the bundled GAMES-105 clips"
    return [read_bvh(path) for path in paths], origin


def repeated(takes: list, walk, frames: int) -> list:
    """``takes`` repeated until they hold ``frames`` frames at the walk's rate (the last one past them)."""
    per_round = sum(round(take.num_frames * walk.fps / take.fps) for take in takes)
    chosen, total = [], 0
    for take in takes * (frames // per_round + 1):
        if total >= frames:
            break
        chosen.append(take)
        total += round(take.num_frames * walk.fps / take.fps)
    return chosen


def library_of(takes: list, walk, frames: int) -> MotionLibrary:
    """A library of ``takes`` repeated until it holds ``frames`` frames (at the walk's rate), on one process."""
    first = MotionLibrary.build(takes[:1], skeleton=walk.skeleton, fps=walk.fps)
    return first.alike(repeated(takes, walk, frames))


def sides(walk, gap: tuple[int, int]) -> tuple[Side, Side]:
    a, b = gap
    return (Side.before(walk.rotations[a - 2 : a + 1], walk.translations[a - 2 : a + 1]),
            Side.after(walk.rotations[b : b + 3], walk.translations[b : b + 3]))


def fills(library: MotionLibrary, walk, settings: Settings) -> list[float]:
    """Seconds of one fill per gap (after one untimed fill)."""
    matcher = GapMatcher([library], settings)
    matcher.fill(*sides(walk, GAPS[0]), GAPS[0][1] - GAPS[0][0] - 1, GAPS[0])
    times = []
    for gap in GAPS:
        begin = time.perf_counter()
        matcher.fill(*sides(walk, gap), gap[1] - gap[0] - 1, gap)
        times.append(time.perf_counter() - begin)
    return times


def run() -> str:
    """Build the libraries and time their searches; the markdown section."""
    load = os.getloadavg()[0]
    takes, origin = clips()
    walk = next(take for take in takes if "walk60" in (take.source or "")) if any(
        "walk60" in (take.source or "") for take in takes) else takes[0]
    settings = Settings()
    sizes = SIZES[:2] if quick() else SIZES
    rows, build = [], {}
    for frames in sizes:
        gc.collect()
        begin = time.perf_counter()
        library = library_of(takes, walk, frames)
        built = time.perf_counter() - begin
        if frames == sizes[-1]:
            paths = [take.source for take in repeated(takes, walk, frames)]
            del library
            gc.collect()
            begin = time.perf_counter()
            library = MotionLibrary.build([read_bvh(path) for path in paths])
            from_files = time.perf_counter() - begin
            del library
            gc.collect()
            begin = time.perf_counter()
            library = library_on_dask(paths, workers=WORKERS)
            on_dask = time.perf_counter() - begin
            with tempfile.TemporaryDirectory(prefix="segue-bench-library-") as scratch:
                begin = time.perf_counter()
                save_library(library, Path(scratch) / "lib")
                saved = time.perf_counter() - begin
                del library
                gc.collect()
                begin = time.perf_counter()
                library = load_library(Path(scratch) / "lib")
                loaded = time.perf_counter() - begin
            build = {"frames": frames, "build": built, "files": from_files, "dask": on_dask, "save": saved,
                     "load": loaded, "load average": os.getloadavg()[0]}
        begin = time.perf_counter()
        library.frame_index(settings.match.index_dimensions)
        indexed = time.perf_counter() - begin
        through_index = replace(settings, match=replace(settings.match, exhaustive_frames=0))
        searched = statistics.median(fills(library, walk, through_index))
        exhaustive = ""
        if frames <= 100_000:
            wide = replace(settings, match=replace(settings.match, exhaustive_frames=frames + 1))
            exhaustive = f"{1000 * statistics.median(fills(library, walk, wide)):.0f}"
        rows.append((f"{len(library):,}", f"{built:.1f}", f"{indexed:.2f}", f"{1000 * searched:.0f}", exhaustive))
        del library
    growth = ""
    if len(rows) == 3:
        first, last = float(rows[0][3]), float(rows[-1][3])
        growth = (f" From 10⁴ to 10⁶ frames (100×) the time per gap grows {last / first:.1f}×: sublinear "
                  f"({'yes' if last / first < 100 else 'no'}).")
    lines = [
        "## Motion library: build and search per gap",
        "",
        (f"Libraries of {origin} repeated, at the walk's {walk.fps:g} fps; gaps of the walk of "
         f"{min(b - a - 1 for a, b in GAPS)} to {max(b - a - 1 for a, b in GAPS)} new frames. Each case once per "
         "gap on a shared machine; medians over the gaps."),
        "",
        markdown_table(["frames", "build (s)", "frame index (s)", "search per gap, indexed (ms)",
                        "search per gap, exhaustive (ms)"], rows),
        "",
        (f"The {build['frames']:,}-frame library ({len(paths):,} clip files): its features computed in "
         f"{build['build']:.1f} s on one process from clips in memory (the table's *build*); from the files as "
         f"`segue library build` builds it, each file read: **{build['files']:.1f} s** on one process, "
         f"**{build['dask']:.1f} s** on a local dask cluster of {WORKERS} workers (`--workers {WORKERS}`: the "
         f"cluster's start, each clip read and its features computed on a worker, each part written into a scratch "
         f"folder and the parts joined here), {build['files'] / build['dask']:.2f}× the speed of the one process "
         f"(goal: within a minute on 2 cores); saved in {build['save']:.1f} s, loaded in {build['load']:.1f} s. The "
         f"load average (1 minute) was {load:.1f} at the start and {build['load average']:.1f} after the dask "
         f"build, on {os.cpu_count()} cores.{growth}"),
    ]
    return "\n".join(lines) + "\n"


def main() -> None:
    """``python -m benchmarks.bench_library``: this section of ``docs/benchmarks.md``."""
    from benchmarks.__main__ import main as run_sections

    raise SystemExit(run_sections(["library"]))


if __name__ == "__main__":
    main()
