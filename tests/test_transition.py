"""Transitions and in-betweening: layout, seams, reading nothing inside gaps, alignment, cut search, errors."""

from __future__ import annotations

import contextlib
import warnings
from dataclasses import replace

import numpy as np
import pytest
from typer.testing import CliRunner

from segue import Motion, fk, inbetween, read_bvh, transition, world_positions
from segue.balance.settings import BalanceSettings
from segue.character.bodymap import find_body_map
from segue.character.character import Character
from segue.character.scene import infer_scene
from segue.cli import app
from segue.data import bundled_path
from segue.feet.ik import limb_chain, limb_flexion
from segue.feet.planting import FootTargets
from segue.feet.settings import ContactSettings, PlantSettings
from segue.kinematics.forward import WorldPose
from segue.metrics.measure import measure, prepare, skate_steps
from segue.model.motion import resample
from segue.model.rotation import quat_angle, quat_conj, quat_from_rotvec, quat_mul, quat_rotate, quat_to_rotvec
from segue.model.skeleton import Skeleton
from segue.synthesis.checks import METHODS, on_skeleton
from segue.synthesis.inbetween import inbetween_result
from segue.synthesis.matching import MatchFallback
from segue.synthesis.placement import find_facing, yaw
from segue.synthesis.settings import BlendSettings, CutSettings, Settings, SupportSettings
from segue.synthesis.support import _clear_near_seams, _step_over_slides, gap_contacts, step_path, support_contacts
from segue.synthesis.window import GapWindow

from .conftest import shared
from .test_balance_integration import stand_to_sit  # noqa: F401 - a fixture

C1_METHODS = ("hermite", "crossfade", "inertialize", "match")
#: the support feet's defaults the steps are checked against.
SUPPORT = SupportSettings()


@pytest.fixture(scope="module")
def walk() -> Motion:
    return read_bvh(bundled_path("games105__walk60.bvh"))


def with_garbage(motion: Motion, gaps, fill) -> Motion:
    rotations = motion.rotations.copy()
    translations = motion.translations.copy()
    for start, end in gaps:
        rotations[start + 1 : end] = fill(rotations[start + 1 : end].shape)
        translations[start + 1 : end] = fill(translations[start + 1 : end].shape)
    return motion.with_arrays(rotations, translations)


def max_step_angle(rotations: np.ndarray) -> np.ndarray:
    """Largest rotation between consecutive frames, per joint ``(J,)`` (radians)."""
    return quat_angle(rotations[1:], rotations[:-1]).max(axis=0)


def falling_back(method: str):
    """Method ``match`` on these gaps (synthetic motion, or gaps the rest of a short clip cannot fill) falls
    back to inertialize and says so; the other methods warn nothing."""
    return pytest.warns(MatchFallback) if method == "match" else contextlib.nullcontext()


# ----------------------------------------------------------------------------------------- in-betweening


@pytest.mark.parametrize("method", METHODS)
def test_inbetween_keeps_frames_outside_gaps_and_reads_nothing_inside(walk, method):
    gaps = [(10, 40), (40, 55), (100, 150)]
    rng = np.random.default_rng(0)
    with falling_back(method):
        nan = inbetween(with_garbage(walk, gaps, lambda shape: np.full(shape, np.nan)), gaps, method)
    with falling_back(method):
        noise = inbetween(with_garbage(walk, gaps, lambda shape: rng.normal(size=shape) * 1e3), gaps, method)
    assert np.isfinite(nan.rotations).all() and np.isfinite(nan.translations).all()
    assert np.array_equal(nan.rotations, noise.rotations)
    assert np.array_equal(nan.translations, noise.translations)
    outside = np.ones(walk.num_frames, dtype=bool)
    for start, end in gaps:
        outside[start + 1 : end] = False
    assert np.array_equal(nan.rotations[outside], walk.rotations[outside])
    assert np.array_equal(nan.translations[outside], walk.translations[outside])


def test_interp_is_lerp_and_slerp(walk):
    out = inbetween(walk, [(20, 30)], "interp", support=False, balance=False)
    s = 4 / 10
    expected = walk.translations[20] + s * (walk.translations[30] - walk.translations[20])
    assert np.allclose(out.translations[24], expected, atol=1e-12)
    # Slerp: the rotation from frame 20 is s times the rotation from 20 to 30 (shortest arc).
    total = quat_angle(walk.rotations[20], walk.rotations[30])
    assert np.allclose(quat_angle(walk.rotations[20], out.rotations[24]), s * total, atol=1e-9)


def two_motions(fps: float, frames: int, gap: tuple[int, int]):
    """A two-joint chain moving at one constant velocity (root) and angular velocities (body frame) up to the
    gap, and at others from another pose after it: the exact seam velocities are known, and no straight
    interpolation can match them."""
    skeleton = Skeleton(("root", "child"), np.array([-1, 0]), np.array([[0, 0, 0], [0, 1, 0]]),
                        (("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"),
                         ("Zrotation", "Xrotation", "Yrotation")))
    t = np.arange(frames) / fps
    after = t >= gap[1] / fps
    local_t = np.where(after, t - gap[1] / fps, t)
    velocity = np.where(after[:, None], [-0.3, 0.2, 0.9], [0.7, 0.1, -0.4])
    omega = np.where(after[:, None, None], [[-0.8, 0.6, 1.2], [0.4, -1.5, 0.3]], [[0.3, -1.1, 0.5], [1.7, 0.2, -0.6]])
    start = np.where(after[:, None, None], quat_from_rotvec(np.array([[1.0, -0.2, 0.3], [0.2, 0.6, -0.4]])),
                     quat_from_rotvec(np.array([[0.2, 0.4, -0.1], [-0.5, 0.3, 0.8]])))
    rotations = quat_mul(start, quat_from_rotvec(local_t[:, None, None] * omega))
    translations = np.zeros((frames, 2, 3))
    translations[:, 0] = np.where(after[:, None], [0.5, 0.0, 0.2], 0.0) + local_t[:, None] * velocity
    translations[:, 1] = (0, 1, 0)
    return Motion(skeleton, rotations, translations, fps), velocity, omega


