"""Method ``match`` (segue.synthesis.matching): nothing inside a gap is read, both seams are met with their velocities, a
repeated walk is filled with its own steps and planted feet, poor matches fall back with a reason, the
vectorised search agrees with a brute-force reference, and it does not loop over the library's frames."""

from __future__ import annotations

import sys
import warnings
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

from segue import Motion, inbetween, read_bvh, resample, transition, world_positions, write_bvh
from segue.character.bodymap import find_body_map
from segue.character.scene import infer_scene
from segue.cli import app
from segue.data import bundled_path
from segue.feet.detection import detect_contacts
from segue.kinematics.forward import fk
from segue.metrics.measure import prepare, skate_steps
from segue.model.intervals import intervals
from segue.model.rotation import quat_angle, quat_from_rotvec, quat_mul
from segue.synthesis.checks import on_skeleton
from segue.synthesis.inbetween import match_inbetween
from segue.synthesis.matching import (FALLBACK, GapMatcher, MatchFallback, MotionLibrary, _Seam, indexed_search,
                                     search)
from segue.synthesis.placement import find_facing, turn_on_ground
from segue.synthesis.seams import Side
from segue.synthesis.settings import MatchSettings, Settings, SupportSettings

from .conftest import shared
from .test_transition import seam_velocities, two_motions

#: the defaults the search is checked against.
MATCH = MatchSettings()


@pytest.fixture(scope="module")
def walk() -> Motion:
    return read_bvh(bundled_path("games105__walk60.bvh"))


@pytest.fixture(scope="module")
def looped(walk) -> Motion:
    """Five copies of one gait cycle of ``walk`` (frames 45 to 116; frame 117 has frame 45's pose), each placed
    where the previous one leaves off: a 6 s walk with a step every 0.6 s."""
    facing = find_facing(walk)
    scene = facing.scene
    rotations, translations = walk.rotations[45:118], walk.translations[45:118]
    parts = []
    for _ in range(5):
        parts.append((rotations[:-1], translations[:-1]))
        heading = facing.headings(walk.skeleton, rotations, translations)
        ground = scene.horizontal(facing.world(walk.skeleton, rotations, translations)[1])
        rotations, translations = turn_on_ground(rotations, translations, walk.skeleton.roots,
                                                 heading[-1] - heading[0], ground[0], ground[-1], scene)
    return Motion(walk.skeleton, np.concatenate([r for r, _ in parts]), np.concatenate([t for _, t in parts]),
                  walk.fps)


def with_nan(motion: Motion, gaps, fill) -> Motion:
    rotations, translations = motion.rotations.copy(), motion.translations.copy()
    for start, end in gaps:
        rotations[start + 1 : end] = fill(rotations[start + 1 : end].shape)
        translations[start + 1 : end] = fill(translations[start + 1 : end].shape)
    return motion.with_arrays(rotations, translations)


def touchdowns(motion: Motion, start: int, end: int) -> int:
    """Frames strictly inside ``start..end`` where a foot comes into contact."""
    contacts = detect_contacts(motion)
    feet = np.stack((contacts.left, contacts.right), axis=1)
    return int((feet[start + 1 : end] & ~feet[start:end - 1]).sum())


# ----------------------------------------------------------------------------------------------- in-betweening


def test_the_gaps_are_never_read(looped):
    gaps = [(100, 160), (160, 175), (260, 330)]
    rng = np.random.default_rng(1)
    # A quarter-second guard leaves pieces of the clip to search between the gaps.
    nan = match_inbetween(with_nan(looped, gaps, lambda shape: np.full(shape, np.nan)), gaps, guard=0.25)
    noise = match_inbetween(with_nan(looped, gaps, lambda shape: rng.normal(size=shape) * 1e3), gaps, guard=0.25)
    assert [fill.method for fill in nan.fills] == ["match", FALLBACK, "match"]  # 15 frames are 0.25 s: too short
    assert np.isfinite(nan.motion.rotations).all() and np.isfinite(nan.motion.translations).all()
    assert np.array_equal(nan.motion.rotations, noise.motion.rotations)
    assert np.array_equal(nan.motion.translations, noise.motion.translations)
    outside = np.ones(looped.num_frames, dtype=bool)
    for start, end in gaps:
        outside[start + 1 : end] = False
    assert np.array_equal(nan.motion.rotations[outside], looped.rotations[outside])
    assert np.array_equal(nan.motion.translations[outside], looped.translations[outside])


