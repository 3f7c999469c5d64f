"""Lifting feet that move fast low over the floor (issue 14, :mod:`segue.feet.lifting`): the new frames of a
filled walk gap have no more low fast toe steps than the truth's on the same frames, and fewer than without the
lift; the envelope covers every frame's need and fades to zero."""

from __future__ import annotations

import warnings

import numpy as np

from segue import read_bvh
from segue.character.character import Character
from segue.data import bundled_path
from segue.metrics import lafan
from segue.feet.lifting import lift_envelope, lift_low_feet, seam_heights
from segue.feet.settings import ContactSettings, LiftSettings, PlantSettings
from segue.metrics.measure import prepare, toe_skating_steps
from segue.synthesis.inbetween import inbetween, inbetween_result
from segue.synthesis.settings import Settings, SupportSettings
from segue.synthesis.support import lift_gap_feet

NO_LIFT = Settings(support=SupportSettings(lift_low_feet=False))


def quiet(function, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return function(*args, **kwargs)


def test_the_envelope_covers_each_need_and_fades_within_its_width():
    need = np.zeros(21)
    need[10], need[12] = 1.0, 0.5
    lift = lift_envelope(need, 3)
    assert np.all(lift >= need)
    assert np.all(lift[:8] == 0.0) and np.all(lift[16:] == 0.0)  # farther than 3 frames from every need
    assert lift[10] == 1.0 and 0.0 < lift[8] < lift[9] < 1.0  # it rises before the fast frames
    assert np.abs(np.diff(lift, 2)).max() < 1.0  # no jump


def low_fast_steps(motion, first: int, stop: int, character: Character) -> int:
    """The steps starting at frames ``first .. stop - 1`` that GMD's skating ratio counts (a toe below 5 cm at 1.7 m
    moving faster than 0.5 m/s over 0.05 s, its 0.25 s average too; :func:`toe_skating_steps`), each motion's
    contacts and resting levels its own: the issue's measure, read on the truth's frames for the reference."""
    return int(toe_skating_steps(prepare(motion, character=character)).any(axis=1)[first:stop].sum())


def test_a_filled_walk_gap_has_no_more_low_fast_toes_than_the_truth():
    """Two gaps of a turning walk and one of a straight walk, filled by the default in-betweening: over the steps
    starting in the gap, the toes skid low and fast on no more steps than the captured walk's on the same frames
    (GMD's reading: 0.02 / 0.23 / 0 of the steps against the truth's 0.08 / 0.27 / 0.10) and on no more than
    without the lift (0.22 / 0.27 / 0); the known frames are the source's."""
    for name, gaps in (("games105__walk_and_turn_left", [(100, 150), (200, 230)]),
                       ("cmu-cgspeed__walk", [(60, 100)])):
        walk = read_bvh(bundled_path(name))
        character = Character.of(walk)
        lifted = quiet(inbetween, walk, gaps)
        unlifted = quiet(inbetween, walk, gaps, settings=NO_LIFT)
        for start, end in gaps:
            counts = [low_fast_steps(m, start, end, character) for m in (walk, lifted, unlifted)]
            assert counts[1] <= counts[0], f"{name} {start}-{end}: {counts[1]} low fast steps, truth {counts[0]}"
            assert counts[1] <= counts[2]
        known = np.ones(walk.num_frames, dtype=bool)
        for start, end in gaps:
            known[start + 1 : end] = False
        assert np.array_equal(lifted.rotations[known], walk.rotations[known])


def test_lifting_changes_only_liftable_frames_and_clears_the_skating_steps():
    """A walk's own frames lifted wherever its toes skid (all frames but the first and last 10 liftable): GMD's
    skating ratio over the liftable frames falls, the frames that may not change stay, the bones stay."""
    walk = read_bvh(bundled_path("cmu-cgspeed__walk"))[:200]
    character = Character.of(walk)
    liftable = np.zeros((walk.num_frames, 2), dtype=bool)
    liftable[10:-10] = True
    lifted = lift_low_feet(walk, character, liftable, LiftSettings(), ContactSettings(), PlantSettings())
    assert np.array_equal(lifted.rotations[:10], walk.rotations[:10])
    assert np.array_equal(lifted.rotations[-10:], walk.rotations[-10:])
    assert np.array_equal(lifted.translations, walk.translations)  # the body stays where it is
    before = toe_skating_steps(prepare(walk, character=character))[15:-15].any(axis=1).mean()
    after = toe_skating_steps(prepare(lifted, character=character))[15:-15].any(axis=1).mean()
    assert before > 0.05 and after < 0.5 * before, (before, after)


def test_lift_envelope_is_the_upper_envelope_of_its_bumps():
    """The windowed envelope equals its definition, max over every frame g of need[g] · S(1 − |f − g| / width)."""
    from segue.feet.lifting import lift_envelope
    from segue.feet.planting import smootherstep

    rng = np.random.default_rng(14)
    for frames, width in ((1, 3), (2, 1), (7, 9), (60, 4), (200, 21)):
        need = np.where(rng.random(frames) < 0.3, rng.random(frames), 0.0)
        index = np.arange(frames)
        expected = (need[None, :] * smootherstep(1.0 - np.abs(index[:, None] - index[None, :]) / width)).max(axis=1)
        assert np.array_equal(lift_envelope(need, width), expected)


def test_the_lift_of_a_gap_reads_only_the_frames_around_it():
    """A gap's lift measures the gap and ``context_seconds`` of the clip on either side (its cost grows with the
    new frames, not with the clip): frames farther away replaced by a still pose change nothing it does, and it
    changes only the gap's frames, in place where asked."""
    walk = read_bvh(bundled_path("games105__walk_and_turn_left"))
    character = Character.of(walk)
    start, end = 200, 230
    filled = quiet(inbetween_result, walk, [(start, end)], "inertialize", settings=NO_LIFT, character=character)
    lift = Settings().support.lift
    reach = round(lift.context_seconds * walk.fps)
    lifted = quiet(lift_gap_feet, filled.motion, start, end, character, filled.contacts, Settings(), lift)
    assert not np.array_equal(lifted.rotations[start + 1 : end], filled.motion.rotations[start + 1 : end])
    outside = np.ones(walk.num_frames, dtype=bool)
    outside[start + 1 : end] = False
    assert np.array_equal(lifted.rotations[outside], filled.motion.rotations[outside])
    far = np.ones(walk.num_frames, dtype=bool)
    far[start - reach : end + reach + 1] = False
    rotations, translations = filled.motion.rotations.copy(), filled.motion.translations.copy()
    rotations[far], translations[far] = rotations[0], translations[0]
    altered = filled.motion.with_arrays(rotations, translations)
    again = quiet(lift_gap_feet, altered, start, end, character, filled.contacts, Settings(), lift, in_place=True)
    assert np.array_equal(again.rotations[start + 1 : end], lifted.rotations[start + 1 : end])
    assert again.rotations is rotations  # written into the motion given


def test_seam_heights_join_the_seams_with_their_slopes():
    """The curve between two fixed frames is the cubic Hermite of their values and one-sided slopes: a height
    changing at a constant rate is reproduced exactly, a run reaching the clip's edge keeps its own values, and
    fixed frames keep theirs."""
    frames = np.arange(20, dtype=float)
    liftable = (frames > 5) & (frames < 12)
    linear = 0.3 + 0.02 * frames
    assert np.allclose(seam_heights(linear + np.where(liftable, 1.0, 0.0), liftable), linear)
    wiggly = np.sin(frames)
    edge = frames > 15
    assert np.array_equal(seam_heights(wiggly, edge), wiggly)
    curve = seam_heights(wiggly, liftable)
    assert np.array_equal(curve[~liftable], wiggly[~liftable])
    # value and slope continuous at both seams: second differences across them stay small
    assert np.abs(np.diff(curve[4:14], 2)).max() < 2.0


def test_short_gaps_of_walks_have_no_more_low_fast_toes_than_the_truth():
    """The LaFAN1 protocol's shortest gap (5 new frames at 30 fps) every 0.3 s of three walks, filled by the
    default in-betweening: summed over the gaps, the toes skid low and fast (GMD's reading) on no more steps than
    the captured walks' on the same frames, and on fewer than without the lift (18 against the truth's 27 and 29
    unlifted: the lift follows the seams' own toe heights where a seam cap keeps its bump low)."""
    counts = np.zeros(3, dtype=int)
    for name in ("games105__walk_and_turn_left", "games105__walk60", "cmu-cgspeed__walk"):
        walk = lafan.at_protocol_rate(read_bvh(bundled_path(name)))
        character = Character.of(walk)
        gaps = [(start, start + 6) for start in range(12, walk.num_frames - 12, 9)]
        filled = [walk, quiet(inbetween, walk, gaps), quiet(inbetween, walk, gaps, settings=NO_LIFT)]
        for k, motion in enumerate(filled):
            skating = toe_skating_steps(prepare(motion, character=character)).any(axis=1)
            counts[k] += sum(int(skating[start:end].sum()) for start, end in gaps)
    truth, lifted, unlifted = counts
    assert lifted <= truth and lifted < unlifted, counts
