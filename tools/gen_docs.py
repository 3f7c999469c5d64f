"""``python -m tools.gen_docs [--check]``: write ``docs/cli.md`` and ``docs/api.md`` from the code.

* ``docs/cli.md`` comes from the typer application (:data:`segue.cli.app`, through ``typer.main.get_command``):
  every command with its help, usage, arguments and options (names, type, default, help text).
* ``docs/api.md`` comes from the public API: the names of ``segue.__all__``, then, module by module, every
  public function and class (``__all__`` where a module defines it, else the names without a leading
  underscore defined in the module itself) with its signature (:func:`inspect.signature`) and docstring
  (numpy-style ``Parameters`` / ``Returns`` / ``Raises`` / ``Attributes`` sections and Google-style ``Args:``
  sections alike turned into lists), the public methods and properties of each class, and the module's
  constants with their values and ``#:`` comments.

``--check`` writes nothing and exits with status 1 when a file is not what the code would give
(``tests/test_docs.py`` makes the same comparison, so a stale document fails CI).
"""

from __future__ import annotations

import argparse
import ast
import functools
import importlib
import inspect
import pkgutil
import re
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO / "src") not in sys.path:
    sys.path.insert(0, str(REPO / "src"))

import typer.main

import segue
import segue.cli

CLI_DOC = REPO / "docs" / "cli.md"
API_DOC = REPO / "docs" / "api.md"

#: modules not in the API reference: the ``python -m segue`` entry point.
EXCLUDED_MODULES = ("segue.__main__",)
#: reading order of the API reference (a module not listed follows the others of its package).
MODULE_ORDER = (
    "segue.model", "segue.model.rotation", "segue.model.skeleton", "segue.model.motion", "segue.model.intervals",
    "segue.model.contacts", "segue.io", "segue.io.files", "segue.io.textfiles", "segue.io.bvh", "segue.io.contact_files",
    "segue.kinematics", "segue.kinematics.forward", "segue.kinematics.dofs", "segue.kinematics.com",
    "segue.kinematics.derivatives", "segue.kinematics.smoothing",
    "segue.character", "segue.character.bodymap", "segue.character.scene", "segue.character.segments", "segue.feet",
    "segue.feet.detection", "segue.feet.ik", "segue.feet.planting", "segue.feet.gait", "segue.feet.cleanup",
    "segue.balance",
    "segue.balance.support", "segue.balance.zmp", "segue.balance.pose", "segue.balance.displacement",
    "segue.balance.feet", "segue.balance.window", "segue.synthesis", "segue.synthesis.checks",
    "segue.synthesis.placement", "segue.synthesis.seams", "segue.synthesis.cut", "segue.synthesis.carried",
    "segue.synthesis.window", "segue.synthesis.steps", "segue.synthesis.support", "segue.synthesis.balancing",
    "segue.synthesis.frame_index", "segue.synthesis.matching", "segue.synthesis.library_files",
    "segue.synthesis.transition",
    "segue.synthesis.inbetween", "segue.metrics", "segue.metrics.measure", "segue.metrics.summary",
    "segue.metrics.settings", "segue.metrics.lafan", "segue.render",
    "segue.render.strip", "segue.render.animation", "segue.render.report", "segue.render.edit_report",
    "segue.render.overlays", "segue.render.camera", "segue.render.drawing", "segue.render.viewer", "segue.cli",
    "segue.cli.commands", "segue.cli.demo", "segue.data", "segue.version", "segue.deprecated",
)
#: order of the commands in the CLI reference: the everyday ones first (a command not listed follows).
COMMAND_ORDER = (
    "transition", "inbetween", "cleanup", "balance", "contacts", "metrics", "info", "convert", "render",
    "report", "view", "demo",
)
_CONSTANT = re.compile(r"^[A-Z][A-Z0-9_]*$")
_SECTION = re.compile(r"^(Args|Arguments|Attributes|Returns|Raises|Yields|Note|Notes|Example|Examples):\s*$")
_ENTRY = re.compile(r"^([\w*]+(?:, [\w*]+)*)(?: \(([^)]*)\))?: (.*)$")
#: numpy-style sections whose body is a list of entries (``name : type`` or a type, then an indented description).
NUMPY_ENTRY_SECTIONS = ("Parameters", "Other Parameters", "Attributes", "Returns", "Yields", "Receives", "Raises",
                        "Warns")
