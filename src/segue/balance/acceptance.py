"""What a pass of balancing is judged by: the balance targets, the balance and the jerk of a window, and the
acceptance of a candidate.

A pass must make the balance better without making the motion worse. The result is measured as the input was
— the share of the window's supported frames whose target (COM or ZMP, the one balanced) lies outside the
support polygon, the mean distance outside over the supported frames (0 for a frame inside), and the
window's mean joint jerk — and a displacement is applied only if (:func:`refusal`, thresholds in
:class:`segue.balance.settings.BalanceSettings`)

* it makes neither balance measure of its target worse and lowers the mean distance by at least
  ``min_gain``;
* the window's mean jerk stays within ``jerk_tolerance`` of the input's, or within ``jerk_floor`` body heights
  per s³ of it on a window that stands nearly still (whose jerk is near zero): this refuses the maps that jerk
  the body back into place near a seam; or, where the caller knows the captured motion of the window (the
  truth) and gives its jerk as ``max_jerk``, no higher than that;
* the other target (the ZMP when balancing the COM, the COM when balancing the ZMP) lies, on average over the
  supported frames, no farther outside than ``cross_tolerance`` more than in the input, or ``cross_floor`` body
  heights more where that allows more (a ZMP inside everywhere must not refuse every pass for a millimetre).

Static balance (the COM projection inside the support polygon) is the right demand on a body at rest or
nearly so; a moving body is balanced when its ZMP is inside. So the COM target acts only on **quasi-static**
frames (:func:`quasi_static`).
"""

from __future__ import annotations

import numpy as np

from ..character.scene import Scene
from ..kinematics.com import motion_com
from ..kinematics.derivatives import joint_jerk, low_pass_derivatives
from ..kinematics.forward import world_positions
from ..model.contacts import Contacts
from ..model.motion import Motion
from .pose import BalanceModel
from .settings import BalanceSettings, ZmpSettings, check_target
from .support import SupportPoint, signed_distance, support_polygons
from .zmp import zmp


def outside_stats(distance: np.ndarray, supported: np.ndarray | None = None) -> dict:
    """How much of a window a target spends outside the support polygon.

    Parameters
    ----------
    distance : ndarray, shape (F,)
        Signed distances of the target to the polygons, body heights (NaN without support, or where the target
        is undefined: a ZMP without load).
    supported : ndarray, shape (F,), optional
        Bool: the frames with support (default: those with a distance).

    Returns
    -------
    dict
        ``frames``: supported frames with a distance; ``undefined``: supported frames without one;
        ``share_outside``: the share of ``frames`` whose target is outside; ``mean_outside``, ``max_outside``:
        the mean and largest distance outside over those frames, body heights.
    """
    measured = ~np.isnan(distance)
    supported = measured if supported is None else np.asarray(supported, dtype=bool)
    values = distance[measured]
    outside = values[values > 0]
    return {
        "frames": int(measured.sum()),
        "undefined": int((supported & ~measured).sum()),
        "share_outside": float(len(outside) / len(values)) if len(values) else 0.0,
        "mean_outside": float(outside.mean()) if len(outside) else 0.0,
        "max_outside": float(outside.max()) if len(outside) else 0.0,
    }


def outside_integral(stats: dict) -> float:
    """The mean over the supported frames of the distance outside (0 inside): share × mean over the frames
    outside.

    Parameters
    ----------
    stats : dict
        :func:`outside_stats` of a target.

    Returns
    -------
    float
        Body heights.
    """
    return stats["share_outside"] * stats["mean_outside"]


def balance_targets(
    motion: Motion, model: BalanceModel, target: str = "com", *, settings: ZmpSettings = ZmpSettings()
) -> tuple[np.ndarray, np.ndarray]:
    """The COM's ground projection and the balance target of every frame.

    Parameters
    ----------
    motion : Motion
        The motion (``F`` frames).
    model : BalanceModel
        Its balance model (body model and scene).
    target : str
        ``'com'`` or ``'zmp'``.
    settings : ZmpSettings
        The ZMP's derivatives.

    Returns
    -------
    com : ndarray, shape (F, 2)
        The COM's ground projection, file units.
    goal : ndarray, shape (F, 2)
        The balance target: the COM's projection, or the zero moment point (multibody, NaN where undefined), file
        units.
    """
    check_target(target)
    com = model.scene.ground(motion_com(motion, model.body))
    if target == "com":
        return com, com
    return com, zmp(motion, model.body, model.scene, settings=settings)