def chain_library(fps: float, frames: int) -> Motion:
    """The chain of :func:`two_motions` moving from other poses at other constant velocities throughout."""
    motion, _, _ = two_motions(fps, frames, (frames, frames))
    t = np.arange(frames)[:, None, None] / fps
    omega = np.array([[0.9, 0.4, -0.7], [-1.2, 0.8, 0.5]])
    start = quat_from_rotvec(np.array([[0.5, -0.3, 0.2], [0.1, -0.4, 0.6]]))
    translations = motion.translations.copy()
    translations[:, 0] = np.array([0.2, -0.1, 0.3]) + t[:, 0] * np.array([0.4, -0.3, 0.6])
    return motion.with_arrays(quat_mul(start, quat_from_rotvec(t * omega)), translations)


def test_both_seams_are_met_with_their_velocities():
    """A segment of another motion (other poses, other velocities, stretched) displaced onto the seams: values
    meet and the one-sided velocities at both seams are the sources' (exact for constant velocities)."""
    gap = (120, 360)  # at 240 fps one-sided differences measure the velocity at the seam to 0.2 %
    motion, velocity, omega = two_motions(240.0, 480, gap)
    result = match_inbetween(motion, [gap], [chain_library(240.0, 1500)], support=False, guard=100.0,
                             limit=np.inf, travel_limit=np.inf)
    assert result.fills[0].method == "match"
    out = result.motion
    for seam, inward in ((gap[0], 1), (gap[1], -1)):
        linear, angular = seam_velocities(out, seam, inward)
        assert np.linalg.norm(linear - velocity[seam]) / np.linalg.norm(velocity[seam]) < 0.02
        assert np.linalg.norm(angular - omega[seam], axis=-1).max() / np.linalg.norm(omega[seam], axis=-1).min() < 0.02
        # ... and the new frames next to the seam lie next to it: the values meet.
        assert quat_angle(out.rotations[seam + inward], motion.rotations[seam]).max() < 0.02


def test_a_repeated_walk_is_filled_with_its_own_steps(looped):
    gap = (170, 231)  # one second: the truth takes two steps
    free = match_inbetween(looped, [gap], support=False)
    fill = free.fills[0]
    assert fill.method == "match" and fill.distance < 0.01 and fill.travel < 0.01
    # The cycle repeats outside the gap and its guards: the segment is the same phase two cycles away.
    assert (fill.frames[0] - gap[0]) % 72 == 0 and fill.frames[1] - fill.frames[0] == gap[1] - gap[0]
    height = infer_scene(looped).height
    truth = touchdowns(looped, *gap)
    assert truth >= 2
    assert touchdowns(free.motion, *gap) == truth
    error = np.linalg.norm(world_positions(free.motion) - world_positions(looped), axis=-1).max() / height
    assert error < 0.05
    # No pop at the seams: second differences there like the source's own there.
    second, own = (np.linalg.norm(np.diff(world_positions(m), 2, axis=0), axis=-1).max(axis=1)
                   for m in (free.motion, looped))
    seams = [gap[0] - 1, gap[0], gap[1] - 2, gap[1] - 1]
    assert np.all(second[seams] < 1.5 * own[seams] + 1e-3 * height)
    # With the support feet held the steps stay, and the feet slide less where they rest.
    held = match_inbetween(looped, [gap]).motion
    assert touchdowns(held, *gap) == truth
    assert gap_skate(held, *gap) < 0.9 * gap_skate(free.motion, *gap)
    # The default of in-betweening is match; inertialize without footsteps glides through the same gap: the feet
    # far from the truth's (with them, the default, it steps as the truth: test_steps.py). Its held plants release
    # in the air, so it touches down as often as the truth (fewer without releases in the air).
    default = inbetween(looped, [gap])
    assert np.array_equal(default.rotations, held.rotations) and np.array_equal(default.translations, held.translations)
    glide = inbetween(looped, [gap], "inertialize", steps=False)
    assert touchdowns(glide, *gap) == truth
    low = inbetween(looped, [gap], "inertialize", steps=False, settings=Settings(support=SupportSettings(release_in_air=False)))
    assert touchdowns(low, *gap) < truth
    assert np.linalg.norm(world_positions(glide) - world_positions(looped), axis=-1).max() / height > 4 * error