#: the entry sections whose heads name something (``name : type``, or a bare name); the others may give a type alone.
_NAMED_SECTIONS = ("Parameters", "Other Parameters", "Attributes", "Receives")
_NUMPY_HEAD = re.compile(r"^(\*{0,2}\w+(?:\s*,\s*\*{0,2}\w+)*)\s+:\s*(.*)$")
_UNDERLINE = re.compile(r"-{3,}|={3,}")
_ROLE = re.compile(r":(?:func|class|meth|data|mod|attr|exc|obj):`(~?)([^`]+)`")


# --------------------------------------------------------------------------------------------- shared


def slug(heading: str) -> str:
    """The anchor GitHub gives a Markdown heading: lower case, punctuation dropped, spaces as ``-``."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def _cell(text: str) -> str:
    """Text fit for one Markdown table cell."""
    return " ".join(text.split()).replace("|", "\\|")


def _paragraphs(text: str) -> list[str]:
    """The paragraphs of a help text or docstring, each joined into one line."""
    return [" ".join(p.split()) for p in re.split(r"\n\s*\n", inspect.cleandoc(text or "")) if p.strip()]


def _rst_inline(text: str) -> str:
    """reST inline markup as Markdown: ````x```` and ``:func:`x``` become ```x```."""
    text = _ROLE.sub(lambda m: "`" + (m.group(2).rsplit(".", 1)[-1] if m.group(1) else m.group(2)) + "`", text)
    return re.sub(r"``(.+?)``", r"`\1`", text)


# ------------------------------------------------------------------------------------------------ CLI


def _annotation(callback, name: str) -> str:
    """The annotation (as written) of parameter ``name`` of a command's function."""
    parameter = inspect.signature(callback).parameters.get(name)
    if parameter is None or parameter.annotation is inspect.Parameter.empty:
        return ""
    annotation = parameter.annotation
    return annotation if isinstance(annotation, str) else inspect.formatannotation(annotation)


def _value_kind(annotation: str) -> str:
    """``PATH``, ``INTEGER``, ``FLOAT`` or ``TEXT`` from an annotation such as ``Optional[list[Path]]``."""
    inner = re.sub(r"^(Optional|list|List|tuple|Tuple)\[(.*)\]$", r"\2", annotation.replace(" ", ""))
    inner = re.sub(r"^(Optional|list|List)\[(.*)\]$", r"\2", inner).split(",")[0].replace("|None", "")
    return {"Path": "PATH", "int": "INTEGER", "float": "FLOAT", "str": "TEXT", "bool": "flag"}.get(inner, inner.upper())


def _default(parameter) -> str:
    if parameter.required:
        return "required"
    if getattr(parameter, "is_flag", False) and parameter.secondary_opts:
        return f"`{parameter.opts[0] if parameter.default else parameter.secondary_opts[0]}`"
    if getattr(parameter, "is_flag", False) or parameter.default in (None, [], ()):
        return ""
    return f"`{parameter.default}`"


def commands() -> dict:
    """The click commands of the ``segue`` application by name, in :data:`COMMAND_ORDER`; a group of commands
    (``segue batch``) followed by its commands (``batch cleanup``, …)."""
    group = typer.main.get_command(segue.cli.app)
    names = sorted(group.commands, key=lambda n: (COMMAND_ORDER.index(n) if n in COMMAND_ORDER else len(COMMAND_ORDER)))
    table = {}
    for name in names:
        table[name] = group.commands[name]
        for sub, command in getattr(group.commands[name], "commands", {}).items():
            table[f"{name} {sub}"] = command
    return table


def command_usage(name: str, command) -> str:
    arguments = []
    for parameter in command.params:
        if parameter.param_type_name == "argument":
            many = parameter.nargs == -1
            arguments.append(parameter.name.upper() + ("..." if many else ""))
    return " ".join([f"segue {name}", *arguments, "[OPTIONS]"])


