"""``--report DIR`` on transition, inbetween, balance and cleanup, ``--quiet``, and ``segue demo``: the files
are written and hold the sections, metrics and plots each edit should show."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
from typer.testing import CliRunner

from segue import read_bvh
from segue.cli import app
from segue.data import bundled_path

from .chromium import run_check
from .conftest import jerk_reference

SRC = Path(__file__).resolve().parents[1] / "src"
IDLE, WALK = str(bundled_path("games105__idle")), str(bundled_path("games105__walk60"))
runner = CliRunner()
#: the headings every edit report has, in order.
HEADINGS = ["Key metrics", "Player", "Strips", "Plots", "Settings", "All metrics", "Motions"]


def read_report(folder: Path) -> tuple[str, dict, list[str]]:
    """The page, report.json and the captions of its figures."""
    page = (folder / "index.html").read_text(encoding="utf-8")
    summary = json.loads((folder / "report.json").read_text(encoding="utf-8"))
    captions = re.findall(r"<figcaption>(.*?)</figcaption>", page)
    return page, summary, captions


def check_common(folder: Path, motions: list[str]) -> tuple[str, dict, list[str]]:
    page, summary, captions = read_report(folder)
    assert re.findall(r"<h2>(.*?)</h2>", page) == HEADINGS
    assert summary["motions"] == motions
    for when in (["metrics_before"] if len(motions) > 1 else []) + ["metrics_after"]:
        metrics = summary[when]
        for key in ("foot_skate.all.mean_cm", "jerk.mean_per_s3", "balance.com.share_outside",
                    "balance.zmp.mean_outside_cm"):
            assert isinstance(metrics[key], (int, float)), key
        # The key metrics table shows the measured numbers (report.json holds them all).
        column = 2 if when == "metrics_after" else 1
        for label, key in (("foot skate during contacts, cm/s", "foot_skate.all.mean_per_s_cm"),
                           ("share of supported frames with the COM outside the support polygon",
                            "balance.com.share_outside")):
            row = re.search(rf"<tr><td>{re.escape(label)}</td><td>(.*?)</td><td>(.*?)</td>", page)
            assert row, label
            assert float(row.group(column)) == pytest.approx(metrics[key], rel=1e-3, abs=1e-12), label
    assert page.index("<h2>Key metrics</h2>") < page.index("<h2>Player</h2>") < page.index("<h2>All metrics</h2>")
    assert any(c.startswith("COM and ZMP margin") for c in captions)
    assert any(c.endswith("foot heights") for c in captions)
    assert sum(c.startswith("side view") or c.startswith("three-quarter view") for c in captions) == 2
    assert 'id="segue-data"' in page and "http://" not in page and "https://" not in page
    return page, summary, captions


def test_transition_report_with_balance(tmp_path):
    out, folder = tmp_path / "t.bvh", tmp_path / "report"
    result = runner.invoke(app, ["transition", IDLE, WALK, "--length", "60", "--balance", "--balance-target", "zmp",
                                 "-o", str(out), "--report", str(folder)])
    assert result.exit_code == 0, result.stderr
    assert "balance: " in result.stdout and f"wrote {folder / 'index.html'}" in result.stdout
    page, summary, captions = check_common(folder, ["blend", "result"])
    assert summary["settings"]["balance"] is True and summary["settings"]["length"] == 60
    motion = read_bvh(out)
    start = summary["settings"]["from"]
    assert f"Joint curves around frames {start}–{start + 61} (angle from the first frame shown)" in captions
    assert "the COM path planned for a ZMP reference" in result.stdout  # dynamic balance: no key frames
    # The seams of the transition are measured in both.
    assert f"seams.{start + 1}.velocity_jump.per_s" in summary["metrics_after"]
    data = json.loads(re.search(r'<script type="application/json" id="segue-data">(.*?)</script>', page).group(1))
    assert [m["frames"] for m in data["motions"]] == [motion.num_frames] * 2
    assert all(m["com"] is not None and m["support"] is not None for m in data["motions"])


def test_edit_report_plays_in_chromium(tmp_path):
    """The player of an edit report (support polygons and COM of both motions) runs without errors."""
    folder = tmp_path / "report"
    result = runner.invoke(app, ["transition", IDLE, WALK, "--length", "60", "--balance", "-q",
                                 "-o", str(tmp_path / "t.bvh"), "--report", str(folder)])
    assert result.exit_code == 0, result.stderr
    step = 170
    checked = run_check("check_report.js", (folder / "index.html").as_uri(), str(step))
    assert checked["errors"] == []
    assert all(url.startswith(("file://", "data:")) for url in checked["requests"]), checked["requests"]
    assert checked["whilePlaying"]["playing"] and checked["whilePlaying"]["frame"] > checked["started"]
    assert [m["frame"] for m in checked["drawn"]["motions"]] == [step, step]


def test_transition_quiet_and_without_report(tmp_path):
    result = runner.invoke(app, ["transition", IDLE, WALK, "-o", str(tmp_path / "t.bvh"), "--quiet"])
    assert result.exit_code == 0, result.stderr
    assert result.stdout == ""
    assert (tmp_path / "t.bvh").exists() and not (tmp_path / "report").exists()


def test_transition_report_without_support_or_balance_shows_the_result_alone(tmp_path):
    folder = tmp_path / "r"
    result = runner.invoke(app, ["transition", IDLE, WALK, "--support", "none", "--no-balance", "-q",
                                 "-o", str(tmp_path / "t.bvh"), "--report", str(folder)])
    assert result.exit_code == 0, result.stderr
    _, summary, captions = check_common(folder, ["result"])
    assert summary["metrics_before"] == {}
    assert not any(c.startswith("Balance displacement") for c in captions)


def test_inbetween_report(tmp_path):
    folder = tmp_path / "r"
    result = runner.invoke(app, ["inbetween", WALK, "--gap", "40", "70", "--gap", "150", "181", "--balance",
                                 "-o", str(tmp_path / "f.bvh"), "--report", str(folder), "-q"])
    assert result.exit_code == 0, result.stderr
    assert result.stdout == ""
    _, summary, captions = check_common(folder, ["original", "result"])
    assert summary["settings"]["gaps"] == ["40-70", "150-181"]
    assert [c for c in captions if c.startswith("Joint curves")] == [
        "Joint curves around frames 40–70 (angle from the first frame shown)",
        "Joint curves around frames 150–181 (angle from the first frame shown)",
    ]
    for seam in (41, 70, 151, 181):
        assert f"seams.{seam}.velocity_jump.ratio" in summary["metrics_before"]


@pytest.mark.filterwarnings("ignore::segue.balance.window.BalanceWarning")
def test_balance_report(tmp_path):
    folder = tmp_path / "r"
    result = runner.invoke(app, ["balance", WALK, "--frames", "20:120", "-o", str(tmp_path / "b.bvh"),
                                 "--report", str(folder)])
    assert result.exit_code == 0, result.stderr
    assert "COM outside the support polygon" in result.stdout
    _, summary, captions = check_common(folder, ["original", "result"])
    assert summary["settings"]["frames"] == "20:120"
    assert "Joint curves around frames 20–119 (angle from the first frame shown)" in captions


def test_cleanup_report(tmp_path):
    folder, report_json = tmp_path / "r", tmp_path / "c.json"
    result = runner.invoke(app, ["cleanup", WALK, "-o", str(tmp_path / "c.bvh"), "--report", str(folder),
                                 "--report-json", str(report_json)])
    assert result.exit_code == 0, result.stderr
    _, summary, _ = check_common(folder, ["original", "result"])
    # The page's metrics are those of --report-json (same contacts, same definitions).
    written = json.loads(report_json.read_text())
    assert summary["metrics_after"]["foot_skate.all.mean_cm"] == pytest.approx(
        written["after"]["foot_skate"]["all"]["mean_cm"])
    assert summary["metrics_before"]["foot_skate.all.mean_cm"] > summary["metrics_after"]["foot_skate.all.mean_cm"]


def test_report_errors_are_one_line(tmp_path):
    plain = tmp_path / "file.txt"
    plain.write_text("not a folder")
    cases = [
        ["transition", IDLE, WALK, "-o", str(tmp_path / "t.bvh"), "--report", str(plain)],
        ["transition", IDLE, WALK, "-o", str(tmp_path / "t.bvh"), "--balance", "--balance-target", "cop"],
        ["inbetween", WALK, "--gap", "10", "50", "-o", str(tmp_path / "i.bvh"), "--support-points",
         str(tmp_path / "missing.json")],
        ["cleanup", WALK, "-o", str(tmp_path / "c.bvh"), "--report", WALK],
    ]
    for args in cases:
        result = runner.invoke(app, args)
        assert result.exit_code == 2, args
        assert result.stderr.startswith("segue: error:") and len(result.stderr.strip().splitlines()) == 1, args


def test_metrics_support_points_on_the_command_line(tmp_path):
    points = tmp_path / "seat.json"
    points.write_text(json.dumps({"points": [{"joint": "RootJoint"}]}))
    with_points = runner.invoke(app, ["metrics", WALK, "--json", "--support-points", str(points)])
    without = runner.invoke(app, ["metrics", WALK, "--json"])
    assert with_points.exit_code == 0 and without.exit_code == 0, with_points.stderr
    supported = [json.loads(r.stdout)["balance"]["com"] for r in (without, with_points)]
    assert supported[1]["frames"] == read_bvh(WALK).num_frames >= supported[0]["frames"]
    assert supported[1]["share_outside"] <= supported[0]["share_outside"]


def test_demo_on_the_bundled_clips(tmp_path):
    """``segue demo`` as a user runs it: in a fresh folder, default output ``./segue-demo``."""
    env = dict(os.environ, PYTHONPATH=str(SRC))
    done = subprocess.run([sys.executable, "-m", "segue", "demo"], capture_output=True, text=True, env=env,
                          cwd=tmp_path, timeout=300)
    assert done.returncode == 0, done.stderr
    folder = tmp_path / "segue-demo"
    bvh, gif = folder / "walk_to_idle.bvh", folder / "walk_to_idle.gif"
    for path in (bvh, gif, folder / "report" / "index.html", folder / "report" / "report.json"):
        assert path.is_file() and path.stat().st_size > 0, path
        assert f"wrote {path.relative_to(tmp_path)}" in done.stdout
    motion = read_bvh(bvh)
    from segue.cli.demo import LENGTH_SECONDS

    assert motion.num_frames > LENGTH_SECONDS * read_bvh(WALK).fps  # the new frames and both clips around them
    frames = iio.imread(gif, index=None)
    assert frames.ndim == 4 and len(frames) > 10 and frames.shape[1:3] == (360, 480)
    assert np.ptp(frames[len(frames) // 2]) > 100  # something is drawn
    check_common(folder / "report", ["blend", "result"])
    for words in ("foot skate", "velocity jumps at the seams", "ZMP outside the support polygon",
                  "the COM path planned for a ZMP reference"):
        assert words in done.stdout
    again = subprocess.run([sys.executable, "-m", "segue", "demo", "-o", str(bvh)], capture_output=True, text=True,
                           env=env, cwd=tmp_path, timeout=120)
    assert again.returncode == 2 and again.stderr.startswith("segue: error:")


def test_the_demo_shows_balance_acting(tmp_path):
    """The demo's transition is one where balance has work: key poses are moved, the share of the new frames
    with the ZMP outside the support polygon and the distance outside drop, the COM gets no worse, the support
    feet stay where the unbalanced transition held them (or are listed where the displaced hips cannot reach
    them), the frames outside the transition are untouched and its seams join without a pop."""
    from segue.balance.settings import BalanceSettings
    from segue.character.bodymap import find_body_map
    from segue.character.scene import infer_scene
    from segue.cli.demo import CLIPS, run_demo
    from segue.kinematics.forward import world_positions
    from segue.metrics.measure import measure
    from segue.synthesis.transition import transition

    made = run_demo(tmp_path)
    report = made.result.balance
    assert report.target == "zmp" and report.loose_feet == ()
    before, after = report.before["zmp"], report.after["zmp"]
    # dynamic balance lowers the share of the supported new frames with the ZMP outside (docs/balance.md)
    assert after["share_outside"] < before["share_outside"]
    # the mean distance over all supported frames (0 inside), what the acceptance lowers by MIN_GAIN at least
    assert after["share_outside"] * after["mean_outside"] < before["share_outside"] * before["mean_outside"]
    assert report.after["com"]["share_outside"] <= report.before["com"]["share_outside"]
    # Over the whole clip, measured as the user sees it: less foot skate and no feet dragged over the floor.
    # (On the same contacts the blend's ZMP can read inside more often than the result's: the steps that replace
    # its slides stand on one foot; docs/balance.md.)
    blend, result = made.metrics["blend"], made.metrics["result"]
    assert result["foot_skate"]["all"]["mean_per_s"] < 0.1 * blend["foot_skate"]["all"]["mean_per_s"]
    slides = [metrics["foot_skate"]["floor_slide"]["all"]["total"] for metrics in (blend, result)]
    assert slides[1] < 0.01 * slides[0]
    # The same transition without balance: frames outside the window identical, support feet in place, the
    # seams as they were (the displacement is zero with zero velocity and acceleration there).
    a, b = (read_bvh(bundled_path(name)) for name in CLIPS)
    cut = made.result.cut
    plain = transition(a, b, cut.from_frame, cut.to_frame, cut.length, balance=False)
    start, stop = made.result.seams
    unbalanced = measure(plain.motion, contacts=made.result.contacts, seams=(start + 1, stop), sections=["seams"])
    for seam, entry in result["seams"].items():
        assert entry["velocity_jump"]["ratio"] < 1.5
        for name in ("velocity_jump", "acceleration_jump"):
            # as the transition without balance made it, or far below a pop (a tenth of the typical change)
            assert entry[name]["ratio"] <= max(1.1 * unbalanced["seams"][seam][name]["ratio"], 0.1)
    motion = made.result.motion
    for frames in (slice(None, start + 1), slice(stop, None)):
        assert np.array_equal(motion.rotations[frames], plain.motion.rotations[frames])
        assert np.array_equal(motion.translations[frames], plain.motion.translations[frames])
    assert not np.allclose(motion.rotations[start:stop], plain.motion.rotations[start:stop])
    body = find_body_map(motion.skeleton)
    height = infer_scene(motion, body).height
    # No rougher than JERK_TOLERANCE allows, measured over the window from third differences.
    window = slice(report.start, report.stop + 1)
    jerks = [jerk_reference(clip, window) for clip in (plain.motion, motion)]
    assert jerks[1] <= (1 + BalanceSettings().jerk_tolerance) * jerks[0]
    # Support feet exact: dynamic balance holds them by the limb IK as a hard constraint (no loose feet above).
    balanced, held = world_positions(motion, end_sites=True), world_positions(plain.motion, end_sites=True)
    contacts = made.result.contacts.array
    for side, leg in enumerate(body.legs):
        supporting = contacts[:, 2 * side : 2 * side + 2].any(axis=1)
        moved = np.linalg.norm(balanced[:, leg.end] - held[:, leg.end], axis=-1)
        assert supporting.any() and moved[supporting].max() <= BalanceSettings().foot_exact * height
