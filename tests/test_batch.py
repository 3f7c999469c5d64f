"""segue batch: commands over many files on dask.distributed, on a real local cluster and on a real ``dask
scheduler`` + ``dask worker`` pair started as processes, all on 127.0.0.1; outputs against the single-file
commands' bytes."""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from segue.cli import app
from segue.cli.batch import RECORD, TABLE, expand_inputs, file_jobs, output_names, pair_jobs, plan, run

distributed = pytest.importorskip("distributed", reason="segue batch needs dask.distributed (pip install segue[dask])")

DATA = Path(__file__).resolve().parents[1] / "src" / "segue" / "data"
SRC = str(Path(__file__).resolve().parents[1] / "src")
#: seconds any one wait of these tests may take before it fails.
TIMEOUT = 120
MALFORMED = "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n"


def runner() -> CliRunner:
    try:
        return CliRunner(mix_stderr=False)
    except TypeError:  # click 8.2 keeps stderr apart always
        return CliRunner()


@pytest.fixture()
def inputs(tmp_path: Path) -> Path:
    """Three short clips in two folders and a malformed file."""
    folder = tmp_path / "in"
    (folder / "more").mkdir(parents=True)
    shutil.copy(DATA / "games105__run_forward.bvh", folder / "run.bvh")
    shutil.copy(DATA / "games105__walk60.bvh", folder / "walk.bvh")
    shutil.copy(DATA / "games105__run_forward.bvh", folder / "more" / "run.bvh")
    (folder / "broken.bvh").write_text(MALFORMED)
    return folder


@pytest.fixture(scope="module")
def cluster():
    """A real local cluster of two worker processes on 127.0.0.1."""
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", scheduler_port=0,
                      dashboard_address="127.0.0.1:0") as local:
        yield local.scheduler_address


def single(command: list[str], tmp_path: Path) -> bytes:
    """The bytes the single-file command writes."""
    output = tmp_path / f"single-{len(list(tmp_path.iterdir()))}.out"
    result = runner().invoke(app, [*command, "-o", str(output)] if command[0] != "metrics" else command)
    assert result.exit_code == 0, result.output
    return output.read_bytes() if command[0] != "metrics" else result.stdout.encode()


def test_inputs_files_folders_and_globs(inputs: Path):
    paths = expand_inputs([str(inputs / "walk.bvh"), str(inputs), str(inputs / "**" / "run.bvh")])
    assert paths == [inputs / "walk.bvh", inputs / "broken.bvh", inputs / "run.bvh", inputs / "more" / "run.bvh"]
    assert output_names(paths, ".bvh") == ["walk.bvh", "broken.bvh", "run.bvh", "more/run.bvh"]
    with pytest.raises(FileNotFoundError, match="nothing.bvh"):
        expand_inputs([str(inputs / "nothing.bvh")])
    (inputs.parent / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="no BVH files"):
        expand_inputs([str(inputs.parent / "empty")])


def test_pairs_csv(tmp_path: Path):
    shutil.copy(DATA / "games105__walk60.bvh", tmp_path / "a.bvh")
    shutil.copy(DATA / "games105__run_forward.bvh", tmp_path / "b.bvh")
    table = tmp_path / "pairs.csv"
    table.write_text("first,second,from,length\na.bvh,b.bvh,100,12\nb.bvh,a.bvh,,\n")
    jobs = pair_jobs(table)
    assert [job.outputs for job in jobs] == [("a-b.bvh",), ("b-a.bvh",)]
    assert jobs[0].options == {"from_frame": 100, "length": 12} and jobs[1].options == {}
    table.write_text("first,second,from\na.bvh,b.bvh,x\n")
    with pytest.raises(ValueError, match="line 2: from 'x'"):
        pair_jobs(table)
    table.write_text("a,b\n")
    with pytest.raises(ValueError, match="first and second"):
        pair_jobs(table)


