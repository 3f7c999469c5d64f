"""``segue batch COMMAND``: one command over many files, on dask.distributed (``docs/batch.md``).

The inputs (files, folders of BVH files, glob patterns; for ``transition``, the pairs of a CSV file) become
:class:`Job` s. Each runs on a dask worker as :func:`run_job`: it reads its input files, calls the same function
of :mod:`segue.cli.jobs` the single-file command calls, and returns the outputs' text, the key metrics before
and after (:func:`segue.metrics.summary.key_metrics`) and the error, if any, as an :class:`Outcome`. The client
writes each output atomically as soon as its future completes (:func:`dask.distributed.as_completed`): an output
is on disk once its job is done, whatever happens to the worker afterwards, and a worker that dies in the middle
of a job only loses that job, which the scheduler runs again on another worker. The workers need not see the
output folder; they do read the inputs and option files (``--support-points``, ``--limits``, ``--library``) at
the paths the client gives.

The record of a batch is ``OUTDIR/batch.json`` (per input: status, seconds, error, key metrics before and after,
warnings, and the fingerprints of its input and output files and options) and ``OUTDIR/metrics.csv`` (the same,
one row per input). A run skips the inputs whose record says their outputs are current: the same options and
segue version, the input unchanged (size and modification time, else its SHA-256), the outputs as written.
"""

from __future__ import annotations

import bisect
import csv
import glob
import hashlib
import io
import itertools
import json
import logging
import os
import time
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from ..io.files import check_not_input, read_json, write_text
from ..version import __version__
from .jobs import clip_files

#: the commands ``segue batch`` runs.
COMMANDS = ("cleanup", "balance", "convert", "metrics", "transition")
#: the record of a batch and its table, in the output folder.
RECORD, TABLE = "batch.json", "metrics.csv"
#: seconds between two writes of the record while a batch runs (it is written at the end too).
RECORD_INTERVAL = 5.0
#: tasks per worker of a library build (clips of about equal bytes each): enough to even out the workers.
LIBRARY_PARTS = 4
#: seconds to wait for a scheduler given by address.
CONNECT_TIMEOUT = 10


@dataclass(frozen=True)
class Job:
    """One input of a batch.

    Attributes
    ----------
    name : str
        The input as the record names it: its path as given (a transition: ``A -> B``).
    inputs : tuple of str
        The files it reads (absolute paths): one, or a transition's two.
    outputs : tuple of str
        The files it writes, relative to the output folder (``/``-separated).
    options : dict
        Options of this input only (a transition's ``from_frame``, ``to_frame``, ``length``).
    """

    name: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    options: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Outcome:
    """What a :class:`Job` made on a worker.

    Attributes
    ----------
    status : str
        ``"ok"`` or ``"failed"``.
    seconds : float
        Wall-clock time of the job on its worker.
    error : str or None
        One line: what went wrong.
    before, after : dict or None
        Key metrics (``{title: value}``) of the input and of the output, where the command has them.
    warnings : tuple of str
        The warnings the job raised, one line each.
    files : dict of str to str
        The text of each output, by its path relative to the output folder.
    digests : tuple of str
        SHA-256 of each input file as read.
    """

    status: str
    seconds: float
    error: str | None = None
    before: dict | None = None
    after: dict | None = None
    warnings: tuple[str, ...] = ()
    files: dict = field(default_factory=dict)
    digests: tuple[str, ...] = ()


# --------------------------------------------------------------------------------------------- the inputs


def expand_inputs(patterns: Sequence[str]) -> list[Path]:
    """The BVH files of ``INPUTS``: files as given, the ``.bvh`` files of folders (not of their subfolders), the
    files matching glob patterns (``**`` for any depth); each once, in the order given.

    Raises
    ------
    FileNotFoundError
        For a pattern matching nothing, or a folder without BVH files.
    """
    found: list[Path] = []
    for pattern in patterns:
        path = Path(pattern)
        if path.exists():
            found += clip_files([path])
            continue
        matches = sorted(Path(p) for p in glob.glob(pattern, recursive=True) if Path(p).is_file())
        if not matches:
            raise FileNotFoundError(f"{pattern}: no such file or folder, and no file matches it")
        found += matches
    unique: dict[Path, Path] = {}
    for path in found:
        unique.setdefault(path.resolve(), path)
    return list(unique.values())


