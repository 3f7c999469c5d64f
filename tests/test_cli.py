"""The command line: info on every shared skeleton, convert, errors as one line with exit code 2, --version."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from segue import __version__, balance, read_bvh, write_bvh
from segue.character.bodymap import BodyMapError, find_body_map
from segue.cli import app
from segue.cli.commands import parse_frames
from segue.data import bundled, bundled_path

from .conftest import corpus_params, shared

SRC = Path(__file__).resolve().parents[1] / "src"
runner = CliRunner()


def segue(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    """Run ``python -m segue`` in a subprocess, as a user would."""
    env = dict(os.environ, PYTHONPATH=str(SRC))
    return subprocess.run(
        [sys.executable, "-m", "segue", *args], capture_output=True, text=True, env=env, cwd=cwd, timeout=120
    )


@pytest.mark.parametrize("path", corpus_params())
def test_info_json_has_the_facts(path):
    result = runner.invoke(app, ["info", str(path), "--json"])
    assert result.exit_code == 0, result.stderr
    facts = json.loads(result.stdout)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        motion = read_bvh(path)
    skeleton = motion.skeleton
    assert facts["file"] == str(path)
    assert facts["joints"] == skeleton.num_joints and facts["end_sites"] == skeleton.num_end_sites
    assert facts["channels"] == skeleton.num_channels
    assert facts["frames"] == motion.num_frames and facts["fps"] == motion.fps
    assert facts["duration_s"] == pytest.approx((motion.num_frames - 1) / motion.fps)
    assert facts["roots"] == [skeleton.names[r] for r in skeleton.roots]
    assert sum(facts["rotation_orders"].values()) == skeleton.num_joints
    assert facts["scene"]["up"] in {"+X", "-X", "+Y", "-Y", "+Z", "-Z"}
    assert facts["scene"]["height"] > 0
    try:
        body = find_body_map(motion)
    except BodyMapError as error:
        assert facts["body_map"] is None and facts["body_map_error"] == str(error)
    else:
        assert facts["body_map"] == body.named(skeleton) and facts["body_map_error"] is None


def test_info_table_is_readable():
    path = bundled_path("cmu-cgspeed__01_01")
    result = runner.invoke(app, ["info", str(path)], env={"COLUMNS": "120"})
    assert result.exit_code == 0
    text = result.stdout
    for expected in (
        "31 (7 End Sites, 96 channels)",
        "2752 at 120 fps (22.93 s)",
        "ZYX×31",
        "+Y, facing +Z",
        "unit guess: cmu",
        "found by names",
        "LeftUpLeg → LeftLeg → LeftFoot → LeftToeBase",
        "(LeftShoulder) LeftArm → LeftForeArm → LeftHand",
    ):
        assert expected in text, expected


def test_info_of_several_files_is_a_json_list():
    paths = [str(p) for p in bundled()[:2]]
    facts = json.loads(runner.invoke(app, ["info", *paths, "--json"]).stdout)
    assert [f["file"] for f in facts] == paths


def test_info_with_a_mapping_file(tmp_path):
    mapping = tmp_path / "map.json"
    mapping.write_text(json.dumps({"head": "Neck1"}))
    result = runner.invoke(app, ["info", str(bundled_path("cmu-cgspeed__walk")), "--json", "--map", str(mapping)])
    facts = json.loads(result.stdout)
    assert facts["body_map"]["head"] == "Neck1"
    assert facts["body_map"]["method"] == "names and a mapping"
    mapping.write_text(json.dumps({"head": "Kopf"}))
    result = runner.invoke(app, ["info", str(bundled_path("cmu-cgspeed__walk")), "--map", str(mapping)])
    assert result.exit_code == 2
    assert "no joint named 'Kopf'" in result.stderr


def test_convert_trims_resamples_and_sets_precision(tmp_path):
    source = bundled_path("cmu-cgspeed__01_01")
    out = tmp_path / "out.bvh"
    result = runner.invoke(app, ["convert", str(source), "-o", str(out), "--frames", "100:501", "--fps", "30", "--precision", "3"])
    assert result.exit_code == 0, result.stderr
    assert f"wrote {out}: 101 frames at 30 fps" in result.stdout
    original, converted = read_bvh(source), read_bvh(out)
    assert converted.num_frames == 101 and converted.fps == 30.0
    assert converted.skeleton.channels == original.skeleton.channels
    rows = out.read_text().split("Frame Time:")[1].splitlines()[1:]
    assert all(len(value.split(".")[1]) == 3 for value in rows[0].split())
    # Kept frames are every fourth of 100..500; positions to the 3 decimals written.
    assert np.abs(converted.translations[:, 0] - original.translations[100:501:4, 0]).max() <= 5e-4 + 1e-12


def test_convert_with_a_step_and_negative_frames(tmp_path):
    out = tmp_path / "tail.bvh"
    result = runner.invoke(app, ["convert", str(bundled_path("games105__walk60")), "-o", str(out), "--frames", "-20::2"])
    assert result.exit_code == 0, result.stderr
    assert read_bvh(out).num_frames == 10


def one_line_error(result: subprocess.CompletedProcess) -> str:
    assert result.returncode == 2, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr
    assert lines[0].startswith("segue: error: ")
    return lines[0]


def test_bad_input_gives_one_line_and_exit_code_2(tmp_path):
    clip = tmp_path / "clip.bvh"
    clip.write_bytes(bundled_path("games105__walk60").read_bytes())
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n}\n")
    cases = {
        "malformed": (["info", str(bad)], "bad.bvh, line 5: expected an OFFSET value of joint 'Hips', found '}'"),
        "missing file": (["info", str(tmp_path / "absent.bvh")], "absent.bvh: cannot read the file"),
        "folder": (["info", str(tmp_path)], "cannot read the file"),
        "output is input": (["convert", str(clip), "-o", str(clip)], "refusing to overwrite the input file"),
        "bad frames": (["convert", str(clip), "-o", str(tmp_path / "o.bvh"), "--frames", "ten:20"], "frames 'ten:20': expected whole numbers"),
        "no frames": (["convert", str(clip), "-o", str(tmp_path / "o.bvh"), "--frames", "500:600"], "no frames selected (the clip has frames 0 to 181)"),
        "zero step": (["convert", str(clip), "-o", str(tmp_path / "o.bvh"), "--frames", "0:10:0"], "the step must be positive"),
        "bad fps": (["convert", str(clip), "-o", str(tmp_path / "o.bvh"), "--fps", "0"], "fps: expected a finite number > 0"),
        "bad precision": (["convert", str(clip), "-o", str(tmp_path / "o.bvh"), "--precision", "40"], "precision (decimals): expected a whole number 0 to 17"),
        "missing folder": (["convert", str(clip), "-o", str(tmp_path / "no" / "o.bvh")], "does not exist"),
    }
    for name, (args, phrase) in cases.items():
        line = one_line_error(segue(*args))
        assert phrase in line, (name, line)
    assert clip.read_bytes() == bundled_path("games105__walk60").read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.bvh", "clip.bvh"]


def test_shared_malformed_file_on_the_command_line():
    line = one_line_error(segue("info", str(shared("odd/rgbd__head_malformed.bvh"))))
    assert "rgbd__head_malformed.bvh, line 7: a second OFFSET line in joint 'head'" in line


def test_warnings_are_one_line_each(tmp_path):
    text = bundled_path("games105__walk60").read_text().replace("Frames: 182", "Frames: 200")
    clip = tmp_path / "clip.bvh"
    clip.write_text(text)
    line = text.splitlines().index("Frames: 200") + 1
    result = segue("info", str(clip), "--json")
    assert result.returncode == 0
    assert result.stderr.strip().splitlines() == [
        f"segue: warning: {clip}, line {line}: the header says Frames: 200 but 182 rows follow; using them"
    ]
    assert json.loads(result.stdout)["frames"] == 182


def test_version():
    result = segue("--version")
    assert result.returncode == 0
    assert result.stdout.strip() == f"segue {__version__}"


def test_no_arguments_shows_help():
    result = runner.invoke(app, [])
    assert "info" in result.stdout and "convert" in result.stdout


def test_parse_frames():
    """``--frames`` takes what Python slicing takes."""
    assert parse_frames("5", 10) == slice(5, 6)
    assert parse_frames(":3", 10) == slice(None, 3)
    assert list(range(10))[parse_frames("-3:", 10)] == [7, 8, 9]
    with pytest.raises(ValueError, match="expected A:B or A:B:STEP"):
        parse_frames("1:2:3:4", 10)


def test_transition_report_reads_support_none_as_the_transition_does(tmp_path):
    """``--support NONE`` (any case) leaves the feet alone, so with ``--no-balance`` the report has no separate
    blend to show: the result alone."""
    idle, walk = str(bundled_path("games105__idle")), str(bundled_path("games105__walk60"))
    folder = tmp_path / "r"
    result = runner.invoke(app, ["transition", idle, walk, "--support", "NONE", "--no-balance", "-q",
                                 "-o", str(tmp_path / "t.bvh"), "--report", str(folder)])
    assert result.exit_code == 0, result.stderr
    assert json.loads((folder / "report.json").read_text(encoding="utf-8"))["motions"] == ["result"]


def test_the_heavy_libraries_load_only_where_they_are_used():
    """``import segue`` loads neither the command line's nor the pictures' libraries; the command line loads
    rich when it prints, and matplotlib only for pictures."""
    heavy = ("matplotlib", "imageio", "PIL", "typer", "rich")
    probe = ("import sys, segue{extra}; print(' '.join(sorted({{m.split('.')[0] for m in sys.modules}} & "
             f"set({heavy!r}))))")
    env = dict(os.environ, PYTHONPATH=str(SRC))

    def loaded(extra: str = "") -> set[str]:
        done = subprocess.run([sys.executable, "-c", probe.format(extra=extra)], capture_output=True, text=True,
                              env=env, timeout=120, check=True)
        return set(done.stdout.split())

    assert loaded() == set()
    assert loaded(", segue.render, segue.render.edit_report, segue.metrics") == set()
    assert loaded(", segue.cli") == set()
    assert loaded(", segue.cli.commands") == {"typer"}


def _entry_points(libraries: str) -> tuple[str, str]:
    """Programs for ``python -c``: the command line through :func:`segue.cli.run` and through the typer
    application, each printing last on stderr which of ``libraries`` (Python literals, comma-separated) it
    loaded."""
    probe = ("import sys\ntry:\n    {code}\nfinally:\n    print(sorted({{m.split('.')[0] for m in sys.modules}} & "
             f"{{{{{libraries}}}}}), file=sys.stderr)")
    return (probe.format(code="sys.argv[0] = 'segue'; from segue.cli import run; run()"),
            probe.format(code="sys.argv[0] = 'segue'; from segue.cli.commands import app; app()"))


def test_version_and_info_answered_without_typer_as_typer_answers_them(tmp_path):
    """``segue --version`` and ``segue info FILE ... [--json]`` are answered without the typer application (its
    parsing imports pydantic): the same stdout, stderr and exit code, byte for byte, as the typer application
    gives for the same command line, also for bad input and warnings; other command lines go to typer."""
    walk, idle = str(bundled_path("games105__walk60")), str(bundled_path("games105__idle"))
    warned = tmp_path / "warned.bvh"
    warned.write_text(bundled_path("games105__walk60").read_text().replace("Frames: 182", "Frames: 200"))
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n}\n")
    mapping = tmp_path / "map.json"
    mapping.write_text("{}")
    env = dict(os.environ, PYTHONPATH=str(SRC), COLUMNS="100")
    quick, typer_app = _entry_points("'typer', 'pydantic'")

    def answer(code: str, *args: str) -> tuple:
        done = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, env=env,
                              timeout=120)
        *said, modules = done.stderr.splitlines() or [""]
        return (done.returncode, done.stdout, said), modules

    lines = [["--version"], ["info", walk], ["info", walk, "--json"], ["info", "--json", walk, idle],
             ["info", str(warned)], ["info", str(bad)], ["info", str(tmp_path / "absent.bvh")], ["info", str(tmp_path)]]
    for args in lines:
        (quick_answer, quick_modules), (typer_answer, _) = answer(quick, *args), answer(typer_app, *args)
        assert quick_answer == typer_answer, args
        assert quick_modules == "[]", args
    codes = {args[-1]: answer(quick, *args)[0][0] for args in lines}
    assert codes[str(bad)] == codes[str(tmp_path)] == 2 and codes[walk] == codes[idle] == 0
    for args in (["info", walk, "--map", str(mapping)], ["info", "--help"], ["info"]):
        (quick_answer, quick_modules), (typer_answer, _) = answer(quick, *args), answer(typer_app, *args)
        assert quick_answer == typer_answer, args
        assert "typer" in quick_modules, args
    # stdout's reader gone before the table is written: exit code 1 and nothing on stderr, as typer ends
    closed = ("import os, sys\nread, write = os.pipe()\nos.close(read)\nos.dup2(write, 1)\n"
              "sys.stdout = open(1, 'w', closefd=False)\nsys.argv[0] = 'segue'\n{code}")
    for code in ("from segue.cli import run; run()", "from segue.cli.commands import app; app()"):
        done = subprocess.run([sys.executable, "-c", closed.format(code=code), "info", walk], capture_output=True,
                              text=True, env=env, timeout=120)
        assert (done.returncode, done.stderr) == (1, ""), code



def test_inbetween_answered_without_typers_parsing_as_typer_answers_it(tmp_path):
    """``segue inbetween FILE -o OUT --gap A B ... [-q]`` calls the command without typer's parsing (which
    imports pydantic): the same stdout, stderr, exit code and output file, byte for byte, as the typer
    application gives, also for bad input; command lines with other options go to typer."""
    clip = tmp_path / "walk.bvh"
    write_bvh(read_bvh(bundled_path("games105__walk60"))[:70], clip)
    env = dict(os.environ, PYTHONPATH=str(SRC), COLUMNS="100")
    quick, typer_app = _entry_points("'pydantic'")

    def answer(code: str, *args: str) -> tuple:
        output = tmp_path / "filled.bvh"
        output.unlink(missing_ok=True)
        done = subprocess.run([sys.executable, "-c", code, "inbetween", str(clip), *args], capture_output=True,
                              text=True, env=env, timeout=300)
        *said, modules = done.stderr.splitlines() or [""]
        written = output.read_bytes() if output.exists() else None
        return (done.returncode, done.stdout.replace(str(tmp_path), "TMP"), said, written), modules

    out, answers = str(tmp_path / "filled.bvh"), []
    for args, modules in ((["--gap", "9", "30", "-o", out], "[]"), (["-q", "--gap", "9", "20", "--gap", "30", "45",
                                                                      "--output", out], "[]"),
                          (["--gap", "9", "300", "-o", out], "[]"), (["--gap", "9", "30", "-o", str(clip)], "[]"),
                          (["--gap", "9", "30", "-o", out, "--method", "interp"], "['pydantic']")):
        (quick_answer, quick_modules), (typer_answer, _) = answer(quick, *args), answer(typer_app, *args)
        assert quick_answer == typer_answer, args
        assert quick_modules == modules, args
        answers.append(quick_answer)
    assert [code for code, *_ in answers] == [0, 0, 2, 2, 0]
    assert answers[0][3] is not None and answers[2][3] is None


def test_balance_takes_the_jerk_tolerance_it_is_given(tmp_path):
    """``segue balance --jerk-tolerance`` is the API's ``jerk_tolerance``: at 0 a pass that makes the window
    rougher is refused, where the default tolerance keeps it."""
    clip = tmp_path / "jumps.bvh"
    write_bvh(read_bvh(bundled_path("cmu-cgspeed__01_01"))[:600], clip)
    out = tmp_path / "out.bvh"
    result = runner.invoke(app, ["balance", str(clip), "--frames", "0:120", "--balance", "zmp", "--jerk-tolerance",
                                 "0", "-q", "-o", str(out)])
    assert result.exit_code == 0, result.stderr
    source = read_bvh(clip)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        strict = balance(source, target="zmp", frames=slice(0, 120), jerk_tolerance=0.0)
        default = balance(source, target="zmp", frames=slice(0, 120))
    for motion, name in ((strict, "strict.bvh"), (default, "default.bvh")):
        write_bvh(motion, tmp_path / name)
    assert out.read_bytes() == (tmp_path / "strict.bvh").read_bytes()
    assert out.read_bytes() != (tmp_path / "default.bvh").read_bytes()


@pytest.mark.parametrize("command", ["transition", "inbetween"])
def test_the_blend_time_is_the_apis(command, tmp_path):
    """``--blend-time`` is the API's ``blend_time``: the output is the API's with it, and not the default's."""
    from segue import inbetween, transition

    walk, idle = read_bvh(bundled_path("games105__walk60")), read_bvh(bundled_path("games105__idle"))
    out = tmp_path / "out.bvh"
    if command == "transition":
        args = ["transition", str(bundled_path("games105__walk60")), str(bundled_path("games105__idle")),
                "--from", "60", "--to", "100", "--length", "30", "--support", "none"]

        def made(**options):
            return transition(walk, idle, 60, 100, 30, support=False, **options).motion
    else:
        args = ["inbetween", str(bundled_path("games105__walk60")), "--gap", "40", "70", "--method", "inertialize",
                "--support", "none"]

        def made(**options):
            return inbetween(walk, [(40, 70)], "inertialize", support=False, **options)
    result = runner.invoke(app, [*args, "--blend-time", "0.1", "-q", "-o", str(out)])
    assert result.exit_code == 0, result.stderr
    for motion, name in ((made(blend_time=0.1), "short.bvh"), (made(), "default.bvh")):
        write_bvh(motion, tmp_path / name)
    assert out.read_bytes() == (tmp_path / "short.bvh").read_bytes()
    assert out.read_bytes() != (tmp_path / "default.bvh").read_bytes()


