"""Start-up time: ``import numpy``, ``import segue``, ``segue --version``, ``segue info FILE`` and a short
``segue inbetween`` (one 30-frame gap of a 65-frame clip, the whole command), side by side.

Every case is a fresh interpreter (a subprocess of this one, the checkout's ``src`` first on ``PYTHONPATH``),
so what is timed is what a user waits for: the interpreter's start, the imports and the work. Bytecode is
written once, by the untimed first run of each case, into a cache of its own (``PYTHONPYCACHEPREFIX``, a
temporary folder), so every module loads compiled, as after ``pip install`` (``PYTHONDONTWRITEBYTECODE`` is
lifted for the subprocesses). The cases run
in interleaved rounds (:func:`benchmarks.compare`); ratios are of the minima, against ``import numpy``
(issue 12 asks ``import segue`` to take at most twice as long; issue 15 ``segue --version`` and ``segue info`` at
most three times, and the in-betweening at most 0.5 s in all). ``python -c pass`` shows the interpreter's own
start. ``segue`` runs as ``python -m segue``, the same program as the installed ``segue`` script.

Below the timings, where ``import segue`` spends its time: ``python -X importtime`` of it, run
:data:`IMPORTTIME_RUNS` times, each top-level package's own import time summed over its modules (median of
the runs), and which of the heavy libraries it and each command load at all.

``run()`` returns the markdown section of ``docs/benchmarks.md`` (``python -m benchmarks import``; the same as
``python -m benchmarks.bench_import``).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
from collections.abc import Callable

from pathlib import Path

from benchmarks import REPO, compare, markdown_table, milliseconds, quick
from segue.io.bvh import read_bvh, write_bvh
from segue.model import resample

ORDER = 10
#: the clip ``segue info`` reads: a short bundled walk, so that start-up dominates.
INFO_FILE = REPO / "src" / "segue" / "data" / "games105__walk60.bvh"
#: the in-betweening's clip: the first 65 frames of the walk at 30 fps (written into the run's folder), and
#: its gap: frames 10 to 39 new (30), the ten frames before and the frames after kept.
INBETWEEN_FRAMES, INBETWEEN_FPS, INBETWEEN_GAP = 65, 30.0, (9, 40)
INBETWEEN = "segue inbetween"
INFO = f"segue info {INFO_FILE.name}"
#: the issue 15 goals: most times ``import numpy`` by command, and the in-betweening's seconds in all.
RATIO_GOALS = {"segue --version": 3.0, INFO: 3.0}
INBETWEEN_GOAL_S = 0.5


def commands(folder: Path) -> dict[str, list[str]]:
    """The command lines timed (the interpreter's arguments), by the name the table gives them; the
    in-betweening's clip is written into ``folder``, and its output goes there."""
    clip = folder / "walk65.bvh"
    write_bvh(resample(read_bvh(INFO_FILE), INBETWEEN_FPS)[:INBETWEEN_FRAMES], clip)
    start, stop = INBETWEEN_GAP
    return {
        "python -c pass": ["-c", "pass"],
        "python -c 'import numpy'": ["-c", "import numpy"],
        "python -c 'import segue'": ["-c", "import segue"],
        "segue --version": ["-m", "segue", "--version"],
        INFO: ["-m", "segue", "info", str(INFO_FILE)],
        INBETWEEN: ["-m", "segue", "inbetween", str(clip), "--gap", str(start), str(stop), "-o",
                    str(folder / "filled.bvh")],
    }


REFERENCE = "python -c 'import numpy'"
SEGUE = "python -c 'import segue'"
#: the libraries that only some commands need: ``import segue`` should load none of them.
HEAVY = ("scipy", "matplotlib", "imageio", "PIL", "typer", "rich", "viser")
IMPORTTIME_RUNS = 7


def environment(bytecode: str) -> dict[str, str]:
    """The subprocesses' environment: this one with the checkout's ``src`` first on ``PYTHONPATH`` and bytecode
    written to and read from the folder ``bytecode``."""
    paths = [str(REPO / "src"), *filter(None, os.environ.get("PYTHONPATH", "").split(os.pathsep))]
    env = {key: value for key, value in os.environ.items() if key != "PYTHONDONTWRITEBYTECODE"}
    return {**env, "PYTHONPATH": os.pathsep.join(paths), "PYTHONPYCACHEPREFIX": bytecode}


def command_case(arguments: list[str], env: dict[str, str]) -> Callable[[], None]:
    """A case running ``python ARGUMENTS`` to its end in ``env`` (its output discarded; a failure raises)."""

    def case() -> None:
        subprocess.run([sys.executable, *arguments], env=env, check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)

    return case


def package_times(importtime: str) -> dict[str, float]:
    """Each top-level package's own import time, seconds, summed over its modules, from the output of
    ``python -X importtime`` (lines ``import time: SELF | CUMULATIVE | NAME``, microseconds)."""
    times: dict[str, float] = {}
    for line in importtime.splitlines():
        if not line.startswith("import time:") or line.count("|") != 2 or "self [us]" in line:
            continue
        own, _, name = line[len("import time:"):].split("|")
        package = name.strip().split(".")[0]
        times[package] = times.get(package, 0.0) + int(own) * 1e-6
    return times


def import_profile(env: dict[str, str]) -> tuple[dict[str, float], list[str]]:
    """:func:`package_times` of ``import segue`` in ``env``, median over :data:`IMPORTTIME_RUNS` runs, and the
    :data:`HEAVY` libraries it loads."""
    runs = [package_times(subprocess.run([sys.executable, "-X", "importtime", "-c", "import segue"],
                                         env=env, capture_output=True, text=True, check=True).stderr)
            for _ in range(2 if quick() else IMPORTTIME_RUNS)]
    packages = {package for run in runs for package in run}
    medians = {package: statistics.median(run.get(package, 0.0) for run in runs) for package in packages}
    return medians, [name for name in HEAVY if name in packages]


def heavy_loaded(arguments: list[str], env: dict[str, str]) -> list[str]:
    """The :data:`HEAVY` libraries (and ``pydantic``, which typer's parsing imports) that ``python ARGUMENTS``
    loads, from one run under ``-X importtime``."""
    done = subprocess.run([sys.executable, "-X", "importtime", *arguments], env=env, capture_output=True, text=True,
                          check=True)
    return [name for name in (*HEAVY, "pydantic") if name in package_times(done.stderr)]


def profile_rows(medians: dict[str, float], shown: int = 6) -> list[tuple[str, str]]:
    """Table rows: numpy, scipy and segue, then the next largest packages, then all others together."""
    first = [name for name in ("numpy", "scipy", "segue") if name in medians]
    rest = sorted((name for name in medians if name not in first), key=medians.get, reverse=True)
    named = first + rest[: max(0, shown - len(first))]
    others = sum(medians[name] for name in medians if name not in named)
    rows = [(f"`{name}`", milliseconds(medians[name])) for name in named]
    rows.append((f"everything else ({len(medians) - len(named)} packages, the standard library among them)",
                 milliseconds(others)))
    rows.append(("**all**", milliseconds(sum(medians.values()))))
    return rows


def run() -> str:
    """Time the commands side by side and return the markdown section."""
    with tempfile.TemporaryDirectory(prefix="segue-bytecode-") as bytecode:
        env = environment(bytecode)
        timed = commands(Path(bytecode))
        timings = compare({name: command_case(arguments, env) for name, arguments in timed.items()}, rounds=20,
                          budget=30.0)
        medians, loaded = import_profile(env)
        loads = {name: heavy_loaded(arguments, env) for name, arguments in timed.items() if name.startswith("segue ")}
    reference = timings[REFERENCE].best
    rows = [
        (f"`{name}`", f"{milliseconds(t.best)} / {milliseconds(t.median)} ({t.runs})", f"{t.best / reference:.2f}")
        for name, t in timings.items()
    ]
    ratio = timings[SEGUE].best / reference
    verdict = "within" if ratio <= 2.0 else "above"
    goals = [
        (f"`{name}`", f"≤ {goal:g} × `import numpy`", f"{timings[name].best / reference:.2f} ×",
         "met" if timings[name].best / reference <= goal else "not met")
        for name, goal in RATIO_GOALS.items()
    ]
    filled = timings[INBETWEEN].best
    goals.append((f"`{INBETWEEN}`", f"≤ {INBETWEEN_GOAL_S:g} s in all", f"{filled:.2f} s",
                  "met" if filled <= INBETWEEN_GOAL_S else "not met"))
    start, stop = INBETWEEN_GAP
    lines = [
        "## Start-up: import and the command line",
        "",
        ("Each command in a fresh interpreter, the checkout's code (`PYTHONPATH=src`), bytecode compiled beforehand; "
         f"`segue` is `python -m segue`; `segue info` reads `{INFO_FILE.name}` ({read_bvh(INFO_FILE).num_frames} "
         f"frames, bundled); `segue inbetween` fills one gap of {stop - start - 1} frames (`--gap {start} {stop}`, "
         f"the defaults: match, support feet, dynamic balance) of the walk's first {INBETWEEN_FRAMES} frames at "
         f"{INBETWEEN_FPS:g} fps and writes the result, the whole command. Ratios are of the minima, to "
         "`import numpy`."),
        "",
        markdown_table(("command", "ms: min / median (runs)", "÷ import numpy"), rows),
        "",
        f"`import segue` takes {ratio:.2f} times `import numpy`: {verdict} the goal of at most 2 (issue 12).",
        "",
        markdown_table(("goal (issue 15)", "", "measured", ""), goals),
        "",
        (f"Where `import segue` spends its time (`python -X importtime`, each package's own import time summed over "
         f"its modules, median of {2 if quick() else IMPORTTIME_RUNS} runs; the interpreter's start is not in it):"),
        "",
        markdown_table(("package", "ms"), profile_rows(medians)),
        "",
        "Heavy libraries loaded by `import segue`: " + (", ".join(f"`{name}`" for name in loaded) or "none")
        + f" (of {', '.join(f'`{name}`' for name in HEAVY)}). By each command (with `pydantic`, which typer's "
        "parsing of arguments imports; `segue --version` and a plain `segue info` are answered without it):",
        "",
        markdown_table(("command", "heavy libraries loaded"),
                       [(f"`{name}`", ", ".join(f"`{lib}`" for lib in libs) or "none") for name, libs in loads.items()]),
    ]
    return "\n".join(lines) + "\n"


def main() -> None:
    """``python -m benchmarks.bench_import``: this section of ``docs/benchmarks.md`` (``python -m benchmarks
    import``)."""
    from benchmarks.__main__ import main as run_sections

    raise SystemExit(run_sections(["import"]))


if __name__ == "__main__":
    main()