def output_names(paths: Sequence[Path], suffix: str) -> list[str]:
    """Each input's output path relative to the output folder: its path below the inputs' deepest common
    folder, with ``suffix`` (the folders of the inputs kept, so that names never collide)."""
    resolved = [path.resolve() for path in paths]
    common = Path(os.path.commonpath([p.parent for p in resolved])) if resolved else Path()
    return [path.relative_to(common).with_suffix(suffix).as_posix() for path in resolved]


def file_jobs(command: str, patterns: Sequence[str]) -> list[Job]:
    """The jobs of a file command over ``INPUTS`` (:func:`expand_inputs`): one per file, its output named by
    :func:`output_names` (``.json`` for ``metrics``, ``.bvh`` otherwise)."""
    paths = expand_inputs(patterns)
    names = output_names(paths, ".json" if command == "metrics" else ".bvh")
    return [Job(str(path), (str(path.resolve()),), (name,)) for path, name in zip(paths, names)]


#: the columns of a transition's CSV file besides ``first`` and ``second``, as the command's options.
PAIR_COLUMNS = {"from": "from_frame", "to": "to_frame", "length": "length"}


def pair_jobs(table: Path) -> list[Job]:
    """The jobs of ``segue batch transition PAIRS.csv``: a header row naming the columns ``first`` and
    ``second`` (clips A and B, paths relative to the CSV file's folder) and optionally ``from``, ``to``,
    ``length`` (frames, as ``--from``, ``--to``, ``--length``) and ``output`` (the output's path in the output
    folder; default ``A-B.bvh`` from the clips' names).

    Raises
    ------
    ValueError
        For a file of another form (naming the file and the row) or two pairs with one output.
    FileNotFoundError
        For a clip that does not exist.
    """
    try:
        rows = list(csv.DictReader(table.read_text(encoding="utf-8-sig").splitlines()))
    except (OSError, UnicodeError, csv.Error) as error:
        raise ValueError(f"{table}: cannot read the pairs ({error})") from None
    header = set(rows[0]) if rows else set()
    if not {"first", "second"} <= header:
        raise ValueError(f"{table}: expected a header row naming the columns first and second (and optionally "
                         "from, to, length, output)")
    jobs, seen = [], {}
    for line, row in enumerate(rows, start=2):
        clips = []
        for column in ("first", "second"):
            clip = table.parent / (row[column] or "").strip()
            if not clip.is_file():
                raise FileNotFoundError(f"{table}, line {line}: {clip}: no such file")
            clips.append(clip)
        options = {}
        for column, option in PAIR_COLUMNS.items():
            text = (row.get(column) or "").strip()
            if text:
                try:
                    options[option] = int(text)
                except ValueError:
                    raise ValueError(f"{table}, line {line}: {column} {text!r}: expected a frame number") from None
        output = (row.get("output") or "").strip() or f"{clips[0].stem}-{clips[1].stem}.bvh"
        if output in seen:
            raise ValueError(f"{table}, line {line}: the output {output} is that of line {seen[output]} too")
        seen[output] = line
        jobs.append(Job(f"{clips[0]} -> {clips[1]}", tuple(str(c.resolve()) for c in clips), (output,), options))
    return jobs


# ----------------------------------------------------------------------------------------- on a worker


def run_job(command: str, job: Job, options: Mapping) -> Outcome:
    """Run one job (on a dask worker): read its inputs, call the command's function of :mod:`segue.cli.jobs`,
    return the outputs' text and the key metrics. Never raises: a failure is an :class:`Outcome` with its
    error in one line.

    Parameters
    ----------
    command : str
        One of :data:`COMMANDS`.
    job : Job
        The input.
    options : mapping
        The command's options by parameter name (those of ``segue COMMAND``), for every job alike.
    """
    from ..io.bvh import BVHError, parse_bvh
    from ..model.motion import Motion

    begin = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        digests: list[str] = []
        try:
            motions = []
            for path in job.inputs:
                try:
                    data = Path(path).read_bytes()
                except OSError as error:
                    raise BVHError(path, None, f"cannot read the file ({error.strerror or error})") from None
                digests.append(hashlib.sha256(data).hexdigest())
                motion = parse_bvh(data, path)
                motions.append(Motion(motion.skeleton, motion.rotations, motion.translations, motion.fps,
                                      source=path))
            files, before, after = WORK[command](motions, job, {**options, **job.options})
            status, error = "ok", None
        except Exception as failure:  # noqa: BLE001 -- every failure is the input's: reported, the batch goes on
            status, error, files, before, after = "failed", one_line(failure), {}, None, None
    said = tuple(dict.fromkeys(one_line(w.message) for w in caught))
    return Outcome(status, time.perf_counter() - begin, error, before, after, said, files, tuple(digests))