def seam_velocities(motion: Motion, seam: int, inward: int):
    """Second-order one-sided velocities at ``seam`` from it and the two frames next to it ``inward`` (+1 into
    a gap after it, -1 before it): the root's translation velocity ``(3,)`` and every joint's body angular
    velocity ``(J, 3)``."""
    frames = (seam, seam + inward, seam + 2 * inward)
    x0, x1, x2 = (motion.translations[f, 0] for f in frames)
    linear = (-3 * x0 + 4 * x1 - x2) * motion.fps / 2 * inward
    q0, q1, q2 = (motion.rotations[f] for f in frames)
    d1, d2 = quat_to_rotvec(quat_mul(quat_conj(q0), q1)), quat_to_rotvec(quat_mul(quat_conj(q1), q2))
    return linear, (1.5 * d1 - 0.5 * d2) * motion.fps * inward


@pytest.mark.parametrize("method", METHODS)
def test_c1_methods_match_seam_velocities(method):
    # At 240 fps the one-sided difference measures the velocity at the seam to 0.2 % (its error is
    # dt^2 x'(3) / 3, and inertialize's quintic has a large third derivative near the seam).
    gap = (120, 360)
    motion, velocity, omega = two_motions(240.0, 480, gap)
    with falling_back(method):
        out = inbetween(motion, [gap], method)
    for seam, inward in ((gap[0], 1), (gap[1], -1)):
        linear, angular = seam_velocities(out, seam, inward)
        linear_error = np.linalg.norm(linear - velocity[seam]) / np.linalg.norm(velocity[seam])
        angular_error = (np.linalg.norm(angular - omega[seam], axis=-1).max()
                         / np.linalg.norm(omega[seam], axis=-1).min())
        if method in C1_METHODS:
            assert linear_error < 0.02 and angular_error < 0.02
        else:
            assert linear_error > 0.2 and angular_error > 0.2  # interp does not match: the check can fail


@pytest.mark.parametrize("method", METHODS)
def test_seam_accelerations_stay_like_the_sources(walk, method):
    """A velocity jump at a seam shows as a large second difference of world positions there."""
    start, end = 40, 80
    with falling_back(method):
        out = inbetween(walk, [(start, end)], method)
    height = infer_scene(walk).height
    positions = world_positions(out, end_sites=True)
    second = np.linalg.norm(np.diff(positions, 2, axis=0), axis=-1).max(axis=1) / height  # at frames 1..F-2
    source = np.linalg.norm(np.diff(world_positions(walk, end_sites=True), 2, axis=0), axis=-1).max(axis=1) / height
    seam_jump = max(second[start - 1], second[end - 1])
    typical = np.percentile(source, 95)
    if method in C1_METHODS:
        assert seam_jump < 1.5 * typical
    else:
        assert seam_jump > 1.5 * typical  # interp pops: the check above can fail


