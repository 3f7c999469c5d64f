"""The skating ratio of Guided Motion Diffusion, in body heights and at any frame rate.

Source: ``calculate_skating_ratio`` of Karunratanakul et al.'s Guided Motion Diffusion (GMD, 2023;
``data_loaders/humanml/utils/metrics.py``). On HumanML3D (20 fps, metres, the floor at the clip's lowest joint)
it reads the two SMPL ``foot`` joints (the balls of the feet) and counts the pairs of consecutive frames in which
some foot

* is below 5 cm at both frames,
* moves horizontally faster than 0.5 m/s between them (a forward difference), and
* moves faster than 0.5 m/s on the 5-frame (0.25 s) centred moving average of that speed, zero beyond the
  clip's ends (``scipy.ndimage.uniform_filter1d(mode="constant")``);

the ratio is that count over the ``F − 1`` pairs. Here:

* **Body heights.** 5 cm and 0.5 m/s are for a person of
  :data:`~segue.character.scene.REFERENCE_HEIGHT_M`: ``0.05 / 1.7`` body heights and ``0.5 / 1.7`` body heights
  per second, in any unit.
* **Any frame rate.** GMD's speed is a displacement over 0.05 s. So is this one, at every frame ``k``: from
  ``k`` to ``k + s``, ``s = 0.05 · fps`` frames (1.5 at 30 fps, 6 at 120; a fractional end is interpolated
  linearly), the point low at both ends. The average runs over the odd number of frames nearest 0.25 s. At
  20 fps this is GMD's reading; one-frame differences would make the ratio grow with the frame rate (capture
  noise at 120 fps is fast over 1/120 s).
* **Height above the toe's own resting level**: the clearance of :func:`segue.feet.detection.foot_signals`.
  HumanML3D's floor is the lowest joint, the toe itself; a BVH toe joint rests 0 to 4.5 cm above the floor
  depending on the rig.
* **The toes** (``Limb.tip``), GMD's points: segue's heel point is the ankle joint, which passes low over the
  floor at every heel strike of a captured walk.

Captured locomotion reads 0.05–0.4 and standing clips 0 (``docs/contacts.md``): normal gait skates by this
definition at lift-off and landing, so only a difference from the truth's reading on the same frames says
something about an edit.
"""

from __future__ import annotations

import numpy as np

from ..character.scene import REFERENCE_HEIGHT_M
from ..kinematics.smoothing import running_mean

#: the skating ratio's height band, metres for a person of REFERENCE_HEIGHT_M (GMD's 5 cm).
SKATING_HEIGHT_M = 0.05
#: the speed above which a low point skates, m/s for a person of REFERENCE_HEIGHT_M (GMD's 0.5 m/s); also the
#: skate ratio's limit during contacts.
SKATE_SPEED_M_S = 0.5
#: the time over which a speed is a displacement, seconds (one frame at GMD's 20 fps).
SKATING_STEP_S = 0.05
#: the length of the speed's moving average, seconds (five frames at 20 fps).
SKATING_WINDOW_S = 0.25


def window_frames(fps: float, seconds: float) -> int:
    """The odd number of frames nearest ``seconds`` at ``fps`` (at least 1), so that a moving average stays
    centred (5 for 0.25 s at 20 fps, 7 at 30, 31 at 120)."""
    return 2 * int(round(0.5 * seconds * fps)) + 1


def step_frames(fps: float, seconds: float = SKATING_STEP_S) -> int:
    """The whole frames ``⌈seconds · fps⌉`` a step of ``seconds`` spans: a clip of ``F`` frames has ``F`` minus
    that many steps."""
    return int(np.ceil(seconds * fps - 1e-9))


def ahead(values: np.ndarray, step: float) -> np.ndarray:
    """Values ``step`` frames later.

    Parameters
    ----------
    values : numpy.ndarray, shape (F, ...)
        Per frame.
    step : float
        Frames (> 0, possibly fractional: linear between the two frames around it).

    Returns
    -------
    numpy.ndarray, shape (F − ⌈step⌉, ...)
        ``values`` at frames ``k + step``, ``k = 0 .. F − ⌈step⌉ − 1``.
    """
    whole = int(np.floor(step + 1e-9))
    part = step - whole
    count = max(len(values) - int(np.ceil(step - 1e-9)), 0)
    if part < 1e-9:
        return values[whole : whole + count]
    return (1.0 - part) * values[whole : whole + count] + part * values[whole + 1 : whole + 1 + count]


def step_speeds(ground: np.ndarray, fps: float, seconds: float = SKATING_STEP_S) -> np.ndarray:
    """Horizontal speeds over steps of ``seconds``.

    Parameters
    ----------
    ground : numpy.ndarray, shape (F, P, 2)
        Ground-plane tracks of ``P`` points, any length unit.
    fps : float
        Frames per second.
    seconds : float
        The step: the displacement from frame ``k`` to ``k + seconds · fps``, over ``seconds``.

    Returns
    -------
    numpy.ndarray, shape (F − ⌈seconds · fps⌉, P)
        Units of ``ground`` per second.
    """
    later = ahead(ground, seconds * fps)
    return np.linalg.norm(later - ground[: len(later)], axis=-1) / seconds


def skating_steps(clearance: np.ndarray, ground: np.ndarray, fps: float, *, average: bool = True,
                  step: float = SKATING_STEP_S) -> np.ndarray:
    """Per step and point, whether the point skates (module docstring).

    Parameters
    ----------
    clearance : numpy.ndarray, shape (F, P)
        Height of each point above its resting level, body heights.
    ground : numpy.ndarray, shape (F, P, 2)
        Ground-plane positions, body heights.
    fps : float
        Frames per second.
    average : bool
        Also require the moving average of the speed over :data:`SKATING_WINDOW_S` to exceed the limit (GMD's
        definition); False gives the instantaneous reading.
    step : float
        Seconds over which a speed is a displacement (:data:`SKATING_STEP_S`; ``1 / fps`` for one-frame
        differences).

    Returns
    -------
    numpy.ndarray, shape (F − ⌈step · fps⌉, P)
        Bool: step ``k`` runs from frame ``k`` to ``k + step · fps``.
    """
    height, limit = SKATING_HEIGHT_M / REFERENCE_HEIGHT_M, SKATE_SPEED_M_S / REFERENCE_HEIGHT_M
    speed = step_speeds(ground, fps, step)
    low = (ahead(clearance, step * fps) < height) & (clearance[: len(speed)] < height)
    fast = speed > limit
    if average and len(speed):
        fast &= running_mean(speed, window_frames(fps, SKATING_WINDOW_S)) > limit
    return low & fast


def skating_ratio(steps: np.ndarray) -> float:
    """The share of steps in which some point skates.

    Parameters
    ----------
    steps : numpy.ndarray, shape (S, P)
        Bool, :func:`skating_steps` (or a selection of its rows).

    Returns
    -------
    float
        In ``[0, 1]``; 0 without steps.
    """
    return float(steps.any(axis=1).mean()) if len(steps) else 0.0