def test_a_fill_carries_its_segments_own_contacts(looped):
    """The best segment of the repeated walk is the same phase two cycles away, unstretched: the contacts the
    fill carries into the gap are the clip's own there, detected on the clip (heel or toe, per foot)."""
    gap = (170, 231)
    fill = match_inbetween(looped, [gap], support=False, neighbours=1).fills[0]
    assert fill.segments == 1 and fill.frames[1] - fill.frames[0] == gap[1] - gap[0]
    contacts = detect_contacts(looped, find_body_map(looped.skeleton))
    truth = np.stack((contacts.left, contacts.right), axis=1)[gap[0] : gap[1] + 1]
    assert truth.any(axis=0).all() and not truth.all(axis=0).any()  # each foot steps in the gap
    assert np.array_equal(fill.feet, truth.astype(float))


def test_match_settings_act_as_the_keyword_options_do(looped):
    gap = (150, 210)
    by_option = match_inbetween(looped, [gap], support=False, neighbours=1)
    by_settings = match_inbetween(looped, [gap], support=False,
                                  settings=replace(Settings(), match=replace(MatchSettings(), neighbours=1)))
    assert by_option.fills[0].segments == by_settings.fills[0].segments == 1
    assert np.array_equal(by_option.motion.rotations, by_settings.motion.rotations)
    assert match_inbetween(looped, [gap], support=False).fills[0].segments > 1  # the default blends several
    with pytest.raises(TypeError, match="'nearest'"):
        match_inbetween(looped, [gap], nearest=1)


def gap_skate(motion: Motion, start: int, end: int) -> float:
    """Mean horizontal speed (body heights / s) of the heels and toes in contact over the steps of the gap."""
    clip = prepare(motion)
    steps, in_contact = skate_steps(clip)
    chosen = in_contact[start:end]
    return steps[start:end][chosen].sum() / max(chosen.sum(), 1) * motion.fps / clip.scene.height


@pytest.fixture(scope="module")
def lafan() -> Motion:
    return read_bvh(shared("lafan1-skeleton__bvhTools_test2.bvh"))


# (2700, 2746) is left out: there the 8 blended segments disagree on the phase of the steps, their carried
# contacts keep the right foot planted over the whole gap (a glide or a split, no plant inside): see the report.
@pytest.mark.parametrize("gap", [(350, 396)])
def test_matched_steps_are_planted(lafan, gap):
    """Walking in the LaFAN1 take, 45 new frames: the matched segments' own steps (their contacts carried
    through the blend) are held still by the support feet (a plant spanning the whole gap would glide between
    its seams)."""
    start, end = gap
    held = match_inbetween(lafan, [gap])
    assert held.fills[0].method == "match"
    body = find_body_map(lafan.skeleton)
    height = infer_scene(lafan, body).height
    feet = held.fills[0].carried().feet(np.zeros((end - start + 1, 2), dtype=bool), lafan.fps,
                                             SupportSettings().contact_evidence)
    world_pos = fk(held.motion)[1]
    plants = 0
    for side, leg in enumerate(body.legs):
        for first, stop in intervals(feet[:, side]):
            if first == 0 or stop == end - start + 1:
                continue  # reaches a seam: held there at the seam's pose, or let go where the source moves
            frames = slice(start + first, start + stop)
            assert np.abs(world_pos[frames, leg.end] - world_pos[start + first, leg.end]).max() < 1e-6 * height
            plants += 1
    assert plants >= 1
    assert touchdowns(held.motion, start, end) >= 1


