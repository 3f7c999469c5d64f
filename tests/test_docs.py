"""The documentation is true to the code: every public name and CLI option documented, the generated pages up
to date, the README's commands and the docs' Python examples run as written, the numbers quoted exist.

Python blocks of a page run in order in one namespace, in a fresh folder holding the example files the pages
name (:data:`EXAMPLE_FILES`: bundled clips under the names the prose uses; the renamed rig of skeletons.md) and ``src`` (the checkout's, so the
README's ``src/segue/data/...`` paths resolve). A block preceded by ``<!-- not run: reason -->`` is skipped;
the Python blocks of the generated ``docs/api.md`` are signatures, not examples.
"""

from __future__ import annotations

import importlib
import inspect
import json
import os
import pkgutil
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
import typer.main

import segue
import segue.cli
from segue.data import bundled_path
from segue.io.bvh import read_bvh, write_bvh
from tools import gen_docs

from .test_bodymap import german_rig

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
DOCS = REPO / "docs"
PAGES = [README, *sorted(DOCS.glob("*.md"))]
#: files the examples use, by the name they use, made from bundled clips.
EXAMPLE_FILES = {
    "walk.bvh": "games105__walk60", "run.bvh": "games105__run_forward", "idle.bvh": "games105__idle",
    "take.bvh": "games105__walk_and_turn_left", "other.bvh": "games105__walk60", "more.bvh": "games105__run_forward",
}
_FENCE = re.compile(r"(?P<before>[^\n]*)\n```(?P<lang>[\w-]*)\n(?P<body>.*?)```", re.DOTALL)


def blocks(path: Path, language: str) -> list[tuple[str, str]]:
    """``(body, line before)`` of every fenced block of ``language`` in the page."""
    return [(m["body"], m["before"]) for m in _FENCE.finditer("\n" + path.read_text(encoding="utf-8"))
            if m["lang"] == language]


def section(text: str, heading: str) -> str:
    """The text of the ``## heading`` section of a Markdown page."""
    match = re.search(rf"^## {re.escape(heading)}\n(.*?)(?=^## |\Z)", text, flags=re.MULTILINE | re.DOTALL)
    assert match, f"no section '## {heading}'"
    return match.group(1)


