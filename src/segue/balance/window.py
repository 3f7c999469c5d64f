"""Balancing a window of frames (paper §2): key frames, balance poses, displacement maps, in passes that are kept
only where they make the balance better (``docs/method.md`` §6 states the method with its measurements).

Each pass
---------
1. **Key frames** (:mod:`segue.balance.keys`): where the balance target — the COM's ground projection, or the
   ZMP — lies farthest outside the support polygon (:mod:`segue.balance.support`) or nearest its edge, plus
   the frames the user names (first pass). The COM target acts only on quasi-static frames
   (:func:`segue.balance.acceptance.quasi_static`): walking and kicking leave the COM outside the stance foot
   by design, and the ZMP target covers them. Frames with no support (flight) are skipped with a reason, and
   no key lies closer than ``edge_seconds`` to a held end of the window.
2. **Balance poses** at the key frames (:func:`segue.balance.pose.balance_pose`), with the support feet held.
3. **Displacement**: the offsets between balance poses and current poses at the key frames (log-map vectors
   in each joint's local frame, translation vectors) become hierarchical B-spline displacement maps
   (:mod:`segue.balance.displacement`) over the window, zero at its ends inside the clip (an end of the clip
   is left free), added to every frame of the window. A cubic B-spline level of knot spacing ``h`` has a jerk
   of about ``z / h³`` for an offset ``z``, so the map's finest knot spacing is kept at no less than half the
   smallest distance between neighbouring key frames and held window ends (:func:`segue.balance.keys.key_spacing`):
   finer levels only fit what lies between keys. The key offsets are then met only approximately; the
   acceptance measures what the map does.
4. **Support feet**: put back where they were by the leg IK (:func:`segue.balance.feet.restore_support_feet`).
   Where the smooth displacement between key frames would still slide a support foot by more than
   ``max_foot_slide`` body heights, the key frames near it are dropped (their poses kept) and the map is fitted
   again.
5. **Acceptance** (:mod:`segue.balance.acceptance`): the map is tried at the ``scales`` 1, ½, ¼, … (a line
   search along the step the key poses ask for), and the best scale that passes is kept; if none passes, the
   motion is left as it was, with a warning naming what each scale would have made worse. Jerk and the other
   target are compared with the input of :func:`balance_window`, not with the last pass, so passes cannot add
   up past the tolerances.

Up to ``passes`` times the whole step runs again on the motion the last accepted pass left, with the support
feet held where the input had them, until a pass is not accepted: a second pass finds what the first left
outside between its keys, or what its scaled-down step did not reach. After the last one every supporting
ankle of the window is compared with its place in the input; the supported frames where it is more than
``foot_exact`` body heights away (the displaced hips cannot reach it) are listed in
:attr:`segue.balance.report.BalanceReport.loose_feet`, with a warning.

With ``target='zmp'`` a balance pose moves the COM so that the frame's ZMP, taken as the COM projection plus its
current dynamic offset ``p − c``, enters the polygon. That offset is not fixed: the displacement itself
accelerates the COM, and by the cart-table model a COM shift ``Δc`` spread over a bump of width ``T`` moves the
ZMP by about ``Δc · (1 + (c_h / g)(2π / T)²)``, a multiple of the static shift for keys a few tenths of a second
apart. The scale search and the passes handle the coupling by measurement: every pass re-measures the ZMP,
accelerations included, before the next key poses are solved. Where the ZMP leaves the polygon for reasons no
nearby pose changes, no pass is accepted and the motion is kept.

Thresholds are fields of :class:`segue.balance.settings.BalanceSettings`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..character.character import Character
from ..feet.detection import sole_contacts
from ..kinematics.forward import WorldPose
from ..model.checks import expect_instance
from ..model.contacts import Contacts
from ..model.intervals import intervals
from ..model.motion import Motion, expect_motion
from .acceptance import balance_targets, outside_integral, quasi_static, refusal, window_balance, window_jerk
from .displacement import DisplacementMap, apply_rotation_offsets, fit_displacement, rotation_offsets
from .feet import loose_feet, restore_support_feet_from, sliding_frames
from .keys import key_spacing, select_key_frames
from .pose import BalanceModel, BalanceResult, balance_model, solve_balance_pose
from .report import BalancePass, BalanceReport, BalanceWarning
from .settings import BalanceSettings, check_target
from .support import SupportPoint, SupportPolygons, as_contacts, signed_distance, support_polygons


@dataclass(frozen=True, eq=False)
class _Window:
    """What stays fixed over the passes of :func:`balance_window` (frames are absolute): the input and its world
    transforms, its contacts and support polygons, the window ``[start, stop]`` (``frames`` as a slice), the
    frames ``first..last`` keys may lie on, the held ends, the target, and the key gaps in frames."""

    source: Motion
    source_pose: WorldPose
    contacts: Contacts
    polygons: SupportPolygons
    support_points: list[SupportPoint]
    start: int
    stop: int
    first: int
    last: int
    held: tuple[bool, bool]
    target: str
    min_gap: int
    max_gap: int

    @property
    def frames(self) -> slice:
        return slice(self.start, self.stop + 1)


@dataclass(frozen=True, eq=False)
class _Candidate:
    """A displaced motion that passed the acceptance: its balance, map, scale and the key frames dropped."""

    motion: Motion
    after: dict
    displacement: DisplacementMap
    scale: float
    dropped: list[int]


def balance_window(
    motion: Motion,
    contacts: Contacts | np.ndarray,
    start: int = 0,
    stop: int | None = None,
    *,
    model: BalanceModel | None = None,
    character: Character | None = None,
    support_points: list[SupportPoint] = (),
    key_frames=(),
    target: str = "com",
    held: tuple[bool, bool] | None = None,
    settings: BalanceSettings = BalanceSettings(),
    **options,
) -> BalanceReport:
    """Balance the frames ``[start, stop]`` of a motion (paper §2, module docstring).

    Parameters
    ----------
    motion : Motion
        The motion (``F`` frames).
    contacts : Contacts or array_like
        Foot contacts (or a bool array ``(F, 4)``, columns :data:`segue.model.contacts.CONTACT_POINTS`); they
        give the support polygons and the feet held at key frames.
    start, stop : int
        The window, both included (``stop`` defaults to the last frame). The displacement is zero at an end
        inside the clip, so the window joins the rest with C2 continuity, and no key frame lies within
        ``edge_seconds`` of it; an end that is the clip's own is free.
    model : BalanceModel, optional
        The balance model (:func:`segue.balance.pose.balance_model` of the motion when None).
    character : Character, optional
        The skeleton's character, to build the model from when ``model`` is None.
    support_points : list of SupportPoint
        User-given support points (hands on a table, a seat).
    key_frames : sequence of int
        Frames to balance in addition to the automatic ones (in the first pass).
    target : str
        ``'com'`` (static balance, on the quasi-static frames only) or ``'zmp'`` (dynamic balance).
    held : tuple of bool, optional
        Whether the displacement is held at zero at ``start`` and at ``stop`` (default: at an end inside the
        clip); in-betweening holds both, its target frame being a clip's last one.
    settings : BalanceSettings
        Passes, scales, acceptance, key frames, foot guard, and the settings of one pose.
    **options
        Fields of :class:`BalanceSettings`, :class:`PoseSettings` or :class:`SolverSettings` that override
        ``settings`` (``max_keys``, ``term``, ``margin``, ``weights``, ``tolerance``, ``min_gap``, ``max_gap``,
        ``plant``, ``passes``, …).

    Returns
    -------
    BalanceReport
        The balanced motion and what was done.
    """
    frames = motion.num_frames
    stop = frames - 1 if stop is None else stop
    if not 0 <= start < stop < frames:
        raise ValueError(f"window [{start}, {stop}]: expected 0 <= start < stop <= {frames - 1}")
    check_target(target)
    settings = settings.with_options(**options)
    contacts = as_contacts(contacts, frames)
    model = balance_model(motion, character=character) if model is None else model
    window = _window(motion, contacts, model, start, stop, held, list(support_points), target, settings)
    wanted, skipped = _asked_keys(window, key_frames)
    before = window_balance(motion, contacts, model, window.support_points, window.frames, settings)
    before_jerk = window_jerk(motion, window.frames, model.scene)
    current, after, accepted, notes, alerts, limited = _passes(model, window, wanted, before, before_jerk, settings)
    loose = loose_feet(model.character, window.source_pose, WorldPose.of(current), contacts, window.frames,
                       settings.foot_exact)
    if loose:
        alerts.append(_loose_warning(loose, start, stop, frames))
    for alert in alerts:
        warnings.warn(alert, BalanceWarning, stacklevel=2)
    keys = np.concatenate([p.key_frames for p in accepted]) if accepted else np.zeros(0, dtype=np.intp)
    results = tuple(r for p in accepted for r in p.results)
    jerk = window_jerk(current, window.frames, model.scene)
    return BalanceReport(current, start, stop, target, keys, results, tuple(skipped + notes), tuple(accepted),
                         model.free_joints, before, after, before_jerk, jerk, loose,
                         {name: sorted(set(frames)) for name, frames in limited.items()})


def _window(
    motion: Motion,
    contacts: Contacts,
    model: BalanceModel,
    start: int,
    stop: int,
    held: tuple[bool, bool] | None,
    support_points: list[SupportPoint],
    target: str,
    settings: BalanceSettings,
) -> _Window:
    """The :class:`_Window` of ``[start, stop]``: the displacement is held at zero at a window end inside the
    clip (a seam) unless ``held`` says otherwise; it needs some time to get there, so no key lies closer to a
    held end than ``edge_seconds``."""
    polygons = support_polygons(motion, contacts, support_points=support_points, character=model.character)
    held = (start > 0, stop < motion.num_frames - 1) if held is None else tuple(held)
    edge = max(2, int(round(settings.edge_seconds * motion.fps)))
    return _Window(motion, WorldPose.of(motion), contacts, polygons, support_points, start, stop,
                   start + edge * held[0], stop - edge * held[1], held, target,
                   max(1, int(round(settings.min_gap * motion.fps))), max(1, int(round(settings.max_gap * motion.fps))))


def _asked_keys(window: _Window, key_frames) -> tuple[list[int], list[tuple[int, str]]]:
    """The key frames asked for that can be balanced, and ``(frame, reason)`` notes of the frames without support
    and of the asked frames that cannot."""
    first, last, start, stop = window.first, window.last, window.start, window.stop
    notes: list[tuple[int, str]] = []
    flight = np.flatnonzero(~window.polygons.supported[window.frames]) + start
    if len(flight):
        notes.append((int(flight[0]), f"{len(flight)} frames of the window have no support (flight): not balanced"))
    wanted = []
    for frame in key_frames:
        frame = int(frame)
        if not first <= frame <= last:
            reason = (f"frame {frame} is outside the frames {first}..{last} that the window [{start}, {stop}] "
                      "lets change")
            notes.append((frame, reason))
        elif not window.polygons.supported[frame]:
            notes.append((frame, f"frame {frame} has no support (flight)"))
        else:
            wanted.append(frame)
    return wanted, notes


def _passes(
    model: BalanceModel, window: _Window, wanted: list[int], before: dict, before_jerk: float, settings: BalanceSettings
) -> tuple[Motion, dict, list[BalancePass], list[tuple[int, str]], list[str], dict]:
    """Up to ``settings.passes`` passes, each on the motion the last accepted one left, until one is not
    accepted: the motion, its balance, the accepted passes, ``(frame, reason)`` notes, the warnings to give and
    ``{channel: key frames}`` where joint limits stopped a key pose."""
    target, min_gain = window.target, settings.min_gain
    current, stats, accepted, notes, alerts, limited = window.source, before, [], [], [], {}
    for number in range(1, settings.passes + 1):
        label = "" if number == 1 else f" (pass {number})"
        keys, com, goal, found = _pass_keys(current, model, window, settings, wanted if number == 1 else ())
        results, infeasible = _key_poses(current, model, window, keys, goal - com, settings)
        for frame, result in zip(keys, results):
            for name in result.limits:
                limited.setdefault(name, []).append(int(frame))
        notes += [(frame, reason + label) for frame, reason in found + infeasible]
        alerts += [f"frame {frame}: {reason}; the pose is left as it was" for frame, reason in infeasible]
        offsets = _key_offsets(current, model, keys, results)
        if not np.any(offsets):
            break
        best, refusals = _best_scale(current, model, window, keys, offsets, before, before_jerk, stats, settings)
        required = (1.0 - min_gain) * outside_integral(stats[target])
        if best is None or not outside_integral(best.after[target]) < required:
            why = "; ".join(refusals) if best is None else f"the best scale gains less than {min_gain:.0%}"
            if number == 1:
                alerts.append(f"frames {window.start}..{window.stop}: no displacement makes the {target.upper()} "
                              f"balance better without making the motion worse ({why}); the motion is left as it was")
            reason = (f"no scale of the displacement makes the {target.upper()} balance better by {min_gain:.0%} "
                      f"without making the motion worse ({why})")
            notes.append((window.start, f"{reason}: not applied{label}"))
            break
        dropped = "dropped: the displacement around it would slide a support foot" + label
        notes += [(frame, dropped) for frame in best.dropped]
        accepted.append(BalancePass(keys, tuple(results), best.displacement, best.scale, best.after))
        current, stats = best.motion, best.after
    return current, stats, accepted, notes, alerts, limited


def _pass_keys(
    motion: Motion, model: BalanceModel, window: _Window, settings: BalanceSettings, wanted
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[tuple[int, str]]]:
    """One pass's key frames ``(K,)`` on ``motion``, the COM projection and the target ``(F, 2)``, and
    ``(frame, reason)`` notes of what is not balanced. The support polygons are the source's (its feet are
    put back where they were)."""
    scene, margin = model.scene, settings.pose.margin
    com, goal = balance_targets(motion, model, window.target, settings=settings.zmp)
    distance = signed_distance(window.polygons, goal)[0] / scene.height
    notes: list[tuple[int, str]] = []
    eligible = np.ones(motion.num_frames, dtype=bool)
    if window.target == "com":
        eligible, speed, offset = quasi_static(motion, model, settings)
        moving = np.flatnonzero(~eligible[window.frames] & (distance[window.frames] > -margin)) + window.start
        if len(moving):
            reason = (
                f"{len(moving)} frames near or outside the support polygon move too fast for static balance (COM "
                f"faster than {settings.static_speed:g} body heights/s, or ZMP farther than "
                f"{settings.static_zmp_offset:g} from it; up to {speed[moving].max():.2g} and "
                f"{offset[moving].max():.2g}): not balanced for the COM (the ZMP target covers them)"
            )
            notes.append((int(moving[0]), reason))
    keys = set(select_key_frames(np.where(eligible, distance, np.nan), window.first, window.last,
                                 max_keys=settings.max_keys, margin=margin, min_gap=window.min_gap,
                                 max_gap=window.max_gap).tolist())
    for frame in wanted:
        if eligible[frame]:
            keys.add(frame)
        else:
            reason = (f"frame {frame} moves too fast for static balance (COM {speed[frame]:.2g} body heights/s, "
                      f"ZMP {offset[frame]:.2g} from it)")
            notes.append((frame, reason))
    return np.array(sorted(keys), dtype=np.intp), com, goal, notes


def _key_poses(
    motion: Motion, model: BalanceModel, window: _Window, keys: np.ndarray, target_offsets: np.ndarray,
    settings: BalanceSettings,
) -> tuple[list[BalanceResult], list[tuple[int, str]]]:
    """The balance poses of ``motion`` at ``keys``, the target being the COM plus ``target_offsets (F, 2)``, with the
    ``(frame, reason)`` of the infeasible ones."""
    feet = window.contacts.feet
    results, infeasible = [], []
    for frame in keys:
        result = solve_balance_pose(model, motion.rotations[frame], motion.translations[frame],
                                    window.polygons.polygon(frame), feet[frame], target_offsets[frame],
                                    settings.pose)
        if not result.accepted and result.reason.startswith("infeasible"):
            infeasible.append((int(frame), result.reason))
        results.append(result)
    return results, infeasible


def _key_offsets(motion: Motion, model: BalanceModel, keys: np.ndarray, results: list) -> np.ndarray:
    """Displacement channels ``(K, 3 · joints + 3)`` from the poses of ``motion`` at ``keys`` to the results'
    (zero for a pose left as it was: no change, not rounding)."""
    joints, tj = model.free_joints, model.dofs.translation_joint
    if not len(keys):
        return np.zeros((0, 3 * len(joints) + 3))
    turns = rotation_offsets(motion.rotations[keys][:, joints], np.stack([r.rotations[joints] for r in results]))
    moves = np.stack([r.translations[tj] for r in results]) - motion.translations[keys, tj]
    offsets = np.concatenate((turns.reshape(len(keys), -1), moves), axis=1)
    offsets[[not r.accepted for r in results]] = 0.0
    return offsets


def _best_scale(
    motion: Motion,
    model: BalanceModel,
    window: _Window,
    keys: np.ndarray,
    offsets: np.ndarray,
    before: dict,
    before_jerk: float,
    last: dict,
    settings: BalanceSettings,
) -> tuple[_Candidate | None, list[str]]:
    """The displacement through ``offsets (K, C)`` at ``keys`` at the best of the ``scales`` that passes the
    acceptance (None when none does), with what each refused scale would have made worse."""
    target = window.target
    best, refusals = None, []
    for scale in settings.scales:
        displaced = _displaced(motion, model, window, keys, scale * offsets, settings)
        if displaced is None:
            refusals.append(f"at scale {scale:g} the displacement would slide a support foot")
            continue
        balanced, displacement, dropped = displaced
        measured = window_balance(balanced, window.contacts, model, window.support_points, window.frames, settings)
        jerk = window_jerk(balanced, window.frames, model.scene)
        why = refusal(measured, jerk, before, before_jerk, last, target, settings)
        if why:
            refusals.append(f"at scale {scale:g} {why}")
            continue
        if best is not None and outside_integral(measured[target]) >= outside_integral(best.after[target]):
            break  # smaller scales only get worse from here
        best = _Candidate(balanced, measured, displacement, scale, dropped)
    return best, refusals


def _displaced(
    motion: Motion, model: BalanceModel, window: _Window, keys: np.ndarray, offsets: np.ndarray,
    settings: BalanceSettings,
) -> tuple[Motion, DisplacementMap, list[int]] | None:
    """``motion`` plus the displacement map through ``offsets`` at ``keys``, support feet put back where they
    are in the source: ``(motion, map, dropped key frames)``, or None when the feet would slide whatever keys
    are dropped. Keys whose displacement would slide a support foot by more than ``max_foot_slide`` (where the
    leg IK cannot bring it back) are dropped and the map fitted again, up to ``foot_guard_tries`` times."""
    scene, joints, tj = model.scene, model.free_joints, model.dofs.translation_joint
    offsets = offsets.copy()
    tolerances = np.concatenate((np.full(3 * len(joints), settings.tolerance),
                                 np.full(3, settings.tolerance * scene.height)))
    dropped: list[int] = []
    for _ in range(settings.foot_guard_tries):
        if not np.any(offsets):
            return None
        spacing = key_spacing(keys[np.any(offsets != 0.0, axis=1)], window.start, window.stop, window.held)
        displacement = fit_displacement(keys, offsets, window.start, window.stop, tolerances, held=window.held,
                                        min_spacing=0.5 * spacing)
        balanced = apply_displacement(motion, displacement, joints, tj)
        if settings.plant:
            balanced = restore_support_feet_from(window.source, window.source_pose, balanced, window.contacts,
                                                 model.character, window.start, window.stop, window.held,
                                                 settings.reach_margin, settings.drop_seconds, settings.drop_seconds)
        after = WorldPose.of(balanced).points
        sliding = sliding_frames(window.source_pose.points, after, window.contacts, model.body_map)
        slid = np.flatnonzero(sliding > settings.max_foot_slide * scene.height)
        if not len(slid):
            return balanced, displacement, dropped
        moved = np.any(offsets != 0.0, axis=1)
        near = (np.min(np.abs(keys[:, None] - slid[None, :]), axis=1) <= window.max_gap) & moved
        dropped += keys[near].tolist()
        offsets[near] = 0.0
    return None


def _loose_warning(loose: tuple, start: int, stop: int, frames: int) -> str:
    """The warning about the supported frames where a support foot is off its place."""
    mask = np.zeros(frames, dtype=bool)
    mask[[frame for frame, _, _ in loose]] = True
    runs = ", ".join(f"{a}-{b - 1}" if b - a > 1 else f"{a}" for a, b in intervals(mask))
    worst = max(distance for _, _, distance in loose)
    return (f"frames {start}..{stop}: on {int(mask.sum())} supported frames ({runs}) a support foot is out "
            f"of the leg's reach and off its place by up to {worst:.2g} body heights")


def apply_displacement(
    motion: Motion, displacement: DisplacementMap, joints: np.ndarray, translation_joint: int
) -> Motion:
    """Add a displacement map to a motion over the map's window.

    Parameters
    ----------
    motion : Motion
        The motion.
    displacement : DisplacementMap
        The map: 3 rotation channels per joint of ``joints`` (log-map offsets in the joint's local frame,
        radians), then 3 translation channels (file units).
    joints : ndarray, shape (n,)
        The joints the rotation channels belong to, in order.
    translation_joint : int
        The joint whose translation the last 3 channels move.

    Returns
    -------
    Motion
        ``q · exp(d)`` for the rotations of ``joints``, ``t + d`` for the translation joint's translation.
    """
    frames = np.arange(displacement.start, displacement.stop + 1)
    values = displacement(frames)
    rotations = motion.rotations.copy()
    translations = motion.translations.copy()
    count = len(joints)
    rotations[frames[:, None], joints[None, :]] = apply_rotation_offsets(
        motion.rotations[frames][:, joints], values[:, : 3 * count].reshape(len(frames), count, 3)
    )
    translations[frames, translation_joint] += values[:, 3 * count :]
    return motion.with_arrays(rotations=rotations, translations=translations)


def balance(
    motion: Motion,
    contacts: Contacts | np.ndarray | None = None,
    *,
    frames: slice | None = None,
    settings: BalanceSettings = BalanceSettings(),
    **options,
) -> Motion:
    """A motion with a window of frames balanced (:func:`balance_window`).

    Parameters
    ----------
    motion : Motion
        The motion.
    contacts : Contacts or array_like, optional
        Heel and toe contacts (or a bool array ``(F, 4)``); the sole parts' contacts detected from the data when
        None (:func:`segue.feet.detection.sole_contacts`).
    frames : slice, optional
        The window, stop excluded as in ``--frames A:B``; every frame when None.
    settings : BalanceSettings
        Passes, scales, acceptance, key frames, foot guard, and the settings of one pose.
    **options
        The other keyword arguments of :func:`balance_window` (``target``, ``support_points``, ``key_frames``,
        ``model``, ``character``, …) and fields of the settings that override ``settings``.

    Returns
    -------
    Motion
        The balanced motion (every frame).
    """
    expect_motion(motion)
    expect_instance(frames, (slice, type(None)), "frames", "slice(A, B) of the motion's frames, or None for all")
    if contacts is None:
        contacts = sole_contacts(motion, character=options.get("character"))
    start, stop, step = (frames or slice(None)).indices(motion.num_frames)
    if step != 1:
        raise ValueError("the balance window must be contiguous (no step)")
    return balance_window(motion, contacts, start, stop - 1, settings=settings, **options).motion
