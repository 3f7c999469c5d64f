"""``segue batch cleanup`` over the shared corpus (the bundled clips without it): one worker against two, and the
batch's time per file against the single-file command's.

Run in one process: ``segue cleanup`` itself as one process per file, once; then :data:`ROUNDS` interleaved
rounds of the single-file work in this process (read, :func:`segue.cli.jobs.clean_up`, write: what ``segue
cleanup`` does after its start-up) and the batch (:func:`segue.cli.batch.plan`, :func:`segue.cli.batch.run`) on
a new local cluster of one and of two workers, every input redone (``force``); the fastest round of each is
reported (the machine is shared).
Columns: *wall*, the whole call (a batch's includes starting its cluster); *cluster start*, the seconds to start
the cluster and reach its workers; *overhead per file*, the batch's wall time less its cluster start against the
single-file work in this process, divided by the files.

``run()`` returns the markdown section of ``docs/benchmarks.md`` (``python -m benchmarks batch``).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

from benchmarks import REPO, markdown_table, quick, shared_folder
from segue.cli.batch import file_jobs, plan
from segue.cli.batch import run as run_batch
from segue.data import bundled

ORDER = 60
#: interleaved rounds of the in-process work and the two batches (the least disturbed of each is reported).
ROUNDS = 2


def corpus() -> tuple[list[Path], str]:
    """The inputs and where they came from: the shared corpus's top folder, else the bundled clips (quick: the
    bundled clips)."""
    folder = shared_folder()
    clips = sorted(folder.glob("*.bvh")) if folder is not None and not quick() else []
    if clips:
        return clips, f"the shared corpus's {len(clips)} clips (`{folder.name}/*.bvh`)"
    return [Path(p) for p in bundled()], f"the {len(bundled())} bundled clips"


def single_in_process(clips: list[Path], folder: Path) -> tuple[float, int]:
    """Seconds of the single-file command's work on every clip in this process, and how many succeeded."""
    from segue.cli.jobs import clean_up
    from segue.io.bvh import read_bvh, write_bvh

    refused = 0
    begin = time.perf_counter()
    for k, path in enumerate(clips):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                write_bvh(clean_up(read_bvh(path)).result, folder / f"{k}.bvh")
        except Exception:  # noqa: BLE001 -- the clips cleanup refuses (no body map) count as the batch's failures
            refused += 1
    return time.perf_counter() - begin, len(clips) - refused


def single_processes(clips: list[Path], folder: Path) -> float:
    """Seconds of ``segue cleanup`` run as one process per clip."""
    environment = {**os.environ, "PYTHONPATH": str(REPO / "src")}
    begin = time.perf_counter()
    for k, path in enumerate(clips):
        subprocess.run([sys.executable, "-m", "segue", "cleanup", str(path), "-o", str(folder / f"{k}.bvh"), "-q"],
                       env=environment, capture_output=True, check=False)
    return time.perf_counter() - begin


def batch(clips: list[Path], folder: Path, workers: int) -> tuple[float, dict, dict]:
    """Wall seconds of a batch cleanup on a new local cluster of ``workers``, its cluster record and counts."""
    begin = time.perf_counter()
    done = run_batch(plan("cleanup", file_jobs("cleanup", [str(p) for p in clips]), folder, {}, force=True),
                     workers=workers)
    return time.perf_counter() - begin, done.cluster, done.counts()


def run() -> str:
    """Run the batches and the references once each; the markdown section."""
    clips, origin = corpus()
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="segue-bench-batch-") as scratch:
        scratch = Path(scratch)
        for name in ("single", "processes", "one", "two"):
            (scratch / name).mkdir()
        processes = single_processes(clips, scratch / "processes")
        rounds = [(single_in_process(clips, scratch / "single"), batch(clips, scratch / "one", 1),
                   batch(clips, scratch / "two", 2)) for _ in range(1 if quick() else ROUNDS)]
    (work, succeeded), (one, one_cluster, counts), (two, two_cluster, _) = (
        min((r[k] for r in rounds), key=lambda result: result[0]) for k in range(3))
    files = len(clips)
    overhead = (one - one_cluster["seconds"] - work) / files
    rows = [
        ("single-file work in this process (read, clean_up, write)", f"{work:.1f}", "", ""),
        ("`segue cleanup` per file, one process each", f"{processes:.1f}", "", f"{(processes - work) / files:.2f}"),
        ("`segue batch cleanup --workers 1`", f"{one:.1f}", f"{one_cluster['seconds']:.1f}", f"{overhead:.3f}"),
        ("`segue batch cleanup --workers 2`", f"{two:.1f}", f"{two_cluster['seconds']:.1f}", ""),
    ]
    lines = [
        "## Batch: `segue batch cleanup` on a local dask cluster",
        "",
        (f"On {origin}: {counts['ok']} cleaned, {counts['failed']} refused by cleanup (no human body map), "
         f"{succeeded} cleaned by the single-file work. Wall-clock seconds, the fastest of {len(rounds)} interleaved "
         "rounds (the per-process command: one run), on a machine shared with other work."),
        "",
        markdown_table(["run", "wall (s)", "cluster start (s)", "overhead per file (s)"], rows),
        "",
        (f"Two workers against one: **{one / two:.2f}×** as fast (goal ≥ 1.7×), "
         f"{(one - one_cluster['seconds']) / (two - two_cluster['seconds']):.2f}× without the cluster starts. The "
         "batch of one worker against the single-file work in this process: "
         f"**{100 * (one - one_cluster['seconds'] - work) / work:+.1f} %** without the cluster start (goal < 5 % "
         f"per file), {100 * (one - work) / work:+.1f} % with it; against `segue cleanup` as one process per file: "
         f"{one / processes:.2f}× its time."),
        "",
        (f"The load average (1 minute) was {load:.1f} at the start and {os.getloadavg()[0]:.1f} at the end, on "
         f"{os.cpu_count()} cores: two workers are faster than one only where a second core is free for them."),
    ]
    return "\n".join(lines) + "\n"


def main() -> None:
    """``python -m benchmarks.bench_batch``: this section of ``docs/benchmarks.md``."""
    from benchmarks.__main__ import main as run_sections

    raise SystemExit(run_sections(["batch"]))


if __name__ == "__main__":
    main()