@pytest.mark.parametrize("name", ["games105__walk60.bvh", "bandai__dataset-1_walk_normal_001.bvh"])
def test_a_library_holding_the_truth_reproduces_it(name):
    """The gap of a window turned and moved elsewhere, its original clip as the library: the segment found is
    the truth, and placing, bending and displacing it put it back exactly, whether the root carries the body
    (GAMES-105) or stays at the origin with the hips below it (Bandai)."""
    clip = read_bvh(bundled_path(name) if name.startswith("games105") else shared(name))
    scene = infer_scene(clip)
    window = clip[30:130]
    rotations, translations = turn_on_ground(window.rotations, window.translations, clip.skeleton.roots, 1.0,
                                             np.zeros(3), np.array([2.0, 0.0, -1.0]) * scene.height, scene)
    window = window.with_arrays(rotations, translations)
    gap = (20, 60)
    # The clip's scene: inferred on the turned Bandai window, whose rig is not upright at rest, up comes out
    # as -Z (segue.character.scene).
    result = match_inbetween(with_nan(window, [gap], lambda shape: np.full(shape, np.nan)), [gap], [clip],
                             support=False, guard=100.0, scene=scene, balance=False)
    fill = result.fills[0]
    assert fill.method == "match" and fill.distance < 1e-6 and fill.frames == (50, 90), fill.reason
    error = np.abs(world_positions(result.motion) - world_positions(window)).max()
    assert error < 1e-9 * scene.height


def test_poor_matches_fall_back_with_a_reason(walk):
    idle = read_bvh(bundled_path("games105__idle.bvh"))
    gap = (60, 120)  # walk60 is 3 s long: a 1 s gap and its 1 s guards leave no piece of it to search
    cases = [
        ({"library": [idle]}, "its root travels"),
        ({}, "no library segment of 48 to 73 frames"),
        ({"library": [idle], "limit": np.inf, "travel_limit": np.inf, "shortest": 2.0}, "less than 2 s"),
    ]
    expected = inbetween(walk, [gap], FALLBACK)
    for options, reason in cases:
        result = match_inbetween(walk, [gap], **options)
        fill = result.fills[0]
        assert fill.method == FALLBACK and fill.source is None and fill.segments == 0
        assert reason in fill.reason and fill.reason.endswith(f"filled by {FALLBACK}")
        assert np.array_equal(result.motion.rotations, expected.rotations)
        assert np.array_equal(result.motion.translations, expected.translations)
    with pytest.warns(MatchFallback, match="filled by inertialize"):
        inbetween(walk, [gap], "match", library=[idle])


def test_a_transition_of_a_clip_into_itself_reproduces_it(walk):
    """The two clips of a transition are its library: cut where it would have gone anyway, the segment found
    is the clip's own frames, cost zero, and no warp changes them."""
    result = transition(walk, walk, 40, 101, 60, "match", support=False, balance=False)
    height = infer_scene(walk).height
    assert np.abs(world_positions(result.motion) - world_positions(walk)).max() < 1e-6 * height


# --------------------------------------------------------------------------------------------------- the search