def test_import_segue_loads_the_layers_above_balance_on_first_use():
    """``import segue`` stops at the balance layer; ``segue.transition``, ``segue.measure`` and ``segue.synthesis``
    import their packages when first used, and every name of ``segue.__all__`` is there."""
    probe = ("import sys, segue; before = {p for p in ('segue.synthesis', 'segue.metrics', 'segue.render', "
             "'segue.cli') if p in sys.modules}; names = [getattr(segue, n) for n in segue.__all__]; "
             "print(sorted(before), callable(segue.transition), callable(segue.balance), segue.synthesis.__name__, "
             "'segue.metrics' in sys.modules, set(segue.__all__) <= set(dir(segue)))")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True, timeout=120,
                          env=dict(os.environ, PYTHONPATH=str(SRC)))
    assert done.stdout.split() == ["[]", "True", "True", "segue.synthesis", "True", "True"]


@pytest.mark.parametrize("stderr", [False, True])
def test_print_line_prints_as_the_rich_console_prints_plain_text(capsys, stderr):
    """A plain line is printed as the commands' rich console prints it (no markup, highlighting, emoji or
    wrapping), with ``print`` where rich would leave it unchanged and by rich itself where it would not (tabs,
    control characters)."""
    import io

    from rich.console import Console

    from segue.cli.output import print_line

    lines = ["plain", "x" * 300, "[bold]not markup[/bold] :smile: http://a.b 1.5 cm", "  spaces  ", "é µ → 中文", "",
             "tab\there", "carriage\rreturn", "bell\x07"]
    for text in lines:
        expected = io.StringIO()
        Console(file=expected).print(text, markup=False, highlight=False, emoji=False, soft_wrap=True)
        print_line(text, stderr=stderr)
        printed = capsys.readouterr()
        assert (printed.err if stderr else printed.out) == expected.getvalue(), text
        assert (printed.out if stderr else printed.err) == ""