def test_batch_on_a_local_cluster(inputs: Path, tmp_path: Path, cluster: str):
    """Every command's outputs are the single-file command's bytes, the malformed file fails alone, the record
    and table say so; a second run skips what is current, --force and a changed input redo."""
    out = tmp_path / "out"
    for command, options, suffix in (("cleanup", {"blend": 0.15}, ".bvh"), ("convert", {"fps": 30.0, "precision": 4,
                                     "frames": None}, ".bvh"), ("metrics", {"support_points": None}, ".json")):
        folder = out / command
        batch = run(plan(command, file_jobs(command, [str(inputs), str(inputs / "more" / "run.bvh")]), folder, options), scheduler=cluster)
        assert batch.counts() == {"ok": 3, "failed": 1, "skipped": 0}
        record = json.loads((folder / RECORD).read_text())
        by_input = {entry["input"]: entry for entry in record["inputs"]}
        assert "broken.bvh, line 4" in by_input[str(inputs / "broken.bvh")]["error"]
        assert not (folder / f"broken{suffix}").exists()
        extra = {"cleanup": [], "convert": ["--fps", "30", "--precision", "4"], "metrics": ["--json"]}[command]
        for name in ("run", "walk", "more/run"):
            entry = by_input[str(inputs / f"{name}.bvh")]
            assert entry["status"] == "ok" and entry["seconds"] > 0 and entry["before"]
            assert (folder / f"{name}{suffix}").read_bytes() == single([command, str(inputs / f"{name}.bvh"), *extra],
                                                                       tmp_path)
        rows = list(csv.DictReader((folder / TABLE).read_text().splitlines()))
        assert [row["status"] for row in rows] == ["failed", "ok", "ok", "ok"]
    folder = out / "cleanup"
    cleaned = folder / "walk.bvh"
    written = cleaned.stat().st_mtime_ns
    again = run(plan("cleanup", file_jobs("cleanup", [str(inputs), str(inputs / "more")]), folder, {"blend": 0.15}), scheduler=cluster)
    assert again.counts() == {"ok": 0, "failed": 1, "skipped": 3} and cleaned.stat().st_mtime_ns == written
    other = run(plan("cleanup", file_jobs("cleanup", [str(inputs), str(inputs / "more")]), folder, {"blend": 0.3}), scheduler=cluster)
    assert other.counts() == {"ok": 3, "failed": 1, "skipped": 0}
    forced = run(plan("cleanup", file_jobs("cleanup", [str(inputs), str(inputs / "more")]), folder, {"blend": 0.3}, force=True),
                 scheduler=cluster)
    assert forced.counts() == {"ok": 3, "failed": 1, "skipped": 0}
    shutil.copy(DATA / "games105__idle.bvh", inputs / "walk.bvh")
    changed = run(plan("cleanup", file_jobs("cleanup", [str(inputs), str(inputs / "more")]), folder, {"blend": 0.3}), scheduler=cluster)
    assert changed.counts() == {"ok": 1, "failed": 1, "skipped": 2}
    assert cleaned.read_bytes() == single(["cleanup", str(inputs / "walk.bvh"), "--blend", "0.3"], tmp_path)


def test_batch_transition_pairs(tmp_path: Path, cluster: str):
    shutil.copy(DATA / "games105__walk60.bvh", tmp_path / "a.bvh")
    shutil.copy(DATA / "games105__run_forward.bvh", tmp_path / "b.bvh")
    table = tmp_path / "pairs.csv"
    table.write_text("first,second,from,to,length,output\na.bvh,b.bvh,120,5,10,ab.bvh\n")
    options = {"method": "inertialize", "balance": False, "balance_target": "com", "blend_time": None,
               "library": []}
    batch = run(plan("transition", pair_jobs(table), tmp_path / "out", options), scheduler=cluster)
    assert batch.counts()["ok"] == 1, batch.entries
    expected = single(["transition", str(tmp_path / "a.bvh"), str(tmp_path / "b.bvh"), "--from", "120", "--to", "5",
                       "--length", "10", "--method", "inertialize", "--no-balance"], tmp_path)
    assert (tmp_path / "out" / "ab.bvh").read_bytes() == expected


def test_cli_local_cluster_exit_code_and_summary(inputs: Path, tmp_path: Path):
    """The command line's own local cluster: exit code 1 and one summary line when an input failed."""
    out = tmp_path / "out"
    result = runner().invoke(app, ["batch", "convert", str(inputs), str(inputs / "more"), "-o", str(out), "--workers", "2", "--fps", "20"])
    assert result.exit_code == 1, result.output
    lines = result.stderr.strip().splitlines()
    assert lines[-1].startswith("segue batch convert: 3 done, 1 failed, 0 current (skipped) of 4")
    assert any("broken.bvh, line 4" in line for line in lines[:-1]) and "Traceback" not in result.stderr
    result = runner().invoke(app, ["batch", "convert", str(inputs / "run.bvh"), "-o", str(out), "--fps", "20",
                                   "--workers", "1"])
    assert result.exit_code == 0 and "0 done, 0 failed, 1 current" in result.stdout
    result = runner().invoke(app, ["batch", "convert", str(inputs / "none*.bvh"), "-o", str(out)])
    assert result.exit_code == 2 and result.stderr.count("\n") == 1