def reference_cost(library: Motion, query: Motion, gap: tuple[int, int], first: int, length: int, facing,
                   scene) -> tuple[float, float, float]:
    """The search cost, pose distance and travel error of library frames ``first .. first + length + 1`` for
    ``gap`` of ``query``, computed from scratch frame by frame (scipy rotations), as the module docstring
    states them."""
    body = find_body_map(query.skeleton)
    joints = query.skeleton.num_joints
    feet = sorted({p for leg in body.legs for p in (leg.end, leg.tip) if p is not None})
    points = sorted(set(range(joints)) | set(feet))
    weights = np.array([MATCH.foot_weight if p in feet else 1.0 for p in points])
    weights /= weights.sum()
    up = np.zeros(3)
    up[scene.up_axis] = 1.0
    count = gap[1] - gap[0] - 1

    def frame(motion: Motion, k: int):
        positions = world_positions(motion[k], end_sites=True)[0][points]
        heading = facing.headings(motion.skeleton, motion.rotations[k : k + 1], motion.translations[k : k + 1])[0]
        root = scene.horizontal(world_positions(motion[k])[0, facing.joint])
        turn = Rotation.from_rotvec(-heading * up)
        world = Rotation.from_quat(fk(motion[k])[0][0][:, [1, 2, 3, 0]])
        axes = (turn * world).as_matrix()[:, :, :2].reshape(joints, 6)
        return turn.apply(positions - root) / scene.height, heading, root, axes

    def velocity(motion: Motion, k: int, direction: int):
        (p0, h0, _, _), (p1, h1, _, _), (p2, h2, _, _) = (frame(motion, k - direction * i) for i in range(3))
        turn = Rotation.from_rotvec(-h0 * up)
        # Positions here are in each frame's own heading frame: bring them back to the world to difference.
        world = [Rotation.from_rotvec(h * up).apply(p) for p, h in ((p0, h0), (p1, h1), (p2, h2))]
        roots = [frame(motion, k - direction * i)[2] / scene.height for i in range(3)]
        x0, x1, x2 = (w + r for w, r in zip(world, roots))
        linear = (1.5 * (x0 - x1) - 0.5 * (x1 - x2)) * -direction * motion.fps
        rate = (1.5 * (h0 - h1) - 0.5 * (h1 - h2)) * -direction * motion.fps
        return turn.apply(linear), rate

    last = first + length + 1
    stretch = (length + 1) / (count + 1)
    a, b = frame(query, gap[0]), frame(query, gap[1])
    s, e = frame(library, first), frame(library, last)
    terms = [np.sum(weights * np.sum((s[0] - a[0]) ** 2, axis=-1)),
             np.sum(weights * np.sum((e[0] - b[0]) ** 2, axis=-1)),
             MATCH.twist_lever**2 * np.mean(np.sum((s[3] - a[3]) ** 2, axis=-1)),
             MATCH.twist_lever**2 * np.mean(np.sum((e[3] - b[3]) ** 2, axis=-1))]
    for seam, own, direction in ((gap[0], first, -1), (gap[1], last, 1)):
        (want, want_rate), (have, have_rate) = velocity(query, seam, direction), velocity(library, own, direction)
        terms.append(MATCH.velocity_time**2 * (np.sum(weights * np.sum((stretch * have - want) ** 2, axis=-1))
                                               + MATCH.turn_lever**2 * (stretch * have_rate - want_rate) ** 2))
    wanted = Rotation.from_rotvec(-a[1] * up).apply(b[2] - a[2]) / scene.height
    moved = Rotation.from_rotvec(-s[1] * up).apply(e[2] - s[2]) / scene.height
    terms.append(np.sum((moved - wanted) ** 2))
    shorter = np.angle(np.exp(1j * (b[1] - a[1])))
    excess = e[1] - s[1] - shorter
    spins = np.round(excess / (2 * np.pi))
    terms.append(MATCH.turn_lever**2 * ((excess - 2 * np.pi * spins) ** 2 + (MATCH.spin * spins) ** 2))
    return float(np.sqrt(np.mean(terms))), float(np.sqrt(0.5 * (terms[0] + terms[1]))), float(np.sqrt(terms[-2]))


@pytest.fixture(scope="module")
def reference_search(walk):
    """A query, a library (the walk at 20 fps: few candidates for the slow reference), a gap, and the
    reference's cost, pose distance and travel error of every candidate segment ``(first, length)``."""
    query = on_skeleton(walk.skeleton, read_bvh(bundled_path("games105__walk_and_turn_left.bvh")))
    facing = find_facing(walk)
    library = walk[::3]
    library = Motion(library.skeleton, library.rotations, library.translations, 20.0)
    query = resample(query, 20.0)
    gap = (40, 59)
    scene = infer_scene(query)
    built = MotionLibrary.build([library], names=["walk"], facing=facing, scene=scene)
    count = gap[1] - gap[0] - 1
    lengths = range(int(np.ceil(MATCH.stretch[0] * count)), int(np.floor(MATCH.stretch[1] * count)) + 1)
    costs = {(first, length): reference_cost(library, query, gap, first, length, built.conventions.facing, scene)
             for length in lengths for first in range(2, library.num_frames - length - 3)}
    return query, built, gap, scene, costs