def quasi_static(
    motion: Motion, model: BalanceModel, settings: BalanceSettings = BalanceSettings()
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where static balance is a meaningful target (module docstring).

    Parameters
    ----------
    motion : Motion
        The motion (``F`` frames).
    model : BalanceModel
        Its balance model.
    settings : BalanceSettings
        ``static_speed``, ``static_zmp_offset`` and the ZMP's filter (``zmp``).

    Returns
    -------
    static : ndarray, shape (F,)
        Bool: the COM moves over the ground slower than ``static_speed`` and the ZMP lies within
        ``static_zmp_offset`` of the COM's projection (False where the ZMP is undefined).
    speed : ndarray, shape (F,)
        The COM's ground speed, body heights per second.
    offset : ndarray, shape (F,)
        The distance of the ZMP from the COM's projection, body heights.
    """
    scene, filtering = model.scene, settings.zmp
    com = motion_com(motion, model.body)
    velocity = low_pass_derivatives(com, motion.fps, filtering.cutoff, filtering.order)[1]
    speed = np.linalg.norm(scene.ground(velocity), axis=-1) / scene.height
    dynamic = zmp(motion, model.body, scene, settings=filtering)
    offset = np.linalg.norm(dynamic - scene.ground(com), axis=-1) / scene.height
    return (speed <= settings.static_speed) & (offset <= settings.static_zmp_offset), speed, offset


def window_balance(
    motion: Motion,
    contacts: Contacts,
    model: BalanceModel,
    support_points: list[SupportPoint],
    window: slice,
    settings: BalanceSettings = BalanceSettings(),
) -> dict:
    """The COM's and the ZMP's balance over a window, with the motion's own support polygons.

    Parameters
    ----------
    motion : Motion
        The motion.
    contacts : Contacts
        Its foot contacts.
    model : BalanceModel
        Its balance model.
    support_points : list of SupportPoint
        User-given support points.
    window : slice
        The frames measured.
    settings : BalanceSettings
        The ZMP's settings (``zmp``).

    Returns
    -------
    dict
        ``{"com": stats, "zmp": stats}``, each :func:`outside_stats` over the window (the ZMP's undefined frames
        counted apart).
    """
    scene = model.scene
    polygons = support_polygons(motion, contacts, support_points=support_points, frames=window,
                                character=model.character)
    com, dynamic = balance_targets(motion, model, "zmp", settings=settings.zmp)
    return {
        name: outside_stats(signed_distance(polygons, point[window])[0] / scene.height, polygons.supported)
        for name, point in (("com", com), ("zmp", dynamic))
    }


def window_jerk(motion: Motion, window: slice, scene: Scene) -> float:
    """Mean joint jerk over a window.

    The joint-averaged norm of the third difference of the joints' world positions, over the stencils (four
    frames each) that touch the window (the measure of :func:`segue.metrics.measure.jerk_section`).

    Parameters
    ----------
    motion : Motion
        The motion.
    window : slice
        The frames measured.
    scene : Scene
        Gives the body height.

    Returns
    -------
    float
        Body heights per s³ (0 for a window too short for a stencil).
    """
    joints = motion.skeleton.num_joints
    positions = world_positions(motion[max(0, window.start - 3) : window.stop + 3])[:, :joints]
    jerk = joint_jerk(positions, motion.fps)
    return float(jerk.mean()) / scene.height if jerk.size else 0.0


def _no_worse(new: dict, old: dict) -> bool:
    """Neither the share of frames outside nor the mean distance outside over the supported frames has grown
    (beyond rounding)."""
    return (new["share_outside"] <= old["share_outside"] + 1e-12
            and outside_integral(new) <= outside_integral(old) + 1e-12)


def refusal(
    measured: dict, jerk: float, before: dict, before_jerk: float, last: dict, target: str, settings: BalanceSettings
) -> str:
    """Why a candidate is refused (module docstring), or ``""`` when it is acceptable.

    Parameters
    ----------
    measured : dict
        The candidate's :func:`window_balance`.
    jerk : float
        The candidate's :func:`window_jerk`, body heights per s³.
    before : dict
        The input's :func:`window_balance`.
    before_jerk : float
        The input's :func:`window_jerk`.
    last : dict
        The :func:`window_balance` the last accepted pass left.
    target : str
        ``'com'`` or ``'zmp'``, the target balanced.
    settings : BalanceSettings
        The jerk and cross-target tolerances.

    Returns
    -------
    str
        What the candidate would make worse, or ``""``.
    """
    if not _no_worse(measured[target], last[target]):
        return f"the {target.upper()} balance would get worse"
    jerk_bound = max((1.0 + settings.jerk_tolerance) * before_jerk, before_jerk + settings.jerk_floor,
                     settings.max_jerk or 0.0)
    if jerk > jerk_bound:
        return (f"the mean jerk would rise from {before_jerk:.3g} to {jerk:.3g} body heights/s³ (at most "
                f"{jerk_bound:.3g})")
    other = "zmp" if target == "com" else "com"
    allowed = max((1.0 + settings.cross_tolerance) * outside_integral(before[other]),
                  outside_integral(before[other]) + settings.cross_floor)
    if outside_integral(measured[other]) > allowed:
        return (
            f"the {other.upper()} would lie {outside_integral(measured[other]):.3g} body heights outside on average "
            f"(input {outside_integral(before[other]):.3g}, at most {allowed:.3g})"
        )
    return ""