def cli_markdown() -> str:
    """The text of ``docs/cli.md``."""
    group = typer.main.get_command(segue.cli.app)
    intro = _paragraphs(segue.cli.__doc__)
    lines = [
        "# Command line",
        "",
        "Generated by `python -m tools.gen_docs` from the typer application (`segue.cli.app`); do not edit by",
        "hand. `segue --help` and `segue COMMAND --help` print the same help.",
        "",
        _rst_inline(" ".join(_paragraphs(group.help))),
        "",
        *[_rst_inline(p) + "\n" for p in intro[1:]],
        "Every command also takes `--help`; `segue --version` prints the version. `python -m segue` is the same",
        "as `segue`.",
        "",
        "| command | what it does |",
        "| :--- | :--- |",
    ]
    table = commands()
    for name, command in table.items():
        summary = _paragraphs(command.help)[0] if command.help else ""
        lines.append(f"| [`segue {name}`](#{slug('segue ' + name)}) | {_cell(summary)} |")
    for name, command in table.items():
        lines += ["", f"## segue {name}", "", f"`{command_usage(name, command)}`", ""]
        lines += [_rst_inline(p) + "\n" for p in _paragraphs(command.help)]
        arguments = [p for p in command.params if p.param_type_name == "argument"]
        options = [p for p in command.params if p.param_type_name == "option"]
        if arguments:
            lines += ["| argument | type | | help |", "| :--- | :--- | :--- | :--- |"]
            for parameter in arguments:
                kind = _value_kind(_annotation(command.callback, parameter.name))
                count = "one or more" if parameter.nargs == -1 else ("required" if parameter.required else "")
                lines.append(f"| `{parameter.name.upper()}` | {kind} | {count} | {_cell(parameter.help or '')} |")
            lines.append("")
        lines += ["| option | type | default | help |", "| :--- | :--- | :--- | :--- |"]
        for parameter in options:
            names = ", ".join(f"`{o}`" for o in [*parameter.opts, *parameter.secondary_opts])
            kind = parameter.metavar or _value_kind(_annotation(command.callback, parameter.name))
            if getattr(parameter, "multiple", False):
                kind += " (repeatable)"
            lines.append(f"| {names} | {kind} | {_default(parameter)} | {_cell(parameter.help or '')} |")
        lines.append("| `--help` | flag |  | Show the help and exit. |")
    return "\n".join(lines).replace("\n\n\n", "\n\n").rstrip() + "\n"


# ------------------------------------------------------------------------------------------------ API


def public_modules() -> list[str]:
    """Every module of the package except :data:`EXCLUDED_MODULES`, in :data:`MODULE_ORDER`; a module not
    listed follows the listed modules of its package (in alphabetical order), or comes last."""
    found = [m.name for m in pkgutil.walk_packages(segue.__path__, "segue.") if m.name not in EXCLUDED_MODULES]
    found += [name for name in ("segue.render",) if name not in found]
    ordered = [name for name in MODULE_ORDER if name in found]
    for name in sorted(name for name in found if name not in MODULE_ORDER):
        package = name.rsplit(".", 1)[0]
        siblings = [k for k, listed in enumerate(ordered) if listed == package or listed.startswith(package + ".")]
        ordered.insert(siblings[-1] + 1 if siblings and package != "segue" else len(ordered), name)
    return ordered


def module(name: str):
    """The module object (``import_module``: ``segue.balance`` as an attribute of ``segue`` is a function)."""
    return importlib.import_module(name)


def command_functions() -> set:
    """The functions behind the CLI commands (documented in cli.md, not in api.md)."""
    return {inspect.unwrap(command.callback) for command in commands().values() if command.callback is not None}


def public_names(name: str) -> list[str]:
    """The public functions and classes of module ``name``: its ``__all__`` (those it defines itself), else
    the names without a leading underscore that it defines, in source order."""
    mod = module(name)
    callbacks = command_functions()
    names = getattr(mod, "__all__", None)
    if names is None:
        names = [n for n in vars(mod) if not n.startswith("_")]
    chosen = []
    for attribute in names:
        obj = getattr(mod, attribute)
        public = (inspect.isfunction(obj) or inspect.isclass(obj)) and obj.__module__ == name
        if public and inspect.unwrap(obj) not in callbacks:
            chosen.append(attribute)
    return chosen