def free_port() -> int:
    import socket

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def start(arguments: list[str]) -> subprocess.Popen:
    """A dask command line as a process of its own group, importing this checkout's segue."""
    environment = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [SRC, os.environ.get("PYTHONPATH")]))}
    return subprocess.Popen([sys.executable, "-m", "dask", *arguments],
                            env=environment, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


@pytest.fixture()
def scheduler():
    """A real ``dask scheduler`` process and two ``dask worker`` processes on 127.0.0.1 (free ports)."""
    from dask.distributed import Client

    address = f"tcp://127.0.0.1:{free_port()}"
    processes = [start(["scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":", 1)[1],
                        "--no-dashboard"])]
    try:
        deadline = time.monotonic() + TIMEOUT
        workers = [start(["worker", address, "--host", "127.0.0.1", "--nthreads", "1", "--no-nanny",
                          "--no-dashboard", "--name", f"w{k}"]) for k in range(2)]
        processes += workers
        while True:
            try:
                with Client(address, timeout=5) as client:
                    client.wait_for_workers(2, timeout=max(1, deadline - time.monotonic()))
                break
            except OSError:
                assert time.monotonic() < deadline, "the dask scheduler did not start"
                time.sleep(0.2)
        yield address, workers
    finally:
        for process in reversed(processes):
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGTERM)
        for process in processes:
            try:
                process.wait(timeout=3)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)


def test_scheduler_and_workers_processes_a_worker_killed(inputs: Path, tmp_path: Path, scheduler):
    """On a real scheduler + workers: a worker killed in the middle of the batch loses no finished output, the
    batch completes on the other worker, the malformed file is the only failure."""
    address, workers = scheduler
    for k in range(8):
        shutil.copy(DATA / ("games105__walk60.bvh" if k % 2 else "games105__run_forward.bvh"),
                    inputs / f"clip{k}.bvh")
    batch = plan("cleanup", file_jobs("cleanup", [str(inputs)]), tmp_path / "out", {"blend": 0.15})
    finished: dict[str, tuple[int, bytes]] = {}
    first = threading.Event()
    killed_at: list[int] = []

    def progress(done: int, total: int) -> None:
        if done and not first.is_set():
            for entry in batch.entries.values():
                for output in entry["outputs"]:
                    path = batch.folder / output["path"]
                    finished[output["path"]] = (path.stat().st_mtime_ns, path.read_bytes())
            os.killpg(workers[0].pid, signal.SIGKILL)
            killed_at.append(done)
            first.set()

    done: list = []
    thread = threading.Thread(target=lambda: done.append(run(batch, scheduler=address, progress=progress)),
                              daemon=True)
    thread.start()
    thread.join(TIMEOUT)
    assert not thread.is_alive(), "the batch did not complete after a worker was killed"
    assert workers[0].wait(timeout=10) == -signal.SIGKILL and done and first.is_set() and finished
    assert killed_at[0] < len(batch.jobs) - 2, "the worker was killed too late to lose running jobs"
    counts = done[0].counts()
    assert counts == {"ok": 10, "failed": 1, "skipped": 0}, done[0].entries
    for name, (mtime, data) in finished.items():
        path = batch.folder / name
        assert path.stat().st_mtime_ns == mtime and path.read_bytes() == data
    for k in (0, 1):
        source = inputs / f"clip{k}.bvh"
        assert (batch.folder / f"clip{k}.bvh").read_bytes() == single(["cleanup", str(source)], tmp_path)
    record = json.loads((batch.folder / RECORD).read_text())
    assert record["counts"] == counts and record["cluster"]["scheduler"] == address


def trim_threshold() -> str | None:
    return os.environ.get("MALLOC_TRIM_THRESHOLD_")


def test_the_local_cluster_keeps_glibcs_malloc_runs_one_thread_per_worker_and_wakes_seldom():
    """dask's MALLOC_TRIM_THRESHOLD_ is left out of the local workers' environment, and the servers' health checks and
    memory monitors run once a second, work stealing off (docs/batch.md)."""
    from segue.cli.batch import dask_client

    with dask_client(2) as client:
        assert list(client.run(trim_threshold).values()) == [os.environ.get("MALLOC_TRIM_THRESHOLD_")] * 2
        assert list(client.nthreads().values()) == [1, 1]
        assert set(client.run(quiet_loops).values()) == {("1s", "1s", False)}
        assert client.run_on_scheduler(quiet_loops) == ("1s", "1s", False)


def quiet_loops() -> tuple:
    """The intervals of a server's event loop health checks and memory monitor, and whether work is stolen."""
    import dask

    return (dask.config.get("distributed.admin.tick.interval"), dask.config.get("distributed.worker.memory.monitor-interval"),
            dask.config.get("distributed.scheduler.work-stealing"))
