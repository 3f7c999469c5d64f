"""Reports of edits: what ``--report DIR`` writes for ``segue transition``, ``inbetween``, ``balance`` and
``cleanup``.

:func:`write_edit_report` puts the result of an edit beside what it started from (the input clip; for a
transition, the method's blend without support feet and balance) on the self-contained page of
:func:`segue.render.write_report`:

* the settings of the run;
* the metrics of both (:func:`segue.metrics.measure.measure`), measured with the same contacts, seams and support
  points, and the heights of both from the floor and resting levels of the clip the edit started from (not a
  transition's blend), so that the differences are the edit's;
* plots over time (seconds): the **COM and ZMP margin** — minus the signed distance to the support polygon,
  in body heights, positive inside (:func:`segue.metrics.measure.balance_signals`) — with the edited windows shaded
  and the seams and key frames marked; the **foot heights** with the contacts shaded
  (:func:`segue.render.foot_height_plot`); **joint curves around the seams** of the result: for the hips,
  knees and the first spine joint, the angle in degrees of each frame's local rotation from its rotation at the start of
  the plotted span (a pop at a seam shows as a step); and per balance window the **displacement map per
  level** (:meth:`segue.balance.displacement.DisplacementMap.level_values`): the largest joint rotation offset in
  degrees and the root translation offset in body heights that each level adds;
* strips of both (side and three-quarter views) and the player, with the COM, its ground projection, the
  support polygon and the contacts drawn.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..balance.window import BalanceReport
from ..character.bodymap import BodyMap
from ..character.character import Character, character_of
from ..character.scene import Scene
from ..metrics.measure import BalanceSignals, Clip, balance_signals, measure, prepare
from ..model.contacts import Contacts
from ..model.motion import Motion
from ..model.rotation import quat_angle
from ..render import Overlays, Plot, foot_height_plot, spans_from_mask, write_report

if TYPE_CHECKING:
    from ..synthesis.inbetween import InbetweenResult
    from ..synthesis.transition import TransitionResult

#: seconds shown on each side of an edited window in the joint curves and the strips.
PAD_SECONDS = 0.5


#: poses in each strip.
STRIP_POSES = 8
#: the note of a transition's report that shows the blend beside the result.
TRANSITION_NOTES = ("blend: the method's new frames alone, without support feet and balance; result: with them "
                    "(the output). Both are measured with the contacts the result used.")


def write_edit_report(
    directory: str | os.PathLike,
    title: str,
    motions: Mapping[str, Motion],
    contacts: Contacts,
    *,
    body: BodyMap | None = None,
    scene: Scene | None = None,
    seams: Sequence[int] = (),
    windows: Sequence[tuple[int, int]] = (),
    balance: Sequence[BalanceReport] = (),
    support_points: Sequence = (),
    settings: Mapping | None = None,
    notes: str | None = None,
    inputs: Sequence[str | os.PathLike] = (),
    progress: Callable[[int, int], None] | None = None,
    character: Character | None = None,
    from_source: bool = True,
) -> Path:
    """Write the report of an edit into a folder (see the module docstring).

    Parameters
    ----------
    directory, title : str or os.PathLike, str
        The output folder and the page title.
    motions : mapping of str to Motion
        ``{name: Motion}``, what the edit started from first and its result last (one motion: the result
        alone); all of ``F`` frames, the frame count of ``contacts``.
    contacts : Contacts
        The contacts every motion is measured and drawn with.
    body, scene : BodyMap, Scene, optional
        Body map and scene (found from the last motion when None); or give ``character``.
    seams : sequence of int
        Seam frames (each the first frame after a cut) for the seam metrics and marks.
    windows : sequence of (int, int)
        The edited frames ``(first, last)``, inclusive: shaded in the plots, framing the joint curves and the
        strips.
    balance : sequence of BalanceReport
        The balance reports of the edit (key frames marked, displacement maps plotted).
    support_points : sequence of SupportPoint
        Extra support points (:class:`segue.balance.support.SupportPoint`) of the polygons.
    settings, notes, inputs, progress
        As :func:`segue.render.write_report`.
    character : Character, optional
        The skeleton's character (body map and scene), built once by the caller.
    from_source : bool
        Measure the heights of every motion from the first's floor and resting levels
        (:func:`segue.metrics.measure.prepare`, ``reference``): the motions are edits of the first. False where
        the first is not what the others were made from as a clip is (a transition's blend).

    Returns
    -------
    Path
        The page, ``directory / "index.html"``.
    """
    names = list(motions)
    result = motions[names[-1]]
    character = character_of(result, character, body, scene)
    source = motions[names[0]] if from_source else None
    clips = {name: prepare(motion, contacts=contacts, seams=seams, character=character, support_points=support_points,
                           reference=None if motion is source else source) for name, motion in motions.items()}
    metrics = {name: measure(clip) for name, clip in clips.items()}
    signals = {name: balance_signals(clip) for name, clip in clips.items()}
    return write_report(
        directory,
        title,
        dict(motions),
        settings=settings,
        metrics_before=metrics[names[0]] if len(names) > 1 else None,
        metrics_after=metrics[names[-1]],
        plots=edit_plots(names[-1], clips[names[-1]], signals, windows, balance),
        overlays={name: clip_overlays(clips[name], signals[name]) for name in names},
        strip_frames=strip_frames(result, windows),
        notes=notes,
        inputs=inputs,
        progress=progress,
    )


def edit_plots(name: str, result: Clip, signals: Mapping[str, BalanceSignals],
               windows: Sequence[tuple[int, int]] = (), balance: Sequence[BalanceReport] = ()) -> list[Plot]:
    """The plots of an edit's report: the COM and ZMP margins of every motion, the result's foot heights with
    its contacts, its joint curves around each window and the displacement maps of each balance report.

    Parameters
    ----------
    name : str
        The result's name.
    result : Clip
        The measured result (its seams are marked).
    signals : mapping of str to BalanceSignals
        ``{name: BalanceSignals}`` of every motion of the report.
    windows : sequence of (int, int)
        The edited frames ``(first, last)``, inclusive.
    balance : sequence of BalanceReport
        The edit's balance reports.
    """
    fps, contacts = result.motion.fps, result.contacts
    keys = sorted({int(k) for report in balance for k in report.key_frames})
    plots = [margin_plot(signals, fps, windows, result.seams, keys)]
    spans = {f"{foot} foot contact": mask for foot, mask in (("left", contacts.left), ("right", contacts.right))
             if mask.any()}
    plots.append(foot_height_plot(name, result.motion, spans, character=result.character))
    body = result.character.body("the joint curves")
    plots += [joint_plot(result.motion, body, window, result.seams) for window in windows]
    for report in balance:
        plots += displacement_plots(report, fps, result.scene.height)
    return plots


def gap_seams(gaps: Sequence[tuple[int, int]]) -> list[int]:
    """The seam frames of gaps filled between their bounds ``(A, B)``: ``A + 1`` and ``B``, each the first frame
    after a cut, sorted."""
    return sorted({frame for a, b in gaps for frame in (a + 1, b)})


def write_transition_report(
    directory: str | os.PathLike,
    title: str,
    result: TransitionResult,
    **options,
) -> Path:
    """The report of a transition: the method's blend beside the result (the result alone when the blend is
    the result), measured with the result's contacts, the seams and the new frames marked.

    Parameters
    ----------
    directory : str or os.PathLike
        The output folder.
    title : str
        The page title.
    result : TransitionResult
        What :func:`segue.synthesis.transition.transition` returned.
    **options
        ``support_points``, ``settings``, ``inputs``, ``progress``: as :func:`write_edit_report`.

    Returns
    -------
    Path
        The page, ``directory / "index.html"``.
    """
    motions = {"result": result.motion}
    if result.blend is not result.motion:
        motions = {"blend": result.blend, "result": result.motion}
    return write_edit_report(directory, title, motions, result.contacts, seams=gap_seams([result.seams]),
                             windows=[result.seams], balance=[result.balance] if result.balance else [],
                             from_source=False,
                             notes=TRANSITION_NOTES if len(motions) > 1 else None, **options)


def write_inbetween_report(
    directory: str | os.PathLike,
    title: str,
    source: Motion,
    result: InbetweenResult,
    **options,
) -> Path:
    """The report of an in-betweening: the source beside the result, the gaps shaded and their seams marked.

    Parameters
    ----------
    directory, title : str or os.PathLike, str
        The output folder and the page title.
    source : Motion
        The motion whose gaps were filled.
    result : InbetweenResult
        What :func:`segue.synthesis.inbetween.inbetween_result` returned for it.
    **options
        ``support_points``, ``settings``, ``inputs``, ``progress``: as :func:`write_edit_report`.

    Returns
    -------
    Path
        The page, ``directory / "index.html"``.
    """
    return write_edit_report(directory, title, {"original": source, "result": result.motion}, result.contacts,
                             seams=gap_seams(result.gaps), windows=list(result.gaps), balance=result.balance,
                             **options)


def clip_overlays(clip: Clip, signals: BalanceSignals) -> Overlays:
    """What to draw on a measured clip: its COM ``(F, 3)``, support polygons and contacts ``(F, 4)`` (world
    frame, file units).

    Parameters
    ----------
    clip : Clip
        The measured clip (:func:`segue.metrics.measure.prepare`).
    signals : BalanceSignals
        Its :func:`segue.metrics.measure.balance_signals`.
    """
    return Overlays(com=signals.com, support=signals.polygons.world(clip.scene), contacts=clip.contacts.array,
                    contact_points=clip.character.contact_points)


def _padded(motion: Motion, window: tuple[int, int]) -> range:
    """The frames of ``window`` and :data:`PAD_SECONDS` around it, within the motion."""
    pad = round(PAD_SECONDS * motion.fps)
    return range(max(0, window[0] - pad), min(motion.num_frames, window[1] + pad + 1))


def strip_frames(motion: Motion, windows: Sequence[tuple[int, int]]) -> np.ndarray | None:
    """The frames of an edit's strips: :data:`STRIP_POSES` evenly over the first window and
    :data:`PAD_SECONDS` around it.

    Parameters
    ----------
    motion : Motion
        The result of the edit.
    windows : sequence of (int, int)
        The edited frames ``(first, last)``, inclusive.

    Returns
    -------
    np.ndarray, shape (N,) or None
        Frame indices; None without a window (the strips then spread over the whole clip).
    """
    if not windows:
        return None
    frames = _padded(motion, windows[0])
    return np.unique(np.linspace(frames.start, frames.stop - 1, STRIP_POSES).round().astype(np.intp))


def margin_plot(signals: Mapping, fps: float, windows=(), seams=(), keys=()) -> Plot:
    """COM and ZMP margin to the support polygon over time, per motion (body heights, positive inside).

    Parameters
    ----------
    signals : mapping of str to BalanceSignals
        ``{name: BalanceSignals}`` of motions of ``F`` frames.
    fps : float
        Frames per second (the x axis is in seconds).
    windows : sequence of (int, int)
        Edited frames ``(first, last)``, inclusive, shaded.
    seams, keys : sequence of int
        Seam frames and key frames, marked.
    """
    count = len(next(iter(signals.values())).com)
    seconds = np.arange(count) / fps
    series = {f"{name} {what.upper()}": -signal.distance[what] for name, signal in signals.items()
              for what in ("com", "zmp")}
    edited = np.zeros(count, dtype=bool)
    for first, last in windows:
        edited[first : last + 1] = True
    marks = {}
    if seams:
        marks["seam"] = [s / fps for s in seams]
    if keys:
        marks["key frame"] = [k / fps for k in keys]
    return Plot(
        "COM and ZMP margin to the support polygon (negative: outside; gaps: no support)",
        series,
        x=seconds,
        xlabel="time (s)",
        ylabel="margin (body heights)",
        spans={"edited": spans_from_mask(edited, seconds)} if edited.any() else {},
        marks=marks,
        levels={"edge": 0.0},
    )


def joint_plot(motion: Motion, body: BodyMap, window: tuple[int, int], seams=()) -> Plot:
    """Joint curves around an edited window: for the hips, knees and first spine joint, the angle (degrees) of
    the local rotation from its value at the first plotted frame, over time (seconds).

    Parameters
    ----------
    motion : Motion
        The result of the edit.
    body : BodyMap
        Its body map (the joints plotted).
    window : (int, int)
        The edited frames ``(first, last)``, inclusive; :data:`PAD_SECONDS` around them are plotted too.
    seams : sequence of int
        Seam frames, marked where they fall in the plot.
    """
    frames = _padded(motion, window)
    joints = [body.left_leg.upper, body.right_leg.upper, body.left_leg.middle, body.right_leg.middle]
    joints += list(body.spine[:1])
    rotations = motion.rotations[frames.start : frames.stop][:, joints]
    angles = np.degrees(quat_angle(rotations, rotations[:1]))
    series = {motion.skeleton.names[joint]: angles[:, k] for k, joint in enumerate(joints)}
    inside = [s / motion.fps for s in seams if frames.start <= s < frames.stop]
    return Plot(
        f"Joint curves around frames {window[0]}–{window[1]} (angle from the first frame shown)",
        series,
        x=np.asarray(frames) / motion.fps,
        xlabel="time (s)",
        ylabel="angle (degrees)",
        spans={"edited": [(window[0] / motion.fps, window[1] / motion.fps)]},
        marks={"seam": inside} if inside else {},
    )


def displacement_plots(report: BalanceReport, fps: float, height: float) -> list[Plot]:
    """The displacement map of a balance window per level: the largest joint rotation offset (degrees) and
    the root translation offset (body heights) each level adds, and their sum.

    Parameters
    ----------
    report : BalanceReport
        What :func:`segue.balance.window.balance_window` did.
    fps : float
        Frames per second (the x axis is in seconds).
    height : float
        Body height ``H``, file units.

    Returns
    -------
    list of Plot
        Two plots (rotations, translations); none when nothing moved.
    """
    displacement = report.displacement
    if displacement is None:
        return []
    frames = np.arange(displacement.start, displacement.stop + 1)
    levels = displacement.level_values(frames)
    count = len(report.joints)
    rotation = np.linalg.norm(levels[..., : 3 * count].reshape(len(levels), len(frames), count, 3), axis=-1)
    translation = np.linalg.norm(levels[..., 3 * count :], axis=-1) / height
    total = displacement(frames)
    seconds = frames / fps
    marks = {"key frame": [k / fps for k in report.key_frames]}
    window = f"frames {report.start}–{report.stop}"
    rotations = {f"level {k}": np.degrees(rotation[k].max(axis=1)) for k in range(len(levels))}
    total_rotation = np.linalg.norm(total[:, : 3 * count].reshape(len(frames), count, 3), axis=-1)
    rotations["sum"] = np.degrees(total_rotation.max(axis=1))
    translations = {f"level {k}": translation[k] for k in range(len(levels))}
    translations["sum"] = np.linalg.norm(total[:, 3 * count :], axis=-1) / height
    return [
        Plot(f"Balance displacement per level, {window}: largest joint rotation", rotations, x=seconds,
             xlabel="time (s)", ylabel="rotation offset (degrees)", marks=marks),
        Plot(f"Balance displacement per level, {window}: root translation", translations, x=seconds,
             xlabel="time (s)", ylabel="translation offset (body heights)", marks=marks),
    ]
