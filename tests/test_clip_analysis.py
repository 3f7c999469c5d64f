"""Per-clip analyses kept in the Character (``Character.clip_analysis``), and what transitions read of them: a
transition between clips already analysed gives the same result as the first, and its contacts, found when
first read, are those detected on the result."""

from __future__ import annotations

import gc
import pickle

import numpy as np
import pytest

from segue import Motion, detect_contacts, read_bvh, transition
from segue.character.character import Character
from segue.data import bundled_path
from segue.synthesis.checks import on_skeleton
from segue.synthesis.cut import find_cut
from segue.synthesis.placement import find_facing


@pytest.fixture(scope="module")
def clips() -> tuple[Motion, Motion]:
    return read_bvh(bundled_path("games105__walk60.bvh")), read_bvh(bundled_path("games105__idle.bvh"))


def copy_of(motion: Motion) -> Motion:
    """A clip of the same values in new arrays: nothing of it is analysed yet."""
    return Motion(motion.skeleton, motion.rotations.copy(), motion.translations.copy(), motion.fps)


def test_an_analysis_is_computed_once_per_clip_and_key(clips):
    walk, _ = clips
    character = Character.of(walk)
    calls = []

    def compute():
        calls.append(1)
        return object()

    first = character.clip_analysis(walk, "thing", compute)
    assert character.clip_analysis(walk, "thing", compute) is first
    assert len(calls) == 1
    character.clip_analysis(walk, "other", compute)
    other_clip = copy_of(walk)
    character.clip_analysis(other_clip, "thing", compute)
    assert len(calls) == 3, "another key or another clip is computed anew"


def test_an_analysis_goes_with_its_clip_and_its_character(clips):
    walk, _ = clips
    character = Character.of(walk)
    clip = copy_of(walk)
    character.clip_analysis(clip, "thing", lambda: 1)
    assert len(character._analyses) == 1
    del clip
    gc.collect()
    assert len(character._analyses) == 0, "an analysis does not keep its clip alive"
    moved = character.with_scene(character.scene)
    assert moved._analyses is not character._analyses, "a character in another scene analyses anew"


@pytest.mark.parametrize("options", [{"support": False}, {}, {"method": "crossfade"}, {"balance": True}],
                         ids=["no support", "support", "crossfade", "balance"])
def test_a_transition_between_analysed_clips_is_the_first_one_again(clips, options):
    walk, idle = clips
    character = Character.of(walk)
    first = transition(walk, idle, 30, 150, 24, character=character, **options)
    again = transition(walk, idle, 30, 150, 24, character=character, **options)
    fresh = transition(copy_of(walk), copy_of(idle), 30, 150, 24, **options)
    for other in (again, fresh):
        assert np.array_equal(other.motion.rotations, first.motion.rotations)
        assert np.array_equal(other.motion.translations, first.motion.translations)
        assert other.turn == first.turn and np.array_equal(other.shift, first.shift)
        assert np.array_equal(other.contacts.array, first.contacts.array)


def test_the_contacts_found_when_read_are_those_detected_on_the_result(clips):
    walk, idle = clips
    character = Character.of(walk)
    # without balance: the contacts are found on the frames before balance, which moves swing feet with the body
    # (here one frame 3 after the seam reads another contact afterwards)
    result = transition(walk, idle, 30, 150, 24, character=character, support=False, balance=False)
    detected = detect_contacts(result.motion, character=character)
    assert np.array_equal(result.contacts.array, detected.array)
    assert result.contacts is result.contacts, "found once"


def test_the_kept_frames_of_the_second_clip_are_moved_rigidly(clips):
    walk, idle = clips
    result = transition(walk, idle, 30, 150, 24, support=False)
    seam = result.seams[1]
    kept = result.motion[seam:]
    source = on_skeleton(walk.skeleton, idle)[150:]  # idle lists the branches in another order
    roots = walk.skeleton.roots
    others = np.setdiff1d(np.arange(walk.skeleton.num_joints), roots)
    assert np.array_equal(kept.rotations[:, others], source.rotations[:, others])
    # The roots: turned by one rotation about the up axis and shifted by result.shift (heights lifted alike).
    up = Character.of(walk).scene.up
    moved = kept.translations[:, roots] - source.translations[:, roots]
    vertical = moved @ up
    assert np.allclose(vertical, result.shift @ up, atol=1e-9 * Character.of(walk).height)


def test_a_cut_searched_with_the_character_is_the_cut_searched_without(clips):
    walk, idle = clips
    idle = on_skeleton(walk.skeleton, idle)
    character = Character.of(walk)
    facing = find_facing(walk, character)
    alone = find_cut(walk, idle, length=20, facing=facing)
    for _ in range(2):  # the clips' features found, then read back
        assert find_cut(walk, idle, length=20, facing=facing, character=character) == alone


def test_a_character_pickles_without_its_analyses(clips):
    walk, _ = clips
    character = Character.of(walk)
    character.clip_analysis(walk, "thing", lambda: 1)
    copy = pickle.loads(pickle.dumps(character))
    assert copy.skeleton.names == character.skeleton.names and np.array_equal(copy.reference, character.reference)
    assert copy.scene.as_dict() == character.scene.as_dict() and len(copy._analyses) == 0
    assert copy.clip_analysis(walk, "thing", lambda: 2) == 2, "the copy analyses anew"
