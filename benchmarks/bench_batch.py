"""``segue batch cleanup`` over the shared corpus (the bundled clips without it): one worker against two, and the
batch's time per file against the single-file command's.

Run in one process: ``segue cleanup`` itself as one process per file, once; then :data:`ROUNDS` interleaved
rounds of the single-file work in this process (read, :func:`segue.cli.jobs.clean_up`, write: what ``segue
cleanup`` does after its start-up) and the batch (:func:`segue.cli.batch.plan`, :func:`segue.cli.batch.run`) on
a new local cluster of one and of two workers, every input redone (``force``); the fastest round of each is
reported (the machine is shared).
Columns: *wall*, the whole call (a batch's includes starting its cluster); *cluster start*, the seconds to start
the cluster and reach its workers (part of *wall*); *overhead per file*, the wall time against the single-file
work in this process, divided by the files (the cluster start included: the user waits for it); *CPU*, the CPU
seconds of every process of the run (:func:`cpu_seconds`).

``run()`` returns the markdown section of ``docs/benchmarks.md`` (``python -m benchmarks batch``).
"""

from __future__ import annotations

import os
import resource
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


def cpu_seconds() -> float:
    """CPU seconds (user and system) of this process and of its children that have ended (a local cluster's
    processes, once it is closed)."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def single_in_process(clips: list[Path], folder: Path) -> tuple[float, int, float]:
    """Seconds of the single-file command's work on every clip in this process, how many succeeded, and the CPU
    seconds it took."""
    from segue.cli.jobs import clean_up
    from segue.io.bvh import read_bvh, write_bvh

    refused = 0
    begin, cpu = time.perf_counter(), cpu_seconds()
    for k, path in enumerate(clips):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                write_bvh(clean_up(read_bvh(path)).result, folder / f"{k}.bvh")
        except Exception:  # noqa: BLE001 -- the clips cleanup refuses (no body map) count as the batch's failures
            refused += 1
    return time.perf_counter() - begin, len(clips) - refused, cpu_seconds() - cpu


def single_processes(clips: list[Path], folder: Path) -> float:
    """Seconds of ``segue cleanup`` run as one process per clip."""
    environment = {**os.environ, "PYTHONPATH": str(REPO / "src")}
    begin = time.perf_counter()
    for k, path in enumerate(clips):
        subprocess.run([sys.executable, "-m", "segue", "cleanup", str(path), "-o", str(folder / f"{k}.bvh"), "-q"],
                       env=environment, capture_output=True, check=False)
    return time.perf_counter() - begin


def batch(clips: list[Path], folder: Path, workers: int) -> tuple[float, dict, dict, float]:
    """Wall seconds of a batch cleanup on a new local cluster of ``workers``, its cluster record and counts, and
    the CPU seconds of all its processes (this one: client and scheduler; the workers and their nannies)."""
    begin, cpu = time.perf_counter(), cpu_seconds()
    done = run_batch(plan("cleanup", file_jobs("cleanup", [str(p) for p in clips]), folder, {}, force=True),
                     workers=workers)
    return time.perf_counter() - begin, done.cluster, done.counts(), cpu_seconds() - cpu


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
    (work, succeeded, work_cpu), (one, one_cluster, counts, one_cpu), (two, two_cluster, _, two_cpu) = (
        min((r[k] for r in rounds), key=lambda result: result[0]) for k in range(3))
    files = len(clips)
    start = one_cluster["seconds"]
    rows = [
        ("single-file work in this process (read, clean_up, write)", f"{work:.1f}", "", "", f"{work_cpu:.1f}"),
        ("`segue cleanup` per file, one process each", f"{processes:.1f}", "", f"{(processes - work) / files:.2f}",
         ""),
        ("`segue batch cleanup --workers 1`", f"{one:.1f}", f"{start:.1f}", f"{(one - work) / files:.3f}",
         f"{one_cpu:.1f}"),
        ("`segue batch cleanup --workers 2`", f"{two:.1f}", f"{two_cluster['seconds']:.1f}", "", f"{two_cpu:.1f}"),
    ]
    lines = [
        "## Batch: `segue batch cleanup` on a local dask cluster",
        "",
        (f"On {origin}: {counts['ok']} cleaned, {counts['failed']} refused by cleanup (no human body map), "
         f"{succeeded} cleaned by the single-file work. Wall-clock seconds, the fastest of {len(rounds)} interleaved "
         "rounds (the per-process command: one run), on a machine shared with other work. *Overhead per file*: "
         "the run's wall time less the single-file work's in this process, over the files, everything the user "
         "waits for counted (a batch's cluster start too, also given on its own); *CPU*: the CPU seconds of all "
         "the run's processes (a batch's client and scheduler, workers and nannies), which other work on the "
         "machine lengthens far less than the wall time."),
        "",
        markdown_table(["run", "wall (s)", "cluster start (s)", "overhead per file (s)", "CPU (s)"], rows),
        "",
        (f"Two workers against one: **{one / two:.2f}×** as fast (goal ≥ 1.7×), "
         f"{(one - start) / (two - two_cluster['seconds']):.2f}× without the cluster starts. The batch of one "
         f"worker against the single-file work in this process: **{100 * (one - work) / work:+.1f} %** of wall "
         f"time (goal < 5 % per file), of which the cluster start is {100 * start / work:.1f} %; "
         f"{100 * (one_cpu - work_cpu) / work_cpu:+.1f} % of CPU time; against `segue cleanup` as one process per "
         f"file: {one / processes:.2f}× its time."),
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