def one_line(error) -> str:
    """An error or warning in one line: the message of bad input (:data:`segue.cli.output.USER_ERRORS`'s
    kinds), the exception's type and message otherwise."""
    from ..character.bodymap import BodyMapError
    from ..io.bvh import BVHError

    if isinstance(error, KeyError) and error.args:
        text = str(error.args[0])
    elif isinstance(error, (Warning, BVHError, BodyMapError, ValueError, OSError)):
        text = str(error)
    else:
        text = f"{type(error).__name__}: {error}"
    return " ".join(text.split()) or type(error).__name__


def _bvh(motion, precision: int = 6) -> str:
    from ..io.bvh import format_bvh

    return format_bvh(motion, precision)


def _key(report: dict) -> dict:
    from ..metrics.summary import key_metrics

    return key_metrics(report)


def _cleanup(motions, job: Job, options: Mapping):
    from .jobs import clean_up

    done = clean_up(motions[0], **options)
    return {job.outputs[0]: _bvh(done.result)}, _key(done.report["before"]), _key(done.report["after"])


def _balance(motions, job: Job, options: Mapping):
    from ..metrics.measure import measure_before_after
    from .jobs import balance_clip

    done = balance_clip(motions[0], **options)
    report = measure_before_after(done.source, done.result, done.contacts, character=done.model.character,
                                  support_points=done.points)
    return {job.outputs[0]: _bvh(done.result)}, _key(report["before"]), _key(report["after"])


def _convert(motions, job: Job, options: Mapping):
    from ..metrics.measure import measure
    from .jobs import convert_clip

    options = dict(options)
    precision = options.pop("precision", 6)
    converted = convert_clip(motions[0], **options)
    return {job.outputs[0]: _bvh(converted, precision)}, _key(measure(motions[0])), _key(measure(converted))


def _metrics(motions, job: Job, options: Mapping):
    from .jobs import measure_clip, report_text

    report = measure_clip(motions[0], **options)
    return {job.outputs[0]: report_text(report)}, _key(report), None


def _transition(motions, job: Job, options: Mapping):
    from ..metrics.measure import measure, prepare
    from ..render.edit_report import gap_seams
    from .jobs import transition_clips

    result = transition_clips(*motions, **options).result
    seams = gap_seams([result.seams])
    before, after = (measure(prepare(motion, contacts=result.contacts, seams=seams))
                     for motion in (result.blend, result.motion))
    return {job.outputs[0]: _bvh(result.motion)}, _key(before), _key(after)


#: per command: the work of one job, ``(motions, job, options) -> (files, before, after)``.
WORK: dict[str, Callable] = {"cleanup": _cleanup, "balance": _balance, "convert": _convert, "metrics": _metrics,
                             "transition": _transition}


def worker_version() -> str:
    """The segue version a worker runs, asked of every worker before a batch; the modules the commands import
    on first use are imported then too, so that the first job of each worker does not pay for them."""
    import importlib

    for name in ("feet.cleanup", "feet.detection", "metrics.measure", "metrics.summary", "balance.window",
                 "synthesis.transition", "render.edit_report"):
        importlib.import_module(f"segue.{name}")
    return __version__


# ----------------------------------------------------------------------------------------- the record


def _stat(path: Path) -> dict:
    facts = path.stat()
    return {"size": facts.st_size, "mtime_ns": facts.st_mtime_ns}


def file_digest(path: str | os.PathLike) -> str:
    """The SHA-256 of a file's bytes, hexadecimal (:func:`segue.synthesis.library_files.file_digest`)."""
    from ..synthesis.library_files import file_digest as digest

    return digest(path)