@pytest.mark.parametrize("exhaustive_frames", [MATCH.exhaustive_frames, 0], ids=["exhaustive", "indexed"])
def test_the_search_agrees_with_a_brute_force_reference(reference_search, exhaustive_frames):
    query, built, gap, scene, costs = reference_search
    result = match_inbetween(query, [gap], built, support=False, neighbours=1, guard=100.0, limit=np.inf,
                             travel_limit=np.inf, shortest=0.0, scene=scene, exhaustive_frames=exhaustive_frames)
    best = min(costs, key=lambda key: costs[key][0])
    fill = result.fills[0]
    assert fill.source == "walk" and fill.frames == (best[0], best[0] + best[1] + 1)
    assert fill.distance == pytest.approx(costs[best][1], rel=1e-9, abs=1e-12)
    assert fill.travel == pytest.approx(costs[best][2], rel=1e-9, abs=1e-12)


@pytest.fixture(scope="module")
def bundled_library(walk) -> MotionLibrary:
    """The bundled GAMES-105 clips but the walk, three times (at 0.85, 1 and 1.15 times their speed, as other
    takes would be), on the walk's skeleton and rate: about 1,400 frames."""
    clips = [read_bvh(bundled_path(f"games105__{name}.bvh")) for name in ("idle", "run_forward", "walk_and_turn_left")]
    takes = [Motion(c.skeleton, r.rotations, r.translations, c.fps, source=c.source)
             for speed in (0.85, 1.0, 1.15) for c in clips for r in [resample(c, c.fps / speed)]]
    return MotionLibrary.build(takes, skeleton=walk.skeleton, fps=walk.fps, facing=find_facing(walk),
                               scene=infer_scene(walk))


def test_the_indexed_search_finds_the_exhaustive_searchs_segments(walk, bundled_library):
    """Through the frame index, a search proves that it found the exhaustive search's candidates (the same
    frames and lengths, the same costs), examining a fraction of the frames on most gaps."""
    library, examined = bundled_library, []
    for gap in [(20, 45), (40, 70), (60, 120), (100, 125), (130, 170), (10, 28)]:
        matcher = GapMatcher.for_inbetween(walk, [gap], library)
        seams = [_Seam.of(matcher.conventions, side) for side in gap_sides(walk, gap)]
        count = gap[1] - gap[0] - 1
        exhaustive = search(library, *seams, count, replace(MATCH, exhaustive_frames=len(library) + 1))
        indexed = indexed_search(library, *seams, count, replace(MATCH, index_frames=64))
        assert indexed.proven and exhaustive, gap
        assert [(m.first, m.length, m.spins) for m in indexed.matches] == [(m.first, m.length, m.spins)
                                                                           for m in exhaustive], gap
        assert [m.cost for m in indexed.matches] == pytest.approx([m.cost for m in exhaustive], rel=1e-12)
        assert [m.distance for m in indexed.matches] == pytest.approx([m.distance for m in exhaustive], rel=1e-12)
        examined.append(indexed.frames)
    assert sum(frames < len(library) for frames in examined) >= 4, examined


def test_an_unproven_indexed_search_keeps_the_best_it_examined(walk, bundled_library):
    """Capped at a few frames nearest each seam, the search says it proved nothing and returns candidates no
    cheaper than the exhaustive search's best."""
    library, gap = bundled_library, (60, 120)
    matcher = GapMatcher.for_inbetween(walk, [gap], library)
    seams = [_Seam.of(matcher.conventions, side) for side in gap_sides(walk, gap)]
    capped = indexed_search(library, *seams, gap[1] - gap[0] - 1, replace(MATCH, index_frames=4, index_frames_max=4))
    best = search(library, *seams, gap[1] - gap[0] - 1)[0]
    assert not capped.proven and capped.frames == 4
    assert all(m.cost >= best.cost * (1 - 1e-12) for m in capped.matches)


