"""Saved motion libraries (segue library build, --library LIB): the arrays read back are those built, a saved
library matches as the library built from its clips does, and bad libraries are refused with a clear error."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from segue.cli import app
from segue.data import bundled_path
from segue.io.bvh import format_bvh, read_bvh
from segue.synthesis.inbetween import inbetween_result
from segue.synthesis.library_files import FEATURES, MANIFEST, load_library, save_library
from segue.synthesis.matching import GapMatcher, MotionLibrary

CLIPS = ("games105__idle.bvh", "games105__run_forward.bvh", "games105__walk60.bvh")
PER_FRAME = ("rotations", "translations", "pose", "behind", "ahead", "axes", "norms", "ground", "heading", "allowed",
             "feet")


def runner() -> CliRunner:
    try:
        return CliRunner(mix_stderr=False)
    except TypeError:  # click 8.2 keeps stderr apart always
        return CliRunner()


@pytest.fixture(scope="module")
def clips() -> list:
    return [read_bvh(bundled_path(name)) for name in CLIPS]


def test_a_saved_library_reads_back_its_arrays(clips, tmp_path: Path):
    built = MotionLibrary.build(clips)
    manifest = json.loads(save_library(built, tmp_path / "lib").read_text())
    back = load_library(tmp_path / "lib")
    for name in PER_FRAME + ("origins", "bounds"):
        assert np.array_equal(getattr(back, name), getattr(built, name)), name
        assert getattr(back, name).dtype == getattr(built, name).dtype, name
    assert back.names == built.names and len(back) == manifest["frames"] == len(built)
    assert back.conventions.fps == built.conventions.fps
    assert np.array_equal(back.conventions.facing.axis, built.conventions.facing.axis)
    assert back.conventions.scene.height == built.conventions.scene.height
    assert [c["frames"] for c in manifest["clips"]] == list(np.diff(built.bounds))
    assert all(len(c["sha256"]) == 64 for c in manifest["clips"])


def test_cli_builds_in_this_process_by_default(clips, tmp_path: Path):
    """segue library build without --workers or --scheduler: no cluster, the arrays of MotionLibrary.build."""
    lib = tmp_path / "lib"
    result = runner().invoke(app, ["library", "build", *(str(bundled_path(n)) for n in CLIPS), "-o", str(lib)])
    assert result.exit_code == 0, result.output
    back, built = load_library(lib), MotionLibrary.build(clips)
    for name in PER_FRAME + ("origins", "bounds"):
        assert np.array_equal(getattr(back, name), getattr(built, name)), name


def test_joined_libraries_hold_the_arrays_of_one_build(clips):
    whole = MotionLibrary.build(clips)
    first = MotionLibrary.build(clips[:1])
    joined = MotionLibrary.join([first, first.alike(clips[1:])])
    for name in PER_FRAME + ("origins", "bounds"):
        assert np.array_equal(getattr(joined, name), getattr(whole, name)), name


def test_features_computed_over_many_clips_at_once_are_each_clips_own(clips):
    """MotionLibrary.build computes the per-frame features of consecutive clips together (chunks of whole clips):
    every array equals that of the clips' libraries built one clip at a time and joined, exactly, across chunk
    boundaries, for clips of one, two and three frames and for a clip resampled to the library's rate."""
    from segue.model.motion import resample
    from segue.synthesis.matching import _CHUNK_FRAMES

    walk = clips[2]
    short = [walk[10:11], walk[20:22], walk[30:33], resample(clips[1], 50.0)]
    many = (clips + short) * (2 * _CHUNK_FRAMES // sum(c.num_frames for c in clips + short) + 1)
    first = MotionLibrary.build(clips[:1])
    together = first.alike(many)
    alone = MotionLibrary.join([first.alike([clip]) for clip in many])
    assert len(together) > 2 * _CHUNK_FRAMES
    for name in PER_FRAME + ("origins", "bounds"):
        assert np.array_equal(getattr(together, name), getattr(alone, name)), name
        assert getattr(together, name).dtype == getattr(alone, name).dtype, name


def test_a_library_built_on_a_local_cluster_is_the_one_process_build(clips):
    """Each clip's features computed on a worker of a real local cluster, the parts joined: the arrays of one
    build in this process, exactly (a clip given twice, the first clip's conventions for all)."""
    from dask.distributed import LocalCluster

    from segue.cli.batch import library_on_dask

    paths = [bundled_path(name) for name in CLIPS + CLIPS[1:2]]
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", scheduler_port=0,
                      dashboard_address="127.0.0.1:0") as cluster:
        joined = library_on_dask(paths, scheduler=cluster.scheduler_address)
    whole = MotionLibrary.build(clips + clips[1:2])
    assert joined.names == whole.names == tuple(str(p) for p in paths)
    for name in PER_FRAME + ("origins", "bounds"):
        assert np.array_equal(getattr(joined, name), getattr(whole, name)), name
        assert getattr(joined, name).dtype == getattr(whole, name).dtype, name
    assert np.array_equal(joined.conventions.points, whole.conventions.points)
    assert repr(joined.conventions.scene) == repr(whole.conventions.scene)
    assert np.array_equal(joined.conventions.facing.axis, whole.conventions.facing.axis)