def reexports(name: str) -> list[str]:
    """Names of ``__all__`` that module ``name`` imports from elsewhere."""
    mod = module(name)
    return [n for n in getattr(mod, "__all__", ()) if getattr(getattr(mod, n), "__module__", None) != name]


def members(cls) -> list[tuple[str, object]]:
    """Public methods and properties a class defines itself, in source order."""
    found = []
    for attribute, value in vars(cls).items():
        if attribute.startswith("_"):
            continue
        if isinstance(value, (staticmethod, classmethod)):
            value = value.__func__
        if isinstance(value, functools.cached_property):
            value = property(value.func)
        if isinstance(value, property) or inspect.isfunction(value):
            found.append((attribute, value))
    return found


def constants(name: str) -> list[tuple[str, str, str]]:
    """``(name, value as written, #: comment)`` of the upper-case constants assigned in module ``name``."""
    path = inspect.getsourcefile(module(name))
    source = Path(path).read_text(encoding="utf-8")
    lines = source.splitlines()
    found = []
    for node in ast.parse(source).body:
        targets = node.targets if isinstance(node, ast.Assign) else [node.target] if isinstance(node, ast.AnnAssign) else []
        if len(targets) != 1 or not isinstance(targets[0], ast.Name) or node.value is None:
            continue
        constant = targets[0].id
        if not _CONSTANT.match(constant):
            continue
        value = ast.get_source_segment(source, node.value) or ""
        value = " ".join(value.split())
        comment, row = [], node.lineno - 2
        while row >= 0 and lines[row].lstrip().startswith("#:"):
            comment.insert(0, lines[row].lstrip()[2:].strip())
            row -= 1
        shown = f"`{value}`" if len(value) <= 70 else "(see the source)"
        found.append((constant, shown, _rst_inline(" ".join(comment))))
    return found


class _Shown:
    """An annotation or default shown as given text (``inspect.Signature`` prints reprs)."""

    def __init__(self, text: str):
        self.text = text

    def __repr__(self) -> str:
        return self.text


def signature(obj, qualified: str) -> str | None:
    """``qualified(params) -> return`` with annotations as written, wrapped one parameter a line when long."""
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return None

    def shown(annotation):
        if annotation is inspect.Parameter.empty:
            return annotation
        return _Shown(annotation if isinstance(annotation, str) else inspect.formatannotation(annotation))

    parameters = []
    for parameter in sig.parameters.values():
        default = parameter.default
        if default is not inspect.Parameter.empty:
            default = _Shown(re.sub(r" at 0x[0-9a-fA-F]+", "", repr(default)))
        parameters.append(parameter.replace(annotation=shown(parameter.annotation), default=default))
    returns = inspect.Signature.empty if inspect.isclass(obj) else shown(sig.return_annotation)
    sig = sig.replace(parameters=parameters, return_annotation=returns)
    text = f"{qualified}{sig}"
    if len(text) <= 110:
        return text
    kind = inspect.Parameter
    listed = list(sig.parameters.values())
    starred = any(p.kind is kind.VAR_POSITIONAL for p in listed)
    parts = []
    for index, parameter in enumerate(listed):
        if parameter.kind is kind.KEYWORD_ONLY and not starred and (index == 0 or listed[index - 1].kind is not kind.KEYWORD_ONLY):
            parts.append("*")
        parts.append(str(parameter))
        if parameter.kind is kind.POSITIONAL_ONLY and (index + 1 == len(listed) or listed[index + 1].kind is not kind.POSITIONAL_ONLY):
            parts.append("/")
    returns = "" if sig.return_annotation is inspect.Signature.empty else f" -> {sig.return_annotation!r}"
    return f"{qualified}(\n" + "".join(f"    {part},\n" for part in parts) + f"){returns}"


def _is_heading(lines: list[str], index: int) -> bool:
    """Whether ``lines[index]`` is a section title underlined by the next line (``Parameters`` over ``----``)."""
    return (index + 1 < len(lines) and bool(lines[index].strip()) and not lines[index].startswith(" ")
            and bool(_UNDERLINE.fullmatch(lines[index + 1].strip())))