def option_fingerprint(options: Mapping) -> dict:
    """The options as the record compares them: plain values, and for each option naming a file or folder its
    path with the file's SHA-256 (a folder: its files' names, sizes and modification times), so that a changed
    option file makes the outputs out of date."""

    def plain(value):
        if isinstance(value, (list, tuple)):
            return [plain(item) for item in value]
        if isinstance(value, Path):
            resolved = value.resolve()
            if resolved.is_file():
                return {"path": str(resolved), "sha256": file_digest(resolved)}
            if resolved.is_dir():
                listing = sorted((p.relative_to(resolved).as_posix(), p.stat().st_size, p.stat().st_mtime_ns)
                                 for p in resolved.rglob("*") if p.is_file())
                return {"path": str(resolved), "listing": hashlib.sha256(repr(listing).encode()).hexdigest()}
            return {"path": str(resolved)}
        return value

    return {"segue": __version__, **{name: plain(value) for name, value in sorted(options.items())}}


def read_record(folder: Path) -> dict[str, dict]:
    """The entries of a previous batch's record in ``folder`` by input name (empty where there is none or it
    cannot be read)."""
    path = folder / RECORD
    if not path.is_file():
        return {}
    try:
        record = read_json(path, "the batch record")
        return {entry["input"]: entry for entry in record.get("inputs", [])}
    except (ValueError, KeyError, TypeError, AttributeError):
        return {}


def is_current(entry: dict | None, job: Job, options: dict, folder: Path) -> bool:
    """Whether a previous record's ``entry`` says the job's outputs are current: done with the same options,
    from unchanged inputs (size and modification time, else the SHA-256), the outputs there as written."""
    if not entry or entry.get("status") not in ("ok", "skipped") or entry.get("options") != options:
        return False
    sources = entry.get("sources", [])
    if [s.get("path") for s in sources] != list(job.inputs) or [o.get("path") for o in entry.get("outputs", [])] \
            != list(job.outputs):
        return False
    for source in sources:
        path = Path(source["path"])
        if not path.is_file():
            return False
        if _stat(path) != {"size": source["size"], "mtime_ns": source["mtime_ns"]} and \
                file_digest(path) != source["sha256"]:
            return False
    return all((folder / o["path"]).is_file() and _stat(folder / o["path"]) == {"size": o["size"],
                                                                             "mtime_ns": o["mtime_ns"]}
               for o in entry["outputs"])


@dataclass
class Batch:
    """A batch as it runs: its jobs, the record of each, and the totals.

    Attributes
    ----------
    command : str
        One of :data:`COMMANDS`.
    folder : Path
        The output folder.
    options : dict
        The command's options (by parameter name) every job gets.
    jobs : list of Job
        The inputs, in order.
    entries : dict of str to dict
        The record of each input done or skipped so far, by name.
    cluster : dict
        The scheduler's address, the workers and the seconds it took to start or reach them.
    started : float
        When the batch started (``time.time()``).
    """

    command: str
    folder: Path
    options: dict
    jobs: list[Job]
    entries: dict[str, dict] = field(default_factory=dict)
    cluster: dict = field(default_factory=dict)
    started: float = field(default_factory=time.time)

    def counts(self) -> dict[str, int]:
        """How many inputs are ``ok``, ``failed`` and ``skipped`` so far."""
        statuses = [entry["status"] for entry in self.entries.values()]
        return {status: statuses.count(status) for status in ("ok", "failed", "skipped")}

    def summary(self) -> str:
        """One line: the command, the counts and the time."""
        counts = self.counts()
        return (f"segue batch {self.command}: {counts['ok']} done, {counts['failed']} failed, {counts['skipped']} "
                f"current (skipped) of {len(self.jobs)} in {time.time() - self.started:.1f} s; record: "
                f"{self.folder / RECORD}")

    def record(self) -> dict:
        """The document of ``batch.json``."""
        return {
            "segue": __version__, "command": self.command, "folder": str(self.folder),
            "options": option_fingerprint(self.options),
            "started": datetime.fromtimestamp(self.started, timezone.utc).isoformat(timespec="seconds"),
            "seconds": time.time() - self.started, "cluster": self.cluster, "counts": self.counts(),
            "inputs": [self.entries[job.name] for job in self.jobs if job.name in self.entries],
        }

    def write(self) -> None:
        """Write ``batch.json`` and ``metrics.csv`` (atomically)."""
        write_text(self.folder / RECORD, json.dumps(self.record(), indent=1) + "\n")
        write_text(self.folder / TABLE, self.table())

    def table(self) -> str:
        """The text of ``metrics.csv``: per input its name, status, seconds and error, then each key metric
        before and after (the union of the inputs' metrics, in order of first appearance)."""
        entries = [self.entries[job.name] for job in self.jobs if job.name in self.entries]
        titles = list(dict.fromkeys(title for entry in entries for when in ("before", "after")
                                    for title in (entry.get(when) or {})))
        out = io.StringIO()
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(["input", "status", "seconds", "error"] + [f"{when}: {title}" for title in titles
                                                                   for when in ("before", "after")])
        for entry in entries:
            values = [(entry.get(when) or {}).get(title, "") for title in titles for when in ("before", "after")]
            writer.writerow([entry["input"], entry["status"], f"{entry['seconds']:.3f}", entry.get("error") or "",
                             *values])
        return out.getvalue()

    def done(self, job: Job, outcome: Outcome) -> dict:
        """Write a finished job's outputs (atomically, never over an input) and record it."""
        written = []
        inputs = [path for other in self.jobs for path in other.inputs]
        for name, text in outcome.files.items():
            path = self.folder / name
            path.parent.mkdir(parents=True, exist_ok=True)
            write_text(path, text, inputs=inputs)
            written.append({"path": name, **_stat(path)})
        sources = [{"path": path, **(_stat(Path(path)) if Path(path).is_file() else {}), "sha256": digest}
                   for path, digest in zip(job.inputs, outcome.digests)]
        entry = {"input": job.name, "status": outcome.status, "seconds": outcome.seconds, "error": outcome.error,
                 "before": outcome.before, "after": outcome.after, "warnings": list(outcome.warnings),
                 "sources": sources, "outputs": written, "options": option_fingerprint({**self.options, **job.options})}
        self.entries[job.name] = entry
        return entry