def test_a_worker_that_cannot_see_the_scratch_folder_sends_its_part_back(clips, tmp_path: Path):
    """The workers of a local cluster write their parts into the client's scratch folder; a worker on another
    machine (the folder absent) returns the part itself: the same arrays either way."""
    from segue.cli.batch import _library_part, _read_part

    first = MotionLibrary.build(clips[:1])
    paths = [str(bundled_path(name)) for name in CLIPS[1:]]
    whole = MotionLibrary.join([first, first.alike(clips[1:])])
    tmp_path.joinpath("seen").mkdir()
    for folder in (tmp_path / "seen", tmp_path / "absent"):
        returned = _library_part(first, paths, str(folder), "part-0")
        assert isinstance(returned, tuple) == folder.is_dir()
        joined = MotionLibrary.join([first, _read_part(first, str(folder), "part-0", returned)])
        for name in PER_FRAME + ("origins", "bounds"):
            assert np.array_equal(getattr(joined, name), getattr(whole, name)), name
            assert getattr(joined, name).dtype == getattr(whole, name).dtype, name
        assert joined.names == whole.names


def test_cli_build_and_match_with_the_saved_library(clips, tmp_path: Path):
    """segue library build, then segue inbetween --library LIB: the bytes of in-betweening with the library
    built in memory from the same clips (the CLI's own steps)."""
    lib = tmp_path / "lib"
    result = runner().invoke(app, ["library", "build", *(str(bundled_path(n)) for n in CLIPS), "-o", str(lib),
                                   "--workers", "2"])
    assert result.exit_code == 0, result.output
    assert f"{len(MotionLibrary.build(clips))} frames of 3 clips at 60 fps" in result.stdout
    walk = bundled_path(CLIPS[0])  # a query of the library's skeleton (its first clip's joint order) and rate
    output = tmp_path / "out.bvh"
    result = runner().invoke(app, ["inbetween", str(walk), "--gap", "60", "100", "--method", "match", "--library",
                                   str(lib), "-o", str(output)])
    assert result.exit_code == 0, result.output
    motion = read_bvh(walk)
    matcher = GapMatcher.for_inbetween(motion, [(60, 100)], MotionLibrary.build(clips))
    expected = inbetween_result(motion, [(60, 100)], "match", None, library=matcher)
    assert output.read_bytes() == format_bvh(expected.motion).encode()
    result = runner().invoke(app, ["transition", str(walk), str(bundled_path(CLIPS[0])), "--method", "match",
                                   "--library", str(lib), "-o", str(tmp_path / "t.bvh"), "--no-balance"])
    assert result.exit_code == 0, result.output


def test_bad_libraries_are_refused_in_one_line(clips, tmp_path: Path):
    lib = tmp_path / "lib"
    save_library(MotionLibrary.build(clips[:1]), lib)
    cmu = bundled_path("cmu-cgspeed__walk.bvh")
    result = runner().invoke(app, ["inbetween", str(cmu), "--gap", "60", "100", "--method", "match", "--library",
                                   str(lib), "-o", str(tmp_path / "x.bvh")])
    assert result.exit_code == 2 and "another skeleton" in result.stderr and result.stderr.count("\n") == 1
    result = runner().invoke(app, ["inbetween", str(bundled_path(CLIPS[0])), "--gap", "60", "100", "--method",
                                   "match", "--library", str(lib), "--library", str(bundled_path(CLIPS[1])), "-o",
                                   str(tmp_path / "x.bvh")])
    assert result.exit_code == 2 and "given alone" in result.stderr
    folder = tmp_path / "clips"
    folder.mkdir()
    shutil.copy(bundled_path(CLIPS[0]), folder / "a.bvh")
    with pytest.raises(ValueError, match="holds other files"):
        save_library(MotionLibrary.build(clips[:1]), folder)
    manifest = json.loads((lib / MANIFEST).read_text())
    (lib / MANIFEST).write_text(json.dumps({**manifest, "format": 99}))
    with pytest.raises(ValueError, match="format 99"):
        load_library(lib)
    (lib / MANIFEST).write_text(json.dumps(manifest))
    (lib / FEATURES).write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="damaged"):
        load_library(lib)
    result = runner().invoke(app, ["library", "build", str(bundled_path(CLIPS[0])), str(cmu), "-o",
                                   str(tmp_path / "mixed")])
    assert result.exit_code == 2 and "different skeletons" in result.stderr
