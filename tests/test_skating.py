"""The skating ratio: GMD's definition reproduced loop by loop, its invariance to frame rate and units, edits
measured from their source, the new frames of gaps, and what captured clips read."""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest

import segue
from segue.character import Character
from segue.data import bundled_path
from segue.metrics import SKATING_HEIGHT_M, key_metrics, measure, measure_before_after
from segue.metrics.measure import gap_spans, prepare, skating_section
from segue.metrics.skating import (
    SKATE_SPEED_M_S,
    SKATING_STEP_S,
    SKATING_WINDOW_S,
    ahead,
    skating_ratio,
    skating_steps,
    step_speeds,
    window_frames,
)
from segue.model.contacts import Contacts

from .conftest import shared

H = 1.7  # metres: GMD's thresholds are for this body height


def gmd_reference(feet: np.ndarray) -> float:
    """GMD's ``calculate_skating_ratio`` written out loop by loop for one clip: ``feet (T, 2, 3)`` metres, y up,
    20 fps (an independent reading of korrawe/guided-motion-diffusion, data_loaders/humanml/utils/metrics.py)."""
    fps, height, speed, window = 20.0, 0.05, 0.5, 5
    frames = feet.shape[0]
    velocity = np.zeros((frames - 1, 2))
    for t in range(frames - 1):
        for f in range(2):
            dx, dz = feet[t + 1, f, 0] - feet[t, f, 0], feet[t + 1, f, 2] - feet[t, f, 2]
            velocity[t, f] = np.hypot(dx, dz) * fps
    skating = 0
    for t in range(frames - 1):
        any_foot = False
        for f in range(2):
            # uniform_filter1d(size=5, mode="constant"): centred, zeros beyond the ends.
            total = sum(velocity[j, f] for j in range(t - window // 2, t + window // 2 + 1) if 0 <= j < frames - 1)
            low = feet[t, f, 1] < height and feet[t + 1, f, 1] < height
            if low and velocity[t, f] > speed and total / window > speed:
                any_foot = True
        skating += any_foot
    return skating / (frames - 1)


def synthetic_feet(fps: float, seconds: float = 3.0, seed: int = 0) -> np.ndarray:
    """Two toes ``(T, 2, 3)`` in metres, y up, moving forward with speed and height varying smoothly: frames low
    and fast, low and slow, and high."""
    time = np.arange(int(round(seconds * fps))) / fps
    rng = np.random.default_rng(seed)
    feet = np.zeros((len(time), 2, 3))
    for foot in range(2):
        phase = rng.uniform(0, 2 * np.pi)
        feet[:, foot, 0] = 0.6 * time + 0.35 * np.sin(2 * np.pi * 0.9 * time + phase) / (2 * np.pi * 0.9)
        feet[:, foot, 1] = 0.045 + 0.04 * np.sin(2 * np.pi * 0.7 * time + 2 * phase)
        feet[:, foot, 2] = 0.1 * foot + 0.02 * np.sin(2 * np.pi * 0.3 * time)
    return feet


def ratio_of(feet: np.ndarray, fps: float, scale: float = 1.0, average: bool = True) -> float:
    """The skating ratio of toes ``(T, 2, 3)`` in metres (y up) for a body ``H`` metres tall, written in units of
    ``1 / scale`` metres."""
    height = scale * H
    points = scale * feet
    return skating_ratio(skating_steps(points[..., 1] / height, points[..., [0, 2]] / height, fps, average=average))


def test_the_definition_is_gmds():
    assert SKATING_HEIGHT_M == 0.05 and SKATE_SPEED_M_S == 0.5
    assert window_frames(20.0, SKATING_WINDOW_S) == 5 and SKATING_STEP_S * 20.0 == pytest.approx(1.0)


@pytest.mark.parametrize("seed", range(4))
def test_reproduces_gmd_at_20_fps(seed):
    feet = synthetic_feet(20.0, seed=seed)
    expected = gmd_reference(feet)
    assert 0.05 < expected < 0.95  # the clip exercises both outcomes
    assert ratio_of(feet, 20.0) == pytest.approx(expected, abs=1e-12)


def test_units_do_not_matter():
    feet = synthetic_feet(30.0)
    assert ratio_of(feet, 30.0, scale=100.0) == pytest.approx(ratio_of(feet, 30.0))
    assert ratio_of(feet, 30.0, scale=1 / 0.0564) == pytest.approx(ratio_of(feet, 30.0))


def test_frame_rate_does_not_matter():
    """The same motion sampled at 20 to 120 fps reads the same, to the share of one 20 fps step or so."""
    seconds = 6.0
    reference = ratio_of(synthetic_feet(20.0, seconds), 20.0)
    for fps in (24.0, 30.0, 60.0, 100.0, 120.0):
        assert ratio_of(synthetic_feet(fps, seconds), fps) == pytest.approx(reference, abs=2.5 / (20 * seconds))


def test_capture_noise_at_high_frame_rates_is_not_skating():
    """A toe standing still with 3 mm of noise at 120 fps: one-frame differences read it as moving faster than
    0.5 m/s; the speed over 0.05 s does not."""
    rng = np.random.default_rng(1)
    feet = rng.normal(0, 0.003, (600, 2, 3))
    feet[..., 1] = 0.01
    one_frame = np.linalg.norm(np.diff(feet[:, :, [0, 2]], axis=0), axis=-1) * 120.0
    assert (one_frame > 0.5).mean() > 0.3
    assert ratio_of(feet, 120.0) == 0.0


@pytest.mark.parametrize("speed, height, expected", [(0.6, 0.0, True), (0.4, 0.0, False), (0.6, 0.06, False)])
def test_constant_glide(speed, height, expected):
    """A toe gliding at constant speed skates (but at the clip's ends, where the zero-padded average falls
    under the limit) only if it is both low and faster than 0.5 m/s."""
    fps = 30.0
    feet = np.zeros((90, 2, 3))
    feet[:, 0, 0] = speed * np.arange(90) / fps
    feet[:, :, 1] = height
    feet[:, 1, 1] = 1.0  # the other foot high
    steps = skating_steps(feet[..., 1] / H, feet[..., [0, 2]] / H, fps)[:, 0]
    half = window_frames(fps, SKATING_WINDOW_S) // 2
    assert steps[half:-half].all() if expected else not steps.any()


def test_steps_of_a_fractional_length_are_interpolated():
    values = np.arange(10.0)[:, None] ** 2
    assert np.allclose(ahead(values, 2.0)[:, 0], (np.arange(8) + 2.0) ** 2)
    later = ahead(values, 1.5)[:, 0]
    assert len(later) == 8
    assert np.allclose(later, 0.5 * ((np.arange(8) + 1.0) ** 2 + (np.arange(8) + 2.0) ** 2))
    ground = np.zeros((10, 1, 2))
    ground[:, 0, 0] = 0.2 * np.arange(10)
    assert np.allclose(step_speeds(ground, 30.0), 0.2 * 30.0)


def load(name: str) -> segue.Motion:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return segue.read_bvh(bundled_path(name))


def test_an_edit_is_measured_from_its_source():
    """Measured against itself a clip reads as alone; its toes lowered by 1 % of the body height read 1 % lower
    (from the source's floor and resting levels), not "at their new resting level"."""
    motion = load("games105__walk60")
    character = Character.of(motion)
    alone = prepare(motion, character=character)
    against = prepare(motion, character=character, reference=motion)
    assert np.allclose(alone.signals.clearance, against.signals.clearance, rtol=0, atol=1e-12)
    scene = character.scene
    translations = motion.translations.copy()
    translations[:, 0, scene.up_axis] -= scene.up_sign * 0.01 * scene.height
    lowered = motion.with_arrays(translations=translations)
    own = prepare(lowered, character=character, contacts=alone.contacts)
    measured = prepare(lowered, character=character, contacts=alone.contacts, reference=motion)
    assert np.allclose(measured.signals.clearance, alone.signals.clearance - 0.01)
    assert np.allclose(own.signals.clearance, alone.signals.clearance)  # on its own it rests where it rests
    report = measure_before_after(motion, lowered, alone.contacts, character=character, sections=["skating"])
    assert report["after"]["skating"]["ratio"] > report["before"]["skating"]["ratio"]
    with pytest.raises(ValueError, match="the reference has 10 frames"):
        prepare(motion, character=character, reference=motion[:10])


def test_new_frames_of_gaps():
    """Seams in pairs bound gaps: the share of their new frames in contact, the skating ratio over the steps
    within their frames, seams included; a lone seam bounds none."""
    motion = load("games105__walk60")
    character = Character.of(motion)
    contacts = segue.detect_contacts(motion, character=character)
    clip = prepare(motion, contacts=contacts, seams=(41, 70, 100, 131), character=character)
    assert gap_spans(clip.seams) == [(41, 70), (100, 131)]
    new = np.r_[41:70, 100:131]
    result = skating_section(clip)["new_frames"]
    assert result["frames"] == len(new)
    assert result["contact_share"] == pytest.approx((contacts.left | contacts.right)[new].mean())
    steps = skating_steps(clip.signals.clearance[:, [1, 3]],
                          clip.scene.ground(clip.pose.points[:, character.contact_points][:, [1, 3]]) / clip.scene.height,
                          motion.fps)
    lag = motion.num_frames - len(steps)
    within = [k for k in range(len(steps)) if any(a - 1 <= k and k + lag <= b for a, b in ((41, 70), (100, 131)))]
    assert result["steps"] == len(within)
    assert result["ratio"] == pytest.approx(steps[within].any(axis=1).mean())
    assert "new_frames" not in skating_section(prepare(motion, contacts=contacts, seams=(41,), character=character))
    keys = key_metrics(measure(clip))
    assert keys["share of the new frames with a foot in contact"] == result["contact_share"]
    assert keys["skating ratio of the new frames"] == result["ratio"]
    assert "skating ratio: share of steps with a toe below 5 cm faster than 0.5 m/s" in keys


@pytest.mark.parametrize("name, low, high", [
    ("cmu-cgspeed__walk.bvh", 0.05, 0.12),
    ("games105__walk60.bvh", 0.08, 0.15),
    ("iclone-cmu__002_01.bvh", 0.13, 0.21),
    ("bandai__dataset-2_walk_normal_001.bvh", 0.15, 0.23),
    ("games105__idle.bvh", 0.0, 0.0),
    ("mixamo-beta__idle.bvh", 0.0, 0.0),
    ("bandai__dataset-1_bow_normal_001.bvh", 0.0, 0.0),
])
def test_what_captured_clips_read(name, low, high):
    """Captured walks read 0.05–0.23 and standing clips 0; the walks' skating steps lie at lift-off and landing:
    at most 5 % of them have the foot in contact at both ends."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        motion = segue.read_bvh(shared(name))
    clip = prepare(motion)
    assert low <= skating_section(clip)["ratio"] <= high
    toes = [1, 3]
    steps = skating_steps(clip.signals.clearance[:, toes],
                          clip.scene.ground(clip.pose.points[:, clip.character.contact_points][:, toes])
                          / clip.scene.height, motion.fps)
    lag = motion.num_frames - len(steps)
    feet = np.stack((clip.contacts.left, clip.contacts.right), axis=1)
    during = steps & feet[:-lag] & feet[lag:]
    assert during.sum() <= 0.05 * max(steps.sum(), 1)


def test_a_captured_walk_reads_the_same_at_every_frame_rate():
    """The CMU walk at its 120 fps reads what GMD reads at 20 fps, averaged over the six phases of taking every
    sixth frame (GMD's reading of one phase ranges from 0.05 to 0.13 on this short clip); so do 60 and 30 fps,
    each averaged over its phases. One-frame differences would read it as skating far more at 120 fps than at 30."""
    motion = load("cmu-cgspeed__walk")
    clip = prepare(motion)
    toes = [1, 3]
    clearance = clip.signals.clearance[:, toes]
    ground = clip.scene.ground(clip.pose.points[:, clip.character.contact_points][:, toes]) / clip.scene.height
    full = skating_section(clip)["ratio"]
    for every in (6, 4, 2):
        fps = motion.fps / every
        phases = [skating_ratio(skating_steps(clearance[k::every], ground[k::every], fps)) for k in range(every)]
        assert np.mean(phases) == pytest.approx(full, abs=0.01)
    one_frame = {every: skating_ratio(skating_steps(clearance[::every], ground[::every], motion.fps / every,
                                                    step=every / motion.fps)) for every in (1, 4)}
    assert one_frame[1] > 1.5 * one_frame[4] and one_frame[1] > 2 * full


def test_a_clip_without_toes_reads_zero():
    motion = load("games105__walk60")
    character = Character.of(motion)
    body = character.body_map
    legs = tuple(replace(leg, tip=None) for leg in body.legs)
    toeless = replace(character, body_map=replace(body, left_leg=legs[0], right_leg=legs[1]))
    clip = prepare(motion, character=toeless, contacts=Contacts.none(motion.num_frames))
    assert skating_section(clip)["ratio"] == 0.0