def _numpy_entry(title: str, head: str, description: list[str]) -> str:
    """One entry of a numpy-style section as a list item: ``* `name` (type): description``.

    ``head`` is ``name : type``, a bare name (in the sections that name things) or a type alone (``Returns``,
    ``Raises``: an identifier such as ``ValueError`` is set as code)."""
    text = " ".join(" ".join(description).split())
    named = _NUMPY_HEAD.match(head)
    if named:
        names = ", ".join(f"`{n.strip()}`" for n in named.group(1).split(","))
        item = names + (f" ({named.group(2).strip()})" if named.group(2).strip() else "")
    elif title in _NAMED_SECTIONS:
        item = ", ".join(f"`{n.strip()}`" for n in head.split(","))
    else:
        item = f"`{head}`" if re.fullmatch(r"[\w.]+", head) else head
    return _rst_inline(f"* {item}: {text}" if text else f"* {item}")


def _numpy_section(title: str, block: list[str]) -> list[str]:
    """The Markdown of a numpy-style entry section whose (dedented) lines are ``block``."""
    entries: list[tuple[str, list[str]]] = []
    for row in block:
        if not row.strip():
            continue
        if not row.startswith((" ", "\t")):
            entries.append((row.strip(), []))
        elif entries:
            entries[-1][1].append(row.strip())
        else:
            entries.append((row.strip(), []))
    return ["", f"**{title}**", "", *(_numpy_entry(title, head, text) for head, text in entries), ""]


def _google_section(title: str, block: list[str]) -> list[str]:
    """The Markdown of a Google-style section (``Args:`` and its indented lines ``block``)."""
    entries: list[str] = []
    for row in inspect.cleandoc("\n".join(block)).splitlines():
        entry = _ENTRY.match(row) if title in ("Args", "Arguments", "Attributes") else None
        if entry and not row.startswith(" "):
            names = ", ".join(f"`{n}`" for n in entry.group(1).split(", "))
            kind = f" ({entry.group(2)})" if entry.group(2) else ""
            entries.append(f"* {names}{kind}: {entry.group(3)}")
        elif entries and row.strip():
            entries[-1] += " " + row.strip()
        elif row.strip():
            entries.append(row.strip())
    return ["", f"**{title}**", "", *(_rst_inline(e) for e in entries), ""]


def _indented_block(lines: list[str], index: int) -> tuple[list[str], int]:
    """The blank or indented lines from ``index`` on (trailing blanks dropped), and the index after them."""
    block = []
    while index < len(lines) and (not lines[index].strip() or lines[index].startswith(" ")):
        block.append(lines[index])
        index += 1
    while block and not block[-1].strip():
        block.pop()
    return block, index


def docstring_markdown(doc: str) -> str:
    """A docstring as Markdown: sections (numpy-style ``Parameters`` over ``----``, or Google-style ``Args:``)
    as bold titles with lists, other underlined titles bold, literal blocks fenced."""
    lines = inspect.cleandoc(doc).splitlines()
    out: list[str] = []
    index = 0
    while index < len(lines):
        line = lines[index]
        section = _SECTION.match(line)
        if section:
            block, index = _indented_block(lines, index + 1)
            out += _google_section(section.group(1), block)
            continue
        if _is_heading(lines, index) and line.strip() in NUMPY_ENTRY_SECTIONS:
            index += 2
            block = []
            while index < len(lines) and not _is_heading(lines, index):
                block.append(lines[index])
                index += 1
            out += _numpy_section(line.strip(), block)
            continue
        if _is_heading(lines, index):
            out += ["", f"**{_rst_inline(line.strip())}**", ""]
            index += 2
            continue
        if line.rstrip().endswith("::"):
            out.append(_rst_inline(line.rstrip()[:-1]))
            block, index = _indented_block(lines, index + 1)
            out += ["", "```", *inspect.cleandoc("\n".join(block)).splitlines(), "```", ""]
            continue
        out.append(_rst_inline(line))
        index += 1
    text = "\n".join(out)
    return re.sub(r"\n{3,}", "\n\n", text).strip()


def _summary(obj) -> str:
    doc = inspect.getdoc(obj) or ""
    return _rst_inline(_paragraphs(doc)[0]) if doc else ""