def plan(command: str, jobs: list[Job], folder: Path, options: dict, force: bool = False) -> Batch:
    """A batch of ``jobs`` into ``folder`` (made if missing), the inputs whose outputs are current (the record
    of a previous run in the folder, :func:`is_current`) already recorded as skipped unless ``force``.

    Raises
    ------
    ValueError
        For an output folder that is a file, or an output that would overwrite an input.
    """
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"{folder}: the outputs go into a folder, not a file")
    inputs = [path for job in jobs for path in job.inputs]
    for job in jobs:
        for name in job.outputs:
            check_not_input(folder / name, inputs)
    folder.mkdir(parents=True, exist_ok=True)
    batch = Batch(command, folder, options, jobs)
    previous = {} if force else read_record(folder)
    for job in jobs:
        entry = previous.get(job.name)
        if is_current(entry, job, option_fingerprint({**options, **job.options}), folder):
            batch.entries[job.name] = {**entry, "status": "skipped"}
    return batch


# ----------------------------------------------------------------------------------------- the cluster


def cpu_count() -> int:
    """The CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


@contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None) -> Iterator:
    """A dask.distributed client: of a new local cluster bound to 127.0.0.1 (``workers`` processes of one thread
    each, default :func:`cpu_count`; the scheduler's HTTP server on a free port of 127.0.0.1), or of the
    scheduler at ``scheduler`` (``tcp://HOST:PORT``). The workers are checked to run this segue version
    (:func:`worker_version`), which readies them for the jobs.

    Raises
    ------
    ValueError
        When dask.distributed is not installed, the scheduler cannot be reached, or its workers run another
        segue (or none).
    """
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ValueError("segue batch and segue library build run on dask.distributed, which is not installed: "
                         "pip install 'segue[dask]'") from None
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError) as error:
            raise ValueError(f"{scheduler}: cannot reach the dask scheduler ({one_line(error)})") from None
        with client:
            _check_workers(client, scheduler)
            yield client
        return
    import dask

    # dask starts its workers with MALLOC_TRIM_THRESHOLD_ set, which also stops glibc from raising its mmap
    # threshold: every large NumPy temporary is then mapped and unmapped afresh, page faults and all (a fifth
    # more CPU time for cleanup). The commands free their memory when a job ends; the default is kept. The
    # workers' statistical profiler takes the GIL from the job every 10 ms: on a busy machine the job then
    # waits for a thread that waits for a core (jobs took up to twice as long); it is off. The event loops of the
    # scheduler, nannies and workers wake 50 times a second to check their own health, the system and memory
    # monitors 10 and 2 times, work stealing 10 times (nothing to steal from tasks queued on the scheduler): on
    # two cores the client's process alone (client and scheduler) took 2.9 CPU seconds of a 26-file batch with
    # them, 0.6 s with these once a second or less (work stealing off). The scheduler sends a worker of one
    # thread its next task only when it is free (worker saturation 1: by default 1.1, two tasks, one waiting on
    # the worker): the jobs, submitted longest first, then go to whichever worker is free, and a long job is
    # never kept waiting behind another on a worker while the other worker is idle.
    unhurried = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
                 "distributed.scheduler.worker-saturation": 1.0,
                 "distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s",
                 "distributed.admin.system-monitor.interval": "5s", "distributed.worker.memory.monitor-interval": "1s",
                 "distributed.scheduler.work-stealing": False}
    with dask.config.set(unhurried), \
            LocalCluster(n_workers=workers or cpu_count(), threads_per_worker=1, processes=True, host="127.0.0.1",
                         scheduler_port=0, dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        _check_workers(client, cluster.scheduler_address)
        yield client


def _check_workers(client, scheduler: str) -> None:
    """Refuse a cluster whose workers do not all run this segue version (or have no workers)."""
    try:
        client.wait_for_workers(1, timeout=CONNECT_TIMEOUT)
        versions = client.run(worker_version)
    except Exception as error:  # noqa: BLE001 -- a worker without segue cannot even load the question
        raise ValueError(f"{scheduler}: the workers cannot run segue ({one_line(error)}): install segue[dask] "
                         "on them") from None
    other = sorted({version for version in versions.values() if version != __version__})
    if other:
        raise ValueError(f"{scheduler}: workers run segue {', '.join(other)}, this is segue {__version__}")


def run(batch: Batch, *, workers: int | None = None, scheduler: str | None = None,
        progress: Callable[[int, int], None] | None = None, failed: Callable[[str, str], None] | None = None) -> Batch:
    """Run the jobs of ``batch`` not yet recorded on dask (:func:`dask_client`), writing each output as its job
    completes and the record every :data:`RECORD_INTERVAL` seconds and at the end (also when interrupted).

    Parameters
    ----------
    batch : Batch
        From :func:`plan`.
    workers, scheduler
        As :func:`dask_client` takes them.
    progress : callable, optional
        ``progress(done, total)`` after each job (skipped ones count as done).
    failed : callable, optional
        ``failed(name, error)`` for each job that fails.

    Returns
    -------
    Batch
        ``batch``, every job recorded.
    """
    todo = [job for job in batch.jobs if job.name not in batch.entries]
    total = len(batch.jobs)
    if progress is not None:
        progress(total - len(todo), total)
    try:
        if todo:
            _run_on_dask(batch, todo, workers, scheduler, progress, failed)
    finally:
        batch.write()
    return batch


def _run_on_dask(batch: Batch, todo: list[Job], workers: int | None, scheduler: str | None,
                 progress: Callable[[int, int], None] | None, failed: Callable[[str, str], None] | None) -> None:
    from dask.distributed import as_completed

    started = time.perf_counter()
    with dask_client(workers, scheduler) as client:
        batch.cluster = {"scheduler": client.scheduler.address, "workers": len(client.scheduler_info()["workers"]),
                         "seconds": time.perf_counter() - started}
        # The largest inputs first: a long job started last would keep the others waiting.
        order = sorted(todo, key=lambda job: -sum(os.path.getsize(p) for p in job.inputs if os.path.isfile(p)))
        futures = {client.submit(run_job, batch.command, job, batch.options, key=f"segue-{batch.command}-{k}",
                                 pure=False): job for k, job in enumerate(order)}
        written = time.perf_counter()
        for future in as_completed(futures):
            job = futures.pop(future)
            try:
                outcome = future.result()
            except Exception as error:  # noqa: BLE001 -- the task itself was lost: its workers died (KilledWorker)
                outcome = Outcome("failed", 0.0, one_line(error))
            future.release()
            try:
                entry = batch.done(job, outcome)
            except (OSError, ValueError) as error:
                entry = batch.done(job, Outcome("failed", outcome.seconds, f"cannot write the output ({error})"))
            if entry["status"] == "failed" and failed is not None:
                failed(job.name, entry["error"])
            if progress is not None:
                progress(len(batch.entries), len(batch.jobs))
            if time.perf_counter() - written > RECORD_INTERVAL:
                batch.write()
                written = time.perf_counter()


def _library_part(template, paths: Sequence[str], folder: str, stem: str):
    """The library of clip files made with the conventions of ``template`` (a dask task). Where the worker sees
    ``folder`` (the client's scratch folder: a worker on the client's machine), its per-frame arrays are written
    there as ``STEM.NAME.npy`` and only its clips' names, origins and bounds are returned (a local socket
    carries about 100 MB/s, a file in the page cache ten times that); else the library itself is returned."""
    import numpy as np

    from ..io.bvh import read_bvh
    from ..synthesis.matching import PER_FRAME

    part = template.alike([read_bvh(path) for path in paths])
    if not os.path.isdir(folder):
        return part
    for name in PER_FRAME:
        np.save(os.path.join(folder, f"{stem}.{name}.npy"), getattr(part, name))
    return part.names, part.origins, part.bounds


def _read_part(template, folder: str, stem: str, clips):
    """The part :func:`_library_part` wrote into ``folder`` (its arrays mapped from the files), or ``clips``
    itself where it returned the library."""
    from dataclasses import replace

    import numpy as np

    from ..synthesis.matching import PER_FRAME

    if not isinstance(clips, tuple):
        return clips
    names, origins, bounds = clips
    arrays = {name: np.load(os.path.join(folder, f"{stem}.{name}.npy"), mmap_mode="r") for name in PER_FRAME}
    return replace(template, names=names, origins=origins, bounds=bounds, indexes={}, **arrays)


def library_on_dask(paths: Sequence[Path], *, workers: int | None = None, scheduler: str | None = None,
                    settings=None):
    """``segue library build``: the motion library of clip files, the clips' features computed on dask workers
    (:func:`dask_client`) with the conventions of the first clip (read here:
    :meth:`~segue.synthesis.matching.MotionLibrary.build`), the parts joined in the order of ``paths``
    (:meth:`~segue.synthesis.matching.MotionLibrary.join`): the arrays :meth:`MotionLibrary.build` makes of all the
    clips in one process, exactly. The clips go to :data:`LIBRARY_PARTS` tasks per worker, of about equal bytes;
    the workers on this machine write their parts into a scratch folder here (a file in the page cache is read
    ten times faster than a local socket carries it), the others send them back.

    Parameters
    ----------
    paths : sequence of Path
        BVH files of one skeleton (the workers read them at these paths; a path may repeat).
    workers, scheduler
        As :func:`dask_client` takes them.
    settings : MatchSettings, optional
        The weights of the features (default ``MatchSettings()``).

    Raises
    ------
    ValueError
        Without paths, for a malformed file or a clip of another skeleton (as a single-process build raises).
    """
    import tempfile

    from dask.distributed import as_completed

    from ..io.bvh import read_bvh
    from ..synthesis.matching import MotionLibrary
    from ..synthesis.settings import MatchSettings

    if not paths:
        raise ValueError("no clips to build the motion library of")
    first = MotionLibrary.build([read_bvh(paths[0])], settings=settings or MatchSettings())
    rest = [str(path) for path in paths[1:]]
    parts = {-1: first}
    with tempfile.TemporaryDirectory(prefix="segue-library-") as folder, dask_client(workers, scheduler) as client:
        count = max(1, LIBRARY_PARTS * len(client.scheduler_info()["workers"]))
        sizes = [0, *itertools.accumulate(os.path.getsize(path) for path in rest)]
        cuts = [bisect.bisect_left(sizes, sizes[-1] * k / count) for k in range(count)] + [len(rest)]
        template = client.scatter(first, broadcast=True)
        futures = {client.submit(_library_part, template, rest[start:stop], folder, f"part-{k}",
                                 key=f"segue-library-{k}", pure=False): k
                   for k, (start, stop) in enumerate(zip(cuts, cuts[1:])) if stop > start}
        for future in as_completed(futures):
            k = futures.pop(future)
            parts[k] = _read_part(first, folder, f"part-{k}", future.result())
            future.release()
        joined = MotionLibrary.join([parts[k] for k in sorted(parts)])
        parts.clear()  # the files' maps closed before the folder goes
    return joined