@pytest.fixture
def example_folder(tmp_path, monkeypatch):
    """A working folder with the example files and ``src``; the current directory during the test."""
    (tmp_path / "src").symlink_to(REPO / "src", target_is_directory=True)
    for name, clip in EXAMPLE_FILES.items():
        (tmp_path / name).write_bytes(bundled_path(clip).read_bytes())
    write_bvh(german_rig(read_bvh(bundled_path("games105__walk60"))), tmp_path / "german_rig.bvh")
    mapping = next(body for body, _ in blocks(DOCS / "skeletons.md", "json"))
    (tmp_path / "german_rig.json").write_text(mapping, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    return tmp_path


# ------------------------------------------------------------------------------------ every name documented


def public_modules() -> list[str]:
    return [m.name for m in pkgutil.walk_packages(segue.__path__, "segue.") if m.name != "segue.__main__"]


def command_functions() -> set:
    group = typer.main.get_command(segue.cli.app)
    return {inspect.unwrap(c.callback) for top in group.commands.values()
            for c in [top, *getattr(top, "commands", {}).values()] if c.callback is not None}


def public_objects():
    """``(qualified name, object)`` of every public function and class of every module, and their methods."""
    callbacks = command_functions()
    for name in public_modules():
        module = importlib.import_module(name)
        names = getattr(module, "__all__", None) or [n for n in vars(module) if not n.startswith("_")]
        for attribute in names:
            obj = getattr(module, attribute)
            if not (inspect.isfunction(obj) or inspect.isclass(obj)) or obj.__module__ != name:
                continue
            if inspect.unwrap(obj) in callbacks:
                continue
            yield f"{name}.{attribute}", obj
            if inspect.isclass(obj):
                for member, value in vars(obj).items():
                    if member.startswith("_"):
                        continue
                    function = getattr(value, "fget", None) or getattr(value, "func", None) or getattr(value, "__func__", value)
                    if inspect.isfunction(function):
                        yield f"{attribute}.{member}", function


def test_every_public_name_has_a_docstring_and_is_in_api_md():
    api = (DOCS / "api.md").read_text(encoding="utf-8")
    undocumented, missing = [], []
    for qualified, obj in public_objects():
        if not (inspect.getdoc(obj) or "").strip():
            undocumented.append(qualified)
        if f"`{qualified}`" not in api:
            missing.append(qualified)
    assert not undocumented, f"public names without a docstring: {undocumented}"
    assert not missing, f"public names missing from docs/api.md: {missing}"
    assert len(list(public_objects())) > 200


def test_every_name_of_segue_all_is_documented():
    api = (DOCS / "api.md").read_text(encoding="utf-8")
    for name in segue.__all__:
        obj = getattr(segue, name)
        assert (inspect.getdoc(obj) or "").strip(), name
        assert f"[`segue.{name}`]" in api, name
        assert f"### `{obj.__module__}.{obj.__name__}`" in api, name


def test_every_command_and_option_is_in_cli_md_with_its_help():
    cli = (DOCS / "cli.md").read_text(encoding="utf-8")
    top = typer.main.get_command(segue.cli.app).commands
    commands = {**top, **{f"{name} {sub}": command for name, group in top.items()
                          for sub, command in getattr(group, "commands", {}).items()}}
    assert {"transition", "inbetween", "cleanup", "balance", "demo", "batch cleanup", "library build"} <= set(commands)
    for name, command in commands.items():
        assert command.help, f"segue {name} has no help"
        page = section(cli, f"segue {name}")
        assert " ".join(command.help.split()[:6]) in page
        for parameter in command.params:
            assert (parameter.help or "").strip(), f"segue {name}: {parameter.name} has no help"
            help_text = " ".join(parameter.help.split()).replace("|", "\\|")
            if parameter.param_type_name == "argument":
                rows = [row for row in page.splitlines() if row.startswith(f"| `{parameter.name.upper()}`")]
            else:
                rows = [row for row in page.splitlines()
                        if all(f"`{o}`" in row for o in parameter.opts + parameter.secondary_opts)]
            assert len(rows) == 1 and help_text in rows[0], f"segue {name}: {parameter.name} not in cli.md"


@pytest.mark.parametrize("path, make", [("cli.md", gen_docs.cli_markdown), ("api.md", gen_docs.api_markdown)])
def test_generated_docs_are_up_to_date(path, make):
    assert (DOCS / path).read_text(encoding="utf-8") == make(), f"docs/{path} is stale: run python -m tools.gen_docs"


def test_docstring_sections_render_in_both_styles():
    """numpy-style sections (``Parameters`` over ``----``, ``name : type`` and an indented description) and
    Google-style ones (``Args:``) become the same lists in api.md; other underlined titles stay bold titles."""
    numpy_style = inspect.cleandoc('''
        Summary.

        Parameters
        ----------
        positions : np.ndarray, shape (F, J, 3)
            World positions, file units;
            see :func:`segue.fk`.
        a, b : float
            Two numbers.
        scene
            Found when None.

        Returns
        -------
        dict
            The report.
        steps : np.ndarray
            Per frame.

        Raises
        ------
        ValueError
            On bad frames.

        Notes
        -----
        Text.
        ''')
    assert gen_docs.docstring_markdown(numpy_style) == "\n".join([
        "Summary.", "", "**Parameters**", "",
        "* `positions` (np.ndarray, shape (F, J, 3)): World positions, file units; see `segue.fk`.",
        "* `a`, `b` (float): Two numbers.", "* `scene`: Found when None.", "",
        "**Returns**", "", "* `dict`: The report.", "* `steps` (np.ndarray): Per frame.", "",
        "**Raises**", "", "* `ValueError`: On bad frames.", "", "**Notes**", "", "Text.",
    ])
    google_style = "Summary.\n\nArgs:\n    positions (np.ndarray): World positions,\n        file units.\n"
    assert gen_docs.docstring_markdown(google_style) == (
        "Summary.\n\n**Args**\n\n* `positions` (np.ndarray): World positions, file units.")


# ------------------------------------------------------------------------------------------ README commands


def test_readme_set_up_commands_are_the_ones_ci_runs():
    text = README.read_text(encoding="utf-8")
    intro = text.split("\n## ", 1)[0]
    install, tests = (body.strip() for body, _ in blocks(README, "sh")[:2])
    assert f"```sh\n{install}\n```" in intro and f"```sh\n{tests}\n```" in intro
    assert install.endswith("pip install . && segue demo")
    assert tests.endswith('pip install ".[test]" && python -m pytest')
    assert install.split(" && pip ")[0] == tests.split(" && pip ")[0]  # the same venv
    ci = (REPO / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert tests in ci, ".ci/run must run the README's test command verbatim"


def quick_start_commands() -> list[list[str]]:
    text = section(README.read_text(encoding="utf-8"), "Quick start")
    body = next(m["body"] for m in _FENCE.finditer("\n" + text) if m["lang"] == "sh")
    commands = [shlex.split(line, comments=True) for line in body.splitlines() if line.strip()]
    return [c for c in commands if c]


def test_quick_start_has_the_four_everyday_commands():
    assert [c[:2] for c in quick_start_commands()] == [
        ["segue", "transition"], ["segue", "inbetween"], ["segue", "cleanup"], ["segue", "balance"]]


@pytest.mark.parametrize("command", quick_start_commands(), ids=lambda c: c[1])
def test_quick_start_commands_run_as_written(command, example_folder):
    environment = {**os.environ, "PYTHONPATH": str(REPO / "src")}
    done = subprocess.run([sys.executable, "-m", "segue", *command[1:]], cwd=example_folder, env=environment,
                          capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    outputs = [command[i + 1] for i, word in enumerate(command) if word in ("-o", "--output", "--report-json")]
    assert outputs and all((example_folder / o).stat().st_size > 0 for o in outputs)
    assert read_bvh(example_folder / command[command.index("-o") + 1]).num_frames > 0


def test_readme_picture_is_committed_and_small():
    pictures = re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", README.read_text(encoding="utf-8"))
    assert pictures
    for picture in pictures:
        assert 0 < (REPO / picture).stat().st_size < 150_000, picture


def test_readme_numbers_appear_in_the_documents_they_cite():
    """Every number in a row of the README's table of numbers is in the document the row links to."""
    table = section(README.read_text(encoding="utf-8"), "Numbers")
    rows = [row for row in table.splitlines() if row.startswith("| ") and "](docs/" in row]
    assert len(rows) >= 8
    for row in rows:
        source = re.search(r"\]\((docs/[^)#]+)", row).group(1)
        cited = (REPO / source).read_text(encoding="utf-8")
        claim = re.sub(r"\[[^\]]*\]\([^)]*\)", "", row)
        for number in re.findall(r"\d[\d,]*(?:\.\d+)?(?:e-?\d+)?", claim):
            assert number in cited, f"{number!r} of the README row {row[:60]!r}… is not in {source}"


def test_readme_and_docs_links_resolve():
    for page in PAGES:
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text(encoding="utf-8")):
            if "://" in target:
                continue
            assert (page.parent / target).exists(), f"{page.name} links to missing {target}"


def test_every_name_the_architecture_page_gives_exists():
    """docs/architecture.md names modules, functions and classes by dotted path (``segue.feet.ik.solve_limb``):
    each is a module, or a name of the longest module its path starts with."""
    text = (DOCS / "architecture.md").read_text(encoding="utf-8")
    names = sorted(set(re.findall(r"`(segue(?:\.\w+)+)`", text)))
    assert len(names) > 60
    missing = []
    for name in names:
        parts = name.split(".")
        for cut in range(len(parts), 0, -1):
            try:
                target = importlib.import_module(".".join(parts[:cut]))
            except ImportError:
                continue
            for attribute in parts[cut:]:
                target = getattr(target, attribute, None)
            if target is None:
                missing.append(name)
            break
    assert not missing, f"docs/architecture.md names what the code lacks: {missing}"
    rows = dict(re.findall(r"^\| `(segue\.\w+)` \| (.*) \|$", section(text, "The layers"), flags=re.MULTILINE))
    unlisted = [m.name for m in pkgutil.walk_packages(segue.__path__, "segue.") if m.name.count(".") == 2
                and f"`{m.name.rsplit('.', 1)[1]}`" not in rows.get(m.name.rsplit(".", 1)[0], "")]
    assert not unlisted, f"modules missing from their layer's row in docs/architecture.md: {unlisted}"


def test_regenerate_runs_every_generator_and_can_keep_a_benchmark_section():
    from benchmarks.regenerate import STEPS, commands

    steps = dict(commands([]))
    assert list(steps) == list(STEPS) and steps["docs"] == ["-m", "tools.gen_docs"]
    kept = dict(commands(["load"]))["benchmarks"]
    assert kept[:2] == ["-m", "benchmarks"] and "load" not in kept and {"ik", "cleanup", "balance"} <= set(kept)
    with pytest.raises(SystemExit):
        commands(["nonsense"])


def test_version_is_single_sourced():
    pyproject = (REPO / "pyproject.toml").read_text(encoding="utf-8")
    assert 'dynamic = ["version"]' in pyproject and 'version = { attr = "segue.version.__version__" }' in pyproject
    changelog = (REPO / "CHANGELOG.md").read_text(encoding="utf-8")
    assert re.search(rf"^## \[{re.escape(segue.__version__)}\]", changelog, flags=re.MULTILINE)
    environment = {**os.environ, "PYTHONPATH": str(REPO / "src")}
    done = subprocess.run([sys.executable, "-m", "segue", "--version"], env=environment, capture_output=True,
                          text=True, timeout=60, check=False)
    assert done.returncode == 0 and done.stdout.strip() == f"segue {segue.__version__}"


# ------------------------------------------------------------------------------------------ Python examples


def python_pages() -> list[Path]:
    """The pages with Python examples; api.md's Python blocks are the signatures of the reference."""
    return [page for page in PAGES if page.name != "api.md" and blocks(page, "python")]


@pytest.mark.parametrize("page", python_pages(), ids=lambda p: p.name)
def test_python_examples_run(page, example_folder, capsys):
    namespace: dict = {"__name__": "__example__"}
    ran = 0
    for body, before in blocks(page, "python"):
        if before.strip().startswith("<!-- not run:"):
            continue
        exec(compile(body, f"{page.name} example", "exec"), namespace)  # noqa: S102 - the docs' own examples
        ran += 1
    assert ran, f"{page.name}: every Python block is marked not run"


def test_json_examples_are_valid_json():
    for page in PAGES:
        for body, before in blocks(page, "json"):
            json.loads(body)