def _entry(qualified: str, obj, level: str = "###") -> list[str]:
    lines = [f"{level} `{qualified}`", ""]
    target = obj.fget if isinstance(obj, property) else obj
    text = None if isinstance(obj, property) else signature(target, qualified.rsplit(".", 1)[-1] if level == "####" else qualified)
    if isinstance(obj, property):
        lines += ["*property*", ""]
    if text:
        lines += ["```python", text, "```", ""]
    doc = inspect.getdoc(target)
    lines += [docstring_markdown(doc) if doc else "*(no docstring)*", ""]
    return lines


def api_markdown() -> str:
    """The text of ``docs/api.md``."""
    lines = [
        "# Python API",
        "",
        "Generated by `python -m tools.gen_docs` from the docstrings and signatures of the code; do not edit by",
        "hand. Conventions (stated once in the modules that own them): quaternions `(w, x, y, z)`, unit, active,",
        "Hamilton product (`segue.rotation`); BVH Euler channels intrinsic in the listed order, in degrees;",
        "`Motion.rotations (F, J, 4)` and `Motion.translations (F, J, 3)` are local to each joint's parent",
        "(`segue.motion`); world up axis, floor and body height from `segue.scene.infer_scene`; lengths in",
        "file units unless a name says otherwise, thresholds as fractions of the body height. The method behind",
        "the functions is in [method.md](method.md); the command line in [cli.md](cli.md).",
        "",
        "## `segue`",
        "",
        _rst_inline(_paragraphs(segue.__doc__)[0]),
        "",
        f"`segue.__version__` is `{segue.__version__!r}`. `import segue` gives these names (`segue.__all__`):",
        "",
        "| name | defined in | summary |",
        "| :--- | :--- | :--- |",
    ]
    for name in segue.__all__:
        obj = getattr(segue, name)
        home = obj.__module__
        anchor = slug(f"`{home}.{obj.__name__}`")
        lines.append(f"| [`segue.{name}`](#{anchor}) | `{home}` | {_cell(_summary(obj))} |")
    lines += ["", "Modules:", ""]
    names = public_modules()
    for name in names:
        lines.append(f"* [`{name}`](#{slug('`' + name + '`')}): {_cell(_summary(module(name)))}")
    for name in names:
        mod = module(name)
        lines += ["", f"## `{name}`", "", _rst_inline(_paragraphs(mod.__doc__)[0]) if mod.__doc__ else "*(no docstring)*", ""]
        again = reexports(name)
        if again:
            lines += ["Also exported here:", ""]
            for attribute in again:
                obj = getattr(mod, attribute)
                if inspect.isfunction(obj) or inspect.isclass(obj):
                    anchor = slug(f"`{obj.__module__}.{obj.__name__}`")
                    lines.append(f"* [`{attribute}`](#{anchor}) (`{obj.__module__}.{obj.__name__}`)")
                else:
                    lines.append(f"* `{attribute}` = `{obj!r}`")
            lines.append("")
        table = constants(name)
        if table:
            lines += ["| constant | value | meaning |", "| :--- | :--- | :--- |"]
            lines += [f"| `{c}` | {_cell(v)} | {_cell(m)} |" for c, v, m in table]
            lines.append("")
        for attribute in public_names(name):
            obj = getattr(mod, attribute)
            lines += _entry(f"{name}.{attribute}", obj)
            if inspect.isclass(obj):
                for member, value in members(obj):
                    lines += _entry(f"{attribute}.{member}", value, "####")
    return re.sub(r"\n{3,}", "\n\n", "\n".join(lines)).rstrip() + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tools.gen_docs", description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 if a file is out of date")
    args = parser.parse_args(argv)
    stale = []
    for path, text in ((CLI_DOC, cli_markdown()), (API_DOC, api_markdown())):
        current = path.read_text(encoding="utf-8") if path.exists() else None
        if current == text:
            continue
        stale.append(path)
        if not args.check:
            from segue.io.files import atomic_write

            with atomic_write(path, "w", encoding="utf-8") as handle:
                handle.write(text)
            print(f"wrote {path.relative_to(REPO)}", file=sys.stderr)
    if args.check and stale:
        print("out of date (run python -m tools.gen_docs): " + ", ".join(str(p.relative_to(REPO)) for p in stale),
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