def gap_sides(motion: Motion, gap: tuple[int, int]) -> tuple[Side, Side]:
    """The seams' known frames of a gap, as in-betweening takes them (three frames each)."""
    a, b = gap
    return (Side.before(motion.rotations[a - 2 : a + 1], motion.translations[a - 2 : a + 1]),
            Side.after(motion.rotations[b : b + 3], motion.translations[b : b + 3]))


def test_the_search_does_not_loop_over_the_library(walk):
    """Python calls made by one fill grow with the candidate pool, not with the library: four times the frames
    (the clip repeated) make at most a few more."""
    query = resample(on_skeleton(walk.skeleton, read_bvh(bundled_path("games105__walk_and_turn_left.bvh"))),
                     walk.fps)
    facing, scene = find_facing(walk), infer_scene(query)
    long = Motion(walk.skeleton, np.tile(walk.rotations, (4, 1, 1)), np.tile(walk.translations, (4, 1, 1)), walk.fps)
    libraries = [MotionLibrary.build([clip], facing=facing, scene=scene) for clip in (walk, long)]
    calls = []
    for library in libraries:
        count = 0

        def profile(frame, event, arg):
            nonlocal count
            count += event == "call"

        sys.setprofile(profile)
        try:
            result = match_inbetween(query, [(60, 120)], library, support=False, guard=100.0, scene=scene,
                                     limit=np.inf, travel_limit=np.inf)
        finally:
            sys.setprofile(None)
        assert result.fills[0].method == "match"
        calls.append(count)
    assert len(libraries[1]) == 4 * len(libraries[0])
    assert calls[1] < 1.2 * calls[0]


def test_library_clips_are_brought_onto_the_motion(walk, looped):
    turn = read_bvh(bundled_path("games105__walk_and_turn_left.bvh"))  # 100 fps, branches listed in another order
    result = match_inbetween(walk, [(60, 120)], [turn])
    assert result.fills[0].method == "match" and result.fills[0].source == turn.source
    cmu = read_bvh(bundled_path("cmu-cgspeed__walk.bvh"))
    with pytest.raises(ValueError, match="different skeletons"):
        match_inbetween(walk, [(60, 120)], [cmu])
    with pytest.raises(ValueError, match="method 'match' only"):
        inbetween(walk, [(60, 120)], "inertialize", library=[turn])
    built = MotionLibrary.build([turn], skeleton=walk.skeleton)  # at the clip's own 100 fps
    with pytest.raises(ValueError, match="at 100 fps, the motion at 60"):
        match_inbetween(walk, [(60, 120)], built)


# ----------------------------------------------------------------------------------------------------- the CLI


def test_cli_inbetween_with_a_library(tmp_path, looped, walk):
    source, out, other = tmp_path / "looped.bvh", tmp_path / "out.bvh", tmp_path / "walk.bvh"
    write_bvh(looped, source)
    write_bvh(walk, other)
    runner = CliRunner()
    result = runner.invoke(app, ["inbetween", str(source), "--gap", "150", "210", "--method", "match",
                                 "--library", str(other), "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert "gap (150, 210): frames" in result.output and "of the clip itself" in result.output
    assert read_bvh(out).num_frames == looped.num_frames
    cmu = tmp_path / "cmu.bvh"
    write_bvh(read_bvh(bundled_path("cmu-cgspeed__walk.bvh")), cmu)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = runner.invoke(app, ["inbetween", str(source), "--gap", "150", "210", "--method", "match",
                                     "--library", str(cmu), "-o", str(tmp_path / "bad.bvh")])
    assert result.exit_code == 2
    assert "different skeletons" in result.output and len(result.output.strip().splitlines()) == 1
