"""A stand-in for ``segue.metrics.skating`` (branch p14-skids, not yet on main): GMD's skating ratio of the toes.

The same definition as that module's, for the evaluation only (``benchmarks.inbetween``); once it is merged,
use its ``skating_steps`` on the toes' clearance and ground track (as ``segue.metrics.measure.skating_section``
reads them) in place of :func:`toe_skating_steps` and delete this file.

GMD's ``calculate_skating_ratio`` (Karunratanakul et al. 2023) counts the steps in which some toe is below 5 cm
at both ends and moves horizontally faster than 0.5 m/s, its 0.25 s centred moving average (zero beyond the ends)
too; here 5 cm and 0.5 m/s are for a person of 1.7 m (body heights), the height is the clearance above the toe's
own resting level (:func:`segue.feet.detection.foot_signals`) and a step spans 0.05 s at any frame rate (GMD's
one frame at 20 fps; a fractional end is interpolated linearly).
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import uniform_filter1d

from segue.character.scene import REFERENCE_HEIGHT_M
from segue.metrics.measure import contact_point_positions
from segue.model.contacts import CONTACT_POINTS, FEET

HEIGHT_M, SPEED_M_S, STEP_S, WINDOW_S = 0.05, 0.5, 0.05, 0.25


def _ahead(values: np.ndarray, step: float) -> np.ndarray:
    """``values`` (F, ...) at frames ``k + step`` for ``k = 0 .. F − ⌈step⌉ − 1`` (linear between frames)."""
    whole, part = int(np.floor(step + 1e-9)), step - np.floor(step + 1e-9)
    count = max(len(values) - int(np.ceil(step - 1e-9)), 0)
    if part < 1e-9:
        return values[whole : whole + count]
    return (1.0 - part) * values[whole : whole + count] + part * values[whole + 1 : whole + 1 + count]


def toe_skating_steps(clip) -> np.ndarray:
    """Per step of 0.05 s from frame ``k`` (``(F − ⌈0.05 · fps⌉,)``, bool), whether some toe of a
    :class:`segue.metrics.measure.Clip` skates."""
    toes = [k for k in (CONTACT_POINTS.index(f"{foot}_toe") for foot in FEET) if clip.signals.present[k]]
    clearance = clip.signals.clearance[:, toes]
    ground = clip.scene.ground(contact_point_positions(clip)[:, toes]) / clip.scene.height
    fps = clip.motion.fps
    step = STEP_S * fps
    later = _ahead(ground, step)
    speed = np.linalg.norm(later - ground[: len(later)], axis=-1) / STEP_S
    height, limit = HEIGHT_M / REFERENCE_HEIGHT_M, SPEED_M_S / REFERENCE_HEIGHT_M
    low = (_ahead(clearance, step) < height) & (clearance[: len(speed)] < height)
    fast = speed > limit
    if len(speed):
        fast &= uniform_filter1d(speed, 2 * round(0.5 * WINDOW_S * fps) + 1, axis=0, mode="constant") > limit
    return (low & fast).any(axis=1)