def test_the_default_is_match_falling_back_quietly(walk):
    """No segment of the walk outside the gap matches (40, 80): the default fills it with inertialize without
    a warning; asked for by name, match says so."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        quiet = inbetween(walk, [(40, 80)])
    with pytest.warns(MatchFallback, match=r"gap \(40, 80\).*filled by inertialize"):
        told = inbetween(walk, [(40, 80)], "match")
    plain = inbetween(walk, [(40, 80)], "inertialize")
    for out in (quiet, told):
        assert np.array_equal(out.rotations, plain.rotations) and np.array_equal(out.translations, plain.translations)


def test_touching_gaps_and_errors(walk):
    out = inbetween(walk, [(10, 20), (20, 30)])
    assert np.array_equal(out.rotations[20], walk.rotations[20])
    for gaps, message in (
        ([(10, 5)], "A must come before B"),
        ([(10, 10)], "A must come before B"),
        ([(10, 11)], "zero length"),
        ([(-1, 20)], "outside the clip"),
        ([(10, walk.num_frames)], "outside the clip"),
        ([(10, 30), (20, 40)], "overlap"),
        ([], "no gaps"),
    ):
        with pytest.raises(ValueError, match=message):
            inbetween(walk, gaps)
    with pytest.raises(ValueError, match="method"):
        inbetween(walk, [(10, 20)], "spline")


# -------------------------------------------------------------------------------------------- transitions


@pytest.mark.parametrize("method", METHODS)
def test_transition_of_a_clip_into_itself_reproduces_it(walk, method):
    """B = A cut where it would have been anyway: B must land exactly on A's own later frames (alignment),
    and crossfade of the real tracks reproduces the skipped frames too."""
    with falling_back(method):
        result = transition(walk, walk, 50, 61, 10, method, support=False, balance=False)
    assert result.seams == (50, 61) and result.generated == range(51, 61)
    assert abs(result.turn) < 1e-9 and np.abs(result.shift).max() < 1e-9
    assert np.allclose(result.motion.rotations[61:], walk.rotations[61:], atol=1e-12)
    assert np.allclose(result.motion.translations[61:], walk.translations[61:], atol=1e-9)
    if method == "crossfade":
        assert np.allclose(world_positions(result.motion), world_positions(walk), atol=1e-9)


def test_transition_layout_and_rigid_placement(walk):
    b = read_bvh(bundled_path("games105__walk_and_turn_left.bvh"))  # 100 fps: resampled to 60
    result = transition(walk, b, 120, 200, 12)
    motion = result.motion
    assert motion.fps == walk.fps
    assert np.array_equal(motion.rotations[:121], walk.rotations[:121])
    assert np.array_equal(motion.translations[:121], walk.translations[:121])
    seam = result.seams[1]
    assert seam == 133
    # The seam is B's frame 200 exactly: same local pose below the root.
    order = [b.skeleton.index(n) for n in walk.skeleton.names]
    assert np.allclose(motion.rotations[seam, 1:], b.rotations[200, order][1:], atol=1e-12)
    # B's remaining time is kept: (F_b - 1 - 200) / 100 s at 60 fps.
    assert motion.num_frames - 1 - seam == int(np.floor((b.num_frames - 1 - 200) * 0.6 + 1e-9))
    # B moved rigidly: its world positions at the seam are a turn about the up axis plus a shift.
    scene = infer_scene(walk)
    original = world_positions(b)[200][order]
    placed = world_positions(motion)[seam]
    turned = quat_rotate(yaw(result.turn, scene), original)
    offset = placed - turned
    assert np.allclose(offset, offset[0], atol=1e-9)
    # ... the shift on the ground and up by the difference of the floors (B stands on A's floor).
    lift = scene.floor - infer_scene(resample(b, walk.fps)).floor
    assert abs(lift) > 1e-3 * scene.height  # the clips' floors differ: the check can fail
    assert offset[0] @ scene.up == pytest.approx(lift, abs=1e-9)
    assert np.allclose(result.shift @ scene.up, lift, atol=1e-9)


def test_transition_resampling_keeps_the_seam_frame_and_speed(walk):
    fast = read_bvh(bundled_path("games105__walk_and_turn_left.bvh"))
    result = transition(fast, walk, 150, 90, 15)  # A at 100 fps, B at 60 fps resampled to 100
    assert result.motion.fps == fast.fps
    seam = result.seams[1]
    order = [walk.skeleton.index(n) for n in fast.skeleton.names]
    assert np.allclose(result.motion.rotations[seam, 1:], walk.rotations[90, order][1:], atol=1e-12)
    # 5 frames at 100 fps are 3 frames at 60 fps (59.9988 fps: 3.00006 frames).
    assert np.allclose(result.motion.rotations[seam + 5, 1:], walk.rotations[93, order][1:], atol=1e-3)


def family_pairs():
    return [
        ("games105__idle.bvh", "games105__walk60.bvh"),
        ("bandai__dataset-1_walk_normal_001.bvh", "bandai__dataset-2_run_normal_001.bvh"),
        ("cmu-cgspeed__walk.bvh", "cmu-cgspeed__01_01.bvh"),
        ("mixamo-beta__idle.bvh", "mixamo-beta__left_turn_90.bvh"),
        ("lafan1-skeleton__bvhTools_test2.bvh", "lafan1-skeleton__bvhTools_test2.bvh"),
    ]


@pytest.mark.parametrize("first,second", family_pairs(), ids=lambda name: name.split("__")[0])
def test_real_transitions_run_end_to_end_without_pops(first, second):
    a, b = (read_bvh(shared(name)) for name in (first, second))
    if first == second:  # one long take: a transition between two of its parts
        a, b = a[:600], b[1500:2200]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # CMU: two finger joints named differently, matched by place
        result = transition(a, b)
    cut = result.cut
    assert cut.reason.startswith("searched") and cut.cost is not None
    assert 1 <= cut.length and result.seams == (cut.from_frame, cut.from_frame + cut.length + 1)
    motion = result.motion
    scene = infer_scene(a)
    positions = world_positions(motion)
    second_difference = np.linalg.norm(np.diff(positions, 2, axis=0), axis=-1).max(axis=1) / scene.height
    low, high = result.seams
    near = second_difference[max(0, low - 2) : high + 1]
    elsewhere = np.concatenate((second_difference[: max(0, low - 3)], second_difference[high + 2 :]))
    assert near.max() < 2.0 * np.percentile(elsewhere, 99)
    # Joint angles continue: no step in the new frames or at the seams beyond the sources' own steps.
    steps = max_step_angle(motion.rotations[max(0, low - 1) : high + 2])
    source = np.maximum(max_step_angle(motion.rotations[: max(2, low)]), max_step_angle(motion.rotations[high:]))
    assert np.all(steps <= 1.5 * source + np.radians(2.0))


def test_cut_search_finds_the_shared_frames(walk):
    """B is a later part of A: the search must find a pair of identical poses (distance 0)."""
    a, b = walk[:120], walk[60:]
    result = transition(a, b, length=8)
    cut = result.cut
    k = cut.to_frame - cut.length - 1
    assert cut.from_frame - k == 60
    assert cut.cost < 1e-6
    # The length is chosen from the root speeds when not given: equal speeds give the shortest.
    auto = transition(a, b).cut
    assert auto.length == round(0.25 * walk.fps)


def test_bad_transition_requests(walk):
    other = read_bvh(bundled_path("cmu-cgspeed__walk.bvh"))
    with pytest.raises(ValueError, match="different skeletons"):
        transition(walk, other, 10, 10, 5)
    with pytest.raises(ValueError, match="length"):
        transition(walk, walk, 10, 20, 0)
    last = walk.num_frames - 1
    with pytest.raises(ValueError, match=f"from_frame: expected a whole number 0 to {last}, got 500"):
        transition(walk, walk, 500, 20, 5)
    with pytest.raises(ValueError, match=f"to_frame: expected a whole number 0 to {last}, got -1"):
        transition(walk, walk, 10, -1, 5)
    with pytest.raises(ValueError, match="method"):
        transition(walk, walk, 10, 20, 5, "spline")
    facing = find_facing(walk)
    assert np.isclose(np.linalg.norm(facing.axis), 1.0)


# ----------------------------------------------------------------------------------------------- the CLI


def run(*args: str):
    return CliRunner().invoke(app, list(args))


def test_cli_transition_and_inbetween(tmp_path):
    idle, walk_path = str(bundled_path("games105__idle.bvh")), str(bundled_path("games105__walk60.bvh"))
    out = tmp_path / "t.bvh"
    result = run("transition", idle, walk_path, "-o", str(out))
    assert result.exit_code == 0, result.stderr
    assert "why: searched" in result.stdout
    motion = read_bvh(out)
    assert motion.num_frames > 100
    result = run("transition", idle, walk_path, "--from", "100", "--to", "30", "--length", "20", "--method", "hermite",
                 "-o", str(out))
    assert result.exit_code == 0, result.stderr
    out2 = tmp_path / "i.bvh"
    result = run("inbetween", walk_path, "--gap", "10", "40", "--gap", "60", "90", "-o", str(out2))
    assert result.exit_code == 0, result.stderr
    original, filled = read_bvh(walk_path), read_bvh(out2)
    assert np.allclose(world_positions(filled)[:11], world_positions(original)[:11], atol=1e-5)


@pytest.mark.parametrize(
    "args,message",
    [
        (("transition", "games105__walk60.bvh", "cmu-cgspeed__walk.bvh", "--from", "5", "--to", "5", "--length", "5"),
         "different skeletons"),
        (("transition", "games105__walk60.bvh", "games105__idle.bvh", "--from", "5", "--to", "5", "--length", "0"),
         "length"),
        (("transition", "games105__walk60.bvh", "games105__idle.bvh", "--from", "999", "--to", "5"), "from_frame: expected a whole number 0 to"),
        (("inbetween", "games105__walk60.bvh", "--gap", "10", "5"), "A must come before B"),
        (("inbetween", "games105__walk60.bvh", "--gap", "10", "999"), "outside the clip"),
        (("inbetween", "games105__walk60.bvh", "--gap", "10", "30", "--gap", "20", "40"), "overlap"),
        (("inbetween", "games105__walk60.bvh", "--gap", "10", "11"), "zero length"),
        (("inbetween", "games105__walk60.bvh", "--gap", "10"), "two frame numbers"),
        (("inbetween", "games105__walk60.bvh", "--gap", "10", "20", "--method", "spline"), "method"),
    ],
)
def test_cli_bad_requests_exit_2_with_one_line(tmp_path, args, message):
    command, *rest = args
    rest = [str(bundled_path(x)) if x.endswith(".bvh") else x for x in rest]
    result = run(command, *rest, "-o", str(tmp_path / "out.bvh"))
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("segue: error:") and message in lines[0]
    assert not (tmp_path / "out.bvh").exists()


# ------------------------------------------------------------------------------------------- support feet


def ankle_poses(motion, leg):
    world_rot, world_pos = fk(motion)
    return world_pos[:, leg.end], world_rot[:, leg.end]


def test_given_support_feet_stay_still():
    idle, walk = read_bvh(bundled_path("games105__idle.bvh")), read_bvh(bundled_path("games105__walk60.bvh"))
    body = find_body_map(idle.skeleton)
    height = infer_scene(idle, body).height
    free = transition(idle, walk, 100, 60, 20, support=False, balance=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # every goal is within reach: no warning
        held = transition(idle, walk, 100, 60, 20, support="left:0-10,right:12-18", balance=False)
    start = held.seams[0]
    for leg, (lo, hi) in ((body.left_leg, (0, 10)), (body.right_leg, (12, 18))):
        position, rotation = ankle_poses(held.motion, leg)
        frames = slice(start + lo, start + hi + 1)
        assert np.abs(position[frames] - position[frames][0]).max() < 1e-6 * height
        assert quat_angle(rotation[frames], rotation[frames][0]).max() < 1e-6
        # ... and the same feet move in the unconstrained transition (the test can fail).
        loose = ankle_poses(free.motion, leg)[0][frames]
        assert np.abs(loose - loose[0]).max() > 1e-3 * height
    # The result carries its blend: the transition without support feet, exactly.
    assert np.array_equal(held.blend.rotations, free.motion.rotations)
    assert np.array_equal(held.blend.translations, free.motion.translations)
    assert free.blend is free.motion and held.blend is not held.motion
    # The interval from frame 0 holds the foot where A left it; the seams are A's and B's frames as they were.
    assert np.allclose(ankle_poses(held.motion, body.left_leg)[0][start], ankle_poses(idle, body.left_leg)[0][100])
    assert np.array_equal(held.motion.rotations[: start + 1], free.motion.rotations[: start + 1])
    assert np.array_equal(held.motion.rotations[held.seams[1] :], free.motion.rotations[free.seams[1] :])


def test_given_support_in_inbetweening_and_its_errors(walk):
    body = find_body_map(walk.skeleton)
    height = infer_scene(walk, body).height
    out = inbetween(walk, [(40, 80)], support={"right": [(55, 62)]})
    position = ankle_poses(out, body.right_leg)[0][55:63]
    assert np.abs(position - position[0]).max() < 1e-6 * height
    with pytest.raises(ValueError, match="lies in no gap"):
        inbetween(walk, [(40, 80)], support="left:30-45")
    with pytest.raises(ValueError, match="out of range"):
        transition(walk, walk, 50, 80, 10, support="left:0-20")
    with pytest.raises(ValueError, match="expected left:A-B"):
        transition(walk, walk, 50, 80, 10, support="middle:0-3")
    with pytest.raises(ValueError, match="ends before it starts"):
        transition(walk, walk, 50, 80, 10, support="left:5-2")
    with pytest.raises(ValueError, match="cannot stay still over the whole transition"):
        transition(walk, walk, 50, 80, 10, support="left:0-11")


def gap_skate(motion, body, scene, low, high) -> float:
    """Mean horizontal speed of contacting heels and toes over the steps from ``low`` to ``high``."""
    steps, in_contact = skate_steps(prepare(motion, body=body, scene=scene))
    chosen = in_contact[low:high]
    return steps[low:high][chosen].sum() / max(chosen.sum(), 1) * motion.fps / scene.height


@pytest.mark.parametrize("first,second", [("games105__idle.bvh", "games105__walk60.bvh"),
                                          ("cmu-cgspeed__walk.bvh", "cmu-cgspeed__01_01.bvh")])
def test_detected_support_reduces_skate_and_keeps_seams(first, second):
    a, b = read_bvh(bundled_path(first)), read_bvh(bundled_path(second))
    body = find_body_map(a.skeleton)
    scene = infer_scene(a, body)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # CMU finger names
        free = transition(a, b, support=False)
        held = transition(a, b)
    low, high = held.seams
    assert gap_skate(held.motion, body, scene, low, high) < 0.5 * gap_skate(free.motion, body, scene, low, high)
    assert np.array_equal(held.motion.rotations[: low + 1], free.motion.rotations[: low + 1])
    assert np.array_equal(held.motion.rotations[high:], free.motion.rotations[high:])
    # The planted feet join the seams without a jump: seam accelerations like the unconstrained ones'.
    jumps = [np.linalg.norm(np.diff(world_positions(r.motion), 2, axis=0), axis=-1).max(axis=1)
             [[low - 1, low, high - 1]] for r in (free, held)]
    typical = np.percentile(np.linalg.norm(np.diff(world_positions(free.motion), 2, axis=0), axis=-1).max(axis=1), 99)
    assert np.all(jumps[1] <= np.maximum(1.5 * jumps[0], typical))


def test_cli_support(tmp_path):
    idle, walk_path = str(bundled_path("games105__idle.bvh")), str(bundled_path("games105__walk60.bvh"))
    out = tmp_path / "t.bvh"
    result = run("transition", idle, walk_path, "--from", "100", "--to", "60", "--length", "20",
                 "--support", "left:0-10,right:12-18", "-o", str(out))
    assert result.exit_code == 0, result.stderr
    motion = read_bvh(out)
    body = find_body_map(motion.skeleton)
    position = ankle_poses(motion, body.right_leg)[0][112:119]
    assert np.abs(position - position[0]).max() < 1e-5 * infer_scene(motion, body).height  # 6 decimals in the file
    result = run("transition", idle, walk_path, "--from", "100", "--to", "60", "--length", "20",
                 "--support", "left:0-40", "-o", str(out))
    assert result.exit_code == 2 and "out of range" in result.stderr
    result = run("inbetween", walk_path, "--gap", "10", "40", "--support", "none", "-o", str(out))
    assert result.exit_code == 0, result.stderr


def key_moved_forward(walk: Motion, key: int) -> Motion:
    """``walk`` with frame ``key`` and all after it moved 0.03 body heights forward."""
    scene = infer_scene(walk)
    translations = walk.translations.copy()
    translations[key:, walk.skeleton.roots[0], scene.ground_axes[0]] += 0.03 * scene.height
    return walk.with_arrays(translations=translations)


def test_a_foot_planted_apart_at_the_seams_of_a_short_gap_steps(walk):
    # Left stance of walk60 over frames 40..77; the key pose B at frame 69 (and all after it) moved 0.03 body
    # heights (5 cm at 1.7 m) forward: the left foot is in contact at both seams of a gap too short for a
    # plant, a step and a plant (8 new frames at 60 fps), at places apart, 0.2 body heights/s for a glide. It
    # holds A's pose, steps over 0.1 s lifting by step_lift of the distance, and holds B's pose.
    body = find_body_map(walk.skeleton)
    scene = infer_scene(walk, body)
    start, end = 60, 69
    keyed = key_moved_forward(walk, end)
    filled = inbetween(keyed, [(start, end)], "inertialize")
    assert np.array_equal(filled.rotations[end:], keyed.rotations[end:])
    ankle = world_positions(filled)[start : end + 1, body.legs[0].end]
    a, b = ankle[0], ankle[-1]
    distance = np.linalg.norm(scene.horizontal(b - a))
    assert distance / scene.height == pytest.approx(0.03, abs=0.005)
    along = scene.horizontal(ankle - a) @ scene.horizontal(b - a) / distance**2  # progress, 0 at A and 1 at B
    lift = scene.height_of(ankle) - ((1 - along) * scene.height_of(a) + along * scene.height_of(b))
    assert np.abs(ankle[:3] - a).max() < 1e-6 * scene.height  # still at A's pose ...
    assert np.abs(ankle[-2:] - b).max() < 1e-6 * scene.height  # ... and at B's after the step
    moves = np.diff(along)
    assert np.all(moves >= -1e-9) and moves.max() > 2.5 / (end - start)  # one step forward, faster than a glide
    assert lift.max() == pytest.approx(SUPPORT.step_lift * distance, rel=1e-3) and lift.min() > -1e-6 * scene.height
    # No pop: the step starts and ends at rest (smootherstep), its first and last moves the smallest.
    moving = moves[moves > 1e-9]
    assert len(moving) == round(SUPPORT.step_s * walk.fps)
    assert moving[0] < 0.2 * moving.max() and moving[-1] < 0.2 * moving.max()


def test_step_path_lifts_off_moves_and_lands_smoothly():
    count, first, steps = 1001, 100, 800
    progress, lift = step_path(count, first, steps, SUPPORT)
    phase = (np.arange(count) - first) / steps
    hold, rise = SUPPORT.step_hold, SUPPORT.step_rise
    assert np.all(progress[phase <= hold] == 0.0) and np.all(progress[phase >= 1 - hold] == 1.0)
    assert np.all(np.diff(progress) >= 0.0)
    assert lift[first] == 0.0 and lift[first + steps] == 0.0 and lift[: first + 1].max() == 0.0
    assert np.allclose(lift[(phase >= rise) & (phase <= 1 - rise)], 1.0)
    # The foot rises before it moves and has come down only once it stopped.
    assert lift[np.argmax(progress > 0)] > 0.3 and lift[np.argmax(progress >= 1.0) - 1] > 0.3
    # C2: velocity and acceleration (per unit phase) have no jumps: the first and second differences change
    # by no more than a smooth curve sampled this finely allows.
    for curve in (progress, lift):
        velocity = np.diff(curve) * steps
        assert np.abs(velocity[[first - 1, first, first + steps - 1, first + steps]]).max() < 1e-3
    # C2: the largest change of acceleration from one sample to the next halves when the sampling doubles
    # (a jump in acceleration would stay the same size).
    changes = []
    for scale in (1, 2):
        progress, lift = step_path(scale * count, scale * first, scale * steps, SUPPORT)
        changes.append([np.abs(np.diff(np.diff(curve, 2) * (scale * steps) ** 2)).max() for curve in (progress, lift)])
    assert np.allclose(np.divide(changes[0], changes[1]), 2.0, rtol=0.05)


def test_clear_near_seams_leaves_a_blend_between_a_plant_and_a_seam_it_does_not_reach():
    planted = np.array([1, 1, 1, 0, 0, 1, 1, 1, 1, 1, 1, 0, 0, 1], dtype=bool)  # seams at 0 and 13
    cleared = _clear_near_seams(planted, blend_frames=4)
    # The plant reaching seam A stays; the one ending 2 frames before seam B ends 4 frames before it.
    assert cleared.tolist() == [1, 1, 1, 0, 0, 1, 1, 1, 1, 0, 0, 0, 0, 1]
    starting = np.array([1, 0, 1, 1, 1, 1, 1, 1, 1, 1], dtype=bool)
    assert _clear_near_seams(starting, blend_frames=3).tolist() == [1, 0, 0, 0, 1, 1, 1, 1, 1, 1]
    assert np.array_equal(_clear_near_seams(np.ones(10, dtype=bool), 4), np.ones(10, dtype=bool))


@pytest.mark.parametrize("steps", [False, True])
def test_a_blend_dragging_the_feet_over_the_floor_steps_instead(steps):
    # walk60 -> idle over 1 s: the blend drags each foot over the floor into the idle stance (floor slide 0.33
    # and 0.37 body heights, 57 and 63 cm at 1.7 m), too fast for a contact (the foot skate does not see it);
    # the support feet of the sources make those swings steps, and so do the planned footsteps (the default).
    walk, idle = (read_bvh(bundled_path(name)) for name in ("games105__walk60.bvh", "games105__idle.bvh"))
    free = transition(walk, idle, length=60, support=False, balance=False)
    held = transition(walk, idle, length=60, steps=steps, balance=False)
    low, high = held.seams

    def new_frames(result):
        return prepare(result.motion[low - 1 : high + 2])

    before, after = (measure(new_frames(r), sections=["foot_skate"])["foot_skate"] for r in (free, held))
    assert all(before["floor_slide"][foot]["total"] > 0.3 for foot in ("left", "right"))  # 50 cm at 1.7 m
    assert after["floor_slide"]["all"]["total"] < 0.03 * before["floor_slide"]["all"]["total"]
    if steps:  # planted feet roll on and off their plants as captured ones do, at most half the walk's own skate
        captured = measure(prepare(walk), sections=["foot_skate"])["foot_skate"]["all"]["mean_per_s"]
        assert after["all"]["mean_per_s"] < 0.5 * captured
    else:  # pinned plants
        assert after["all"]["mean_per_s"] < 0.1 * before["all"]["mean_per_s"]
    # Steps are no pops: the seams join as smoothly as the sources and no joint turns faster than theirs.
    seams = measure(held.motion, seams=held.seams, sections=["seams"])["seams"]
    assert max(seam["velocity_jump"]["ratio"] for seam in seams.values()) < 1.5
    steps = max_step_angle(held.motion.rotations[low - 1 : high + 2])
    idle_on_walk = on_skeleton(walk.skeleton, idle)  # the bundled idle lists its joints in another order
    source = np.maximum(max_step_angle(walk.rotations), max_step_angle(idle_on_walk.rotations))
    assert np.all(steps <= 1.5 * source + np.radians(2.0))


def test_steps_over_slides_leave_every_plant_a_frame_and_join_up(walk):
    # Three plants of the left foot 0.2 body heights apart, the blend sliding the ankle over the floor between
    # them, and every plant's pose out of the leg's reach (reach 0): each swing becomes a step that takes all
    # it may from the plants, yet the middle plant keeps a frame at its own pose and the path has no jump.
    body = find_body_map(walk.skeleton)
    scene = infer_scene(walk, body)
    count, leg = 40, body.legs[0]
    mask = np.zeros(count, dtype=bool)
    mask[:10] = mask[15:25] = mask[30:] = True
    poses = np.zeros((count, 3))
    for first, stop, place in ((0, 10, 0.0), (15, 25, 0.2), (30, 40, 0.4)):
        poses[first:stop, scene.ground_axes[0]] = place * scene.height
    points = np.zeros((count, walk.skeleton.num_joints + walk.skeleton.num_end_sites, 3))
    points[:, leg.end, scene.ground_axes[0]] = np.linspace(0.0, 0.4, count) * scene.height  # on the floor
    positions = np.zeros((count, walk.skeleton.num_joints, 3))
    positions[:, [limb.upper for limb in body.legs]] = 0.5 * scene.height * scene.up  # above every pose
    pose = WorldPose(np.zeros((count, walk.skeleton.num_joints, 4)), positions, points)
    character = Character.of(walk, body_map=body, scene=scene)
    gap = GapWindow(walk[:count], 0, character, pose, np.zeros((count, 2)), 0.0, 4)  # reach 0
    targets = {"left": FootTargets(mask.copy(), poses), "right": FootTargets(np.zeros(count, dtype=bool), poses)}
    plants = np.stack((mask, np.zeros(count, dtype=bool)), axis=1)
    stepped, stepping = _step_over_slides(targets, plants, gap, SUPPORT)
    path = stepped["left"].positions
    kept = mask & ~stepping[:, 0]
    assert kept[15:25].any() and np.allclose(path[15:25][kept[15:25]], poses[15])
    assert stepping[10:15, 0].all() and stepping[25:30, 0].all()  # both swings are steps ...
    # ... taking all they may: every frame but seam A, the middle plant's one, and the last blend before seam B.
    assert np.flatnonzero(~stepping[:, 0]).tolist() == [0, 24, *range(count - 1 - 4, count)]
    along = path[:, scene.ground_axes[0]] / scene.height
    assert np.all(np.diff(along) >= -1e-12) and along[0] == 0.0 and along[-1] == pytest.approx(0.4)
    assert np.abs(np.diff(along)).max() < 0.2 / 3  # no jump: each 0.2 is spread over several frames


# -------------------------------------------------------------------------------------------------- settings


def test_settings_act_as_the_keyword_options_do(walk):
    idle = read_bvh(bundled_path("games105__idle.bvh"))
    arguments = (walk, idle, 30, 150, 24, "inertialize", False)
    shorter = replace(Settings(), blend=replace(BlendSettings(), blend_time=0.1))
    by_option = transition(*arguments, blend_time=0.1).motion
    by_settings = transition(*arguments, settings=shorter).motion
    default = transition(*arguments).motion
    assert np.array_equal(by_option.rotations, by_settings.rotations)
    assert np.array_equal(by_option.translations, by_settings.translations)
    assert not np.allclose(by_option.rotations, default.rotations)  # the setting acts
    # A keyword option overrides the settings it is given with.
    assert np.array_equal(transition(*arguments, blend_time=0.3, settings=shorter).motion.rotations, default.rotations)


def test_the_cut_settings_bound_the_length_searched(walk):
    idle = read_bvh(bundled_path("games105__idle.bvh"))
    longer = replace(Settings(), cut=replace(CutSettings(), min_length_s=1.0))
    assert transition(idle, walk, support=False).cut.length < round(1.0 * idle.fps)
    assert transition(idle, walk, support=False, settings=longer).cut.length == round(1.0 * idle.fps)


def test_the_support_settings_set_the_quick_step(walk):
    # The short gap of test_a_foot_planted_apart_at_the_seams_of_a_short_gap_steps: its quick step takes
    # step_s seconds.
    start, end = 60, 69
    keyed = key_moved_forward(walk, end)
    body = find_body_map(walk.skeleton)
    for step_s in (0.1, 0.05):
        settings = replace(Settings(), support=replace(SupportSettings(), step_s=step_s))
        ankle = world_positions(inbetween(keyed, [(start, end)], "inertialize", settings=settings))
        moves = np.linalg.norm(np.diff(ankle[start : end + 1, body.legs[0].end], axis=0), axis=-1)
        assert np.count_nonzero(moves > 1e-6 * infer_scene(walk).height) == round(step_s * walk.fps)


def test_the_balance_settings_reach_the_balance(stand_to_sit):  # noqa: F811 - the imported fixture
    # The seated sitting down is balanced by default (tests/test_balance_integration.py); with no pass allowed
    # it comes back as the method and the support feet made it.
    plain, gap, seat, _, _ = stand_to_sit
    motion = read_bvh(shared("mixamo-mia__standToSit.bvh"))
    no_pass = replace(Settings(), balance=replace(BalanceSettings(), passes=0))
    balanced = inbetween_result(motion, [gap], "inertialize", balance=True, balance_target="com", support_points=seat)
    held = inbetween_result(motion, [gap], "inertialize", balance=True, balance_target="com", support_points=seat,
                            settings=no_pass)
    assert balanced.balance[0].passes and not held.balance[0].passes
    assert np.array_equal(held.motion.rotations, plain.motion.rotations)
    assert np.array_equal(held.motion.translations, plain.motion.translations)


def test_the_feet_settings_reach_the_support_feet(walk):
    idle = read_bvh(bundled_path("games105__idle.bvh"))
    default = transition(idle, walk, 100, 60, 20)
    slower = replace(Settings(), planting=replace(PlantSettings(), blend_seconds=0.3))
    stricter = replace(Settings(), contacts=replace(ContactSettings(), height=0.01, height_exit=0.02))
    faded = transition(idle, walk, 100, 60, 20, settings=slower)
    fewer = transition(idle, walk, 100, 60, 20, settings=stricter)
    assert not np.array_equal(faded.motion.rotations, default.motion.rotations)
    assert fewer.contacts.array.sum() < default.contacts.array.sum()


@pytest.mark.parametrize("name", ["cmu-cgspeed__01_01", "games105__walk60"])
def test_a_clip_already_on_the_skeleton_keeps_its_arrays_and_any_other_is_copied_onto_it(name):
    """on_skeleton returns a clip whose joints and offsets are already the skeleton's as its own arrays (no copy
    of a long clip), and those arrays are, bit for bit, what the copying path makes of them; a clip whose fixed
    joint differs by one bit (-0.0 for 0.0, a changed offset) on one frame is copied and given the offsets."""
    from segue.data import bundled_path

    motion = read_bvh(bundled_path(name))
    skeleton = motion.skeleton
    kept = on_skeleton(skeleton, Motion(skeleton, motion.rotations, motion.translations, motion.fps))
    assert kept.rotations is motion.rotations and kept.translations is motion.translations
    fixed = np.array([not skeleton.position_axes(j) for j in range(skeleton.num_joints)])
    copied = np.where(fixed[:, None], skeleton.offsets, motion.translations)
    assert np.array_equal(copied.view(np.uint64), kept.translations.view(np.uint64))
    joint = int(np.flatnonzero(fixed)[0])
    zero = np.flatnonzero(skeleton.offsets[joint] == 0.0)
    for change in ("negative zero", "offset"):
        translations = motion.translations.copy()
        if change == "negative zero" and len(zero):
            translations[7, joint, zero[0]] = -0.0
        else:
            translations[7, joint, 0] += 1.0
        moved = on_skeleton(skeleton, Motion(skeleton, motion.rotations, translations, motion.fps))
        assert moved.translations is not translations
        assert np.array_equal(moved.translations.view(np.uint64), copied.view(np.uint64))


@pytest.mark.parametrize("first,second", [("games105__idle.bvh", "games105__walk60.bvh"),
                                          ("games105__walk60.bvh", "games105__idle.bvh")])
def test_support_feet_keep_the_knees_on_the_side_the_sources_bend_them(first, second):
    # Idle into walk: the gap's own frames hold the idle's nearly straight knees, and where the blend overshoots
    # the left knee bends backwards (10.6° about the walk's hinge). The legs are solved about the hinges of the
    # known frames around the gap, never the window's (which pointed the left knee's hinge 172° the wrong way and
    # bent that knee 31° backwards to hold the foot). The new frames bend no knee backwards beyond the sources.
    a, b = read_bvh(bundled_path(first)), read_bvh(bundled_path(second))
    result = transition(a, b)
    low, high = result.seams
    motion = result.motion
    known = motion[np.r_[: low + 1, high : motion.num_frames]]  # the sources' frames
    for side, leg in zip(("left", "right"), find_body_map(motion.skeleton).legs):
        chain = limb_chain(motion.skeleton, leg, known)
        source = np.degrees(limb_flexion(known, chain)).min()
        new = np.degrees(limb_flexion(motion[low + 1 : high], chain))
        assert new.min() >= min(source, 0.0) - 1.0, f"{side} knee: {new.min():.1f}° against the sources' {source:.1f}°"


def test_a_transitions_contacts_are_its_held_frames_and_its_balance_reads_only_the_frames_around_them():
    """Between clips long enough that the frames the balance and the lift read (:func:`gap_contacts`) are a small
    part of them: the result's contacts are those of the motion with its support feet held (found when read, over
    every frame), whatever balance and lift did after; the contacts the balance and lift read agree with them
    around the gap and say nothing farther away."""
    walk = read_bvh(bundled_path("cmu-cgspeed__01_01"))
    index = np.arange(1500) % walk.num_frames
    a = Motion(walk.skeleton, walk.rotations[index], walk.translations[index], walk.fps)
    character = Character.of(a)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        held = transition(a, a, 700, 760, 30, character=character, balance=False,
                          settings=Settings(support=SupportSettings(lift_low_feet=False)))
        full = transition(a, a, 700, 760, 30, character=character)
    start, end = full.seams
    assert not np.array_equal(full.motion.rotations[start + 1 : end], held.motion.rotations[start + 1 : end])
    expected = support_contacts(held.motion, [(start, end)], [None], character, ContactSettings())
    assert np.array_equal(full.contacts.array, held.contacts.array)
    assert np.array_equal(held.contacts.array[: start + 1], expected.array[: start + 1])
    reach = 40
    local = gap_contacts(held.motion, start, end, None, character, reach, ContactSettings())
    near = slice(start - reach, end + reach + 1)
    assert not local.array[: start - reach].any() and not local.array[end + reach + 1 :].any()
    assert np.mean(local.array[near] == held.contacts.array[near]) > 0.95
