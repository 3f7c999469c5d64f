"""Animations of one or more motions side by side, written as GIF or MP4 (H.264).

Each motion gets a panel (left to right) with the same camera and scale. Motions play on one clock, the
first motion's: at its frame ``k`` motion ``i`` shows frame ``round(k · fps_i / fps_0)``, and a shorter one
holds its last pose (:func:`~segue.render.drawing.timeline`). When the root travels far along screen right
(more than :data:`FOLLOW_FRACTION` body heights) the panels follow it, smoothed over about a second, so a
long walk stays large on screen; otherwise the whole motion is framed once. An optional trail (onion skin)
shows earlier poses fading behind the current one.

Both writers run offline: GIF through Pillow (one palette for all frames, chosen from a few of them, rather
than a palette per frame), MP4 through imageio and the ffmpeg binary that the imageio-ffmpeg wheel ships. Frames are drawn one at a time with matplotlib on an Agg canvas by moving the
artists, not by rebuilding the figure.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from typing import TYPE_CHECKING, Callable, Iterator, Sequence

import numpy as np

from ..character.scene import Scene
from ..io.files import atomic_write
from ..kinematics.smoothing import running_mean
from .camera import make_camera
from .drawing import (
    MARGIN_FRACTION,
    PALETTE,
    Motions,
    OverlaysArg,
    PoseArtist,
    bounds,
    draw_floor,
    fit_panels,
    label,
    line_width,
    make_subjects,
    new_figure,
    new_panel,
    pixels,
    timeline,
)

if TYPE_CHECKING:
    from PIL import Image

FORMATS = (".gif", ".mp4")
#: default size of one panel, pixels (even, as H.264 needs).
PANEL_SIZE = (640, 480)
#: frame rate the default frame step aims at.
TARGET_FPS = 30.0
#: follow the root when it travels more than this many body heights along screen right.
FOLLOW_FRACTION = 1.0
#: poses in a trail and the seconds between them.
TRAIL_POSES = 5
TRAIL_SECONDS = 0.12

#: colours of the GIF palette, and frames sampled to choose them.
GIF_COLOURS = 96
GIF_PALETTE_SAMPLES = 6

Progress = Callable[[int, int], None]


def _clock_steps(count: int, frames: slice | Sequence[int] | None, first) -> np.ndarray:
    """The steps ``(T,)`` of a clock of ``count`` steps that ``frames`` selects (default: a step bringing the
    first subject's rate near :data:`TARGET_FPS`)."""
    if frames is None:
        frames = slice(None, None, max(1, int(round(first.motion.fps / TARGET_FPS))))
    steps = np.arange(count)[frames] if isinstance(frames, slice) else np.asarray(frames, dtype=np.intp)
    if steps.size == 0 or steps.min() < 0 or steps.max() >= count:
        raise ValueError(f"frames must select some of the frames 0 to {count - 1} (of {first.name})")
    return steps


class Animation:
    """An animation of motions side by side, drawn one time step at a time.

    Attributes
    ----------
    subjects : list of Subject
        The motions drawn (:class:`~segue.render.drawing.Subject`), one panel each, left to right.
    camera : Camera
        The camera of every panel.
    frames : list of np.ndarray, shape (T,)
        Per subject, the frame shown at each time step.
    fps : float
        Time steps per second of the output.
    axes : list
        One axes per subject; after :meth:`image` ``(t)`` their limits and transforms are those of step ``t``.
    follow : bool
        Whether the panels follow the root.
    """

    def __init__(
        self,
        motions: Motions,
        *,
        frames: slice | Sequence[int] | None = None,
        view: str = "side",
        size: tuple[int, int] | None = None,
        overlays: OverlaysArg = None,
        scene: Scene | None = None,
        trail: bool = False,
        follow: bool | None = None,
        fps: float | None = None,
        labels: bool = True,
    ):
        """Prepare the panels.

        Parameters
        ----------
        motions : Motion, sequence of Motion or mapping of str to Motion
            The motions, one panel each (names label the panels).
        frames : slice or sequence of int, optional
            Steps of the first motion's clock to play (a slice or indices; the clock runs on past its end
            while a longer motion plays); default every frame, with a step that brings the rate near
            :data:`TARGET_FPS`.
        view : str
            ``side`` or ``three-quarter`` (:mod:`segue.render.camera`).
        size : tuple of int, optional
            ``(width, height)`` of the whole image in pixels; default :data:`PANEL_SIZE` per panel.
        overlays : Overlays, sequence or mapping, optional
            COM, support polygons, contacts (one :class:`~segue.render.overlays.Overlays` per motion).
        scene : Scene, optional
            Overrides the inferred scene of every motion.
        trail : bool
            Draw earlier poses fading behind the current one.
        follow : bool, optional
            Follow the root (default: when it travels far, see the module docstring).
        fps : float, optional
            Output frame rate; default the first motion's rate divided by the frame step.
        labels : bool
            Write each motion's name in its panel.

        Raises
        ------
        ValueError
            When ``frames`` selects no step of the clock.
        """
        self.subjects = make_subjects(motions, overlays, scene)
        first = self.subjects[0]
        self.camera = make_camera(first.scene, first.points[:, first.root], view)
        clock = timeline(self.subjects)
        steps = _clock_steps(len(clock), frames, first)
        self.frames = list(clock[steps].T)
        step = float(np.median(np.diff(steps))) if len(steps) > 1 else 1.0
        self.fps = fps or first.motion.fps / max(step, 1.0)
        count = len(self.subjects)
        self.size = size or (PANEL_SIZE[0] * count, PANEL_SIZE[1])
        self.figure, self.canvas = new_figure(self.size)
        panel = (self.size[0] / count, self.size[1])
        self._trail_step = max(1, int(round(TRAIL_SECONDS * first.motion.fps)))
        self.axes, self._artists = [], []
        boxes, screens = zip(*(self._add_panel(index, panel, trail, labels) for index in range(count)))
        margin = MARGIN_FRACTION * first.scene.height
        travel = max(np.ptp(screen[:, s.root, 0]) for screen, s in zip(screens, self.subjects))
        self.follow = travel > FOLLOW_FRACTION * first.scene.height if follow is None else follow
        if self.follow:
            self._limits = self._following_limits(list(screens), panel, margin)
        else:
            still = fit_panels(list(boxes), panel, margin)
            self._limits = [[limits] * len(steps) for limits in still]

    def _add_panel(self, index: int, panel: tuple[float, float], trail: bool, labels: bool):
        """Draw subject ``index``'s panel (its pose artists, trail, floor and label); returns the screen box
        ``(4,)`` of everything it shows and its points' screen coordinates ``(T, P, 2)``."""
        count, subject, chosen = len(self.subjects), self.subjects[index], self.frames[index]
        width = line_width(panel[1])
        axes = new_panel(self.figure, (index / count, 0.0, 1.0 / count, 1.0))
        colour = PALETTE[index % len(PALETTE)]
        artists = [PoseArtist(axes, subject, self.camera, colour, width, zorder=10.0)]
        if trail:
            artists += [
                PoseArtist(axes, subject, self.camera, colour, width * 0.8, zorder=2.0 + k) for k in range(TRAIL_POSES)
            ]
        self._artists.append(artists)
        draw_floor(axes, subject.scene, self.camera, subject.points[chosen].reshape(-1, 3))
        if labels:
            label(axes, subject.name, max(8.0, panel[1] / 30))
        self.axes.append(axes)
        box = bounds(np.concatenate([artists[0].screen_points(f) for f in np.unique(chosen)]))
        return box, self.camera.project(subject.points[chosen])

    def _following_limits(self, screens: list[np.ndarray], panel: tuple[float, float], margin: float) -> list[list]:
        """Per panel and step, limits that follow the root's screen position, smoothed over about a second."""
        relative_boxes, centres = [], []
        for screen, subject in zip(screens, self.subjects):
            root = running_mean(screen[:, subject.root], max(1, int(round(self.fps))), ends="nearest")
            box = bounds(screen - root[:, None])
            relative_boxes.append(box + np.array([-1.0, 1.0, 0.0, 0.0]) * 4 * margin)
            centres.append(root)
        window = fit_panels(relative_boxes, panel, margin)
        return [
            [((x + x0, x + x1), (y + y0, y + y1)) for x, y in centre]
            for centre, ((x0, x1), (y0, y1)) in zip(centres, window)
        ]

    def __len__(self) -> int:
        return len(self.frames[0])

    def image(self, step: int) -> np.ndarray:
        """RGB pixels ``(H, W, 3)`` of time step ``step``."""
        for axes, artists, chosen, limits in zip(self.axes, self._artists, self.frames, self._limits):
            frame = int(chosen[step])
            artists[0].show(frame)
            for k, artist in enumerate(artists[1:]):
                earlier = frame - (len(artists) - 1 - k) * self._trail_step
                artist.show(max(earlier, 0), alpha=0.12 + 0.4 * k / max(len(artists) - 2, 1))
            (x0, x1), (y0, y1) = limits[step]
            axes.set_xlim(x0, x1)
            axes.set_ylim(y0, y1)
        return pixels(self.canvas)

    def images(self, progress: Progress | None = None) -> Iterator[np.ndarray]:
        """Every time step's pixels in order; ``progress(done, total)`` is called after each."""
        for step in range(len(self)):
            yield self.image(step)
            if progress:
                progress(step + 1, len(self))

    def _palette(self) -> Image.Image:
        """One GIF palette for every frame, from a few frames spread over the animation (quick to apply)."""
        from PIL import Image

        samples = np.unique(np.linspace(0, len(self) - 1, min(len(self), GIF_PALETTE_SAMPLES)).astype(int))
        return Image.fromarray(np.concatenate([self.image(int(k)) for k in samples])).quantize(
            colors=GIF_COLOURS, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE
        )

    def save(
        self, path: str | os.PathLike, inputs: Sequence[str | os.PathLike] = (), progress: Progress | None = None
    ) -> None:
        """Write the animation as a ``.gif`` or ``.mp4`` file, atomically.

        Parameters
        ----------
        path : str or os.PathLike
            The file; its suffix chooses the format (:data:`FORMATS`).
        inputs : sequence of path
            Files that must not be overwritten.
        progress : callable, optional
            ``progress(done, total)`` after each time step drawn.

        Raises
        ------
        ValueError
            For another suffix, or an MP4 of odd width or height (H.264 needs even ones).
        """
        suffix = os.path.splitext(str(path))[1].lower()
        if suffix not in FORMATS:
            raise ValueError(f"{path}: an animation is written as {' or '.join(FORMATS)}")
        width, height = self.size
        if suffix == ".mp4" and (width % 2 or height % 2):
            raise ValueError(f"{path}: MP4 (H.264) needs an even width and height, got {width}x{height}")
        if suffix == ".gif":
            self._save_gif(path, inputs, progress)
        else:
            self._save_mp4(path, inputs, progress)

    def _save_gif(self, path: str | os.PathLike, inputs: Sequence[str | os.PathLike], progress: Progress | None) -> None:
        from PIL import Image

        frames = [
            Image.fromarray(image).quantize(palette=palette, dither=Image.Dither.NONE)
            for palette in [self._palette()]
            for image in self.images(progress)
        ]
        with atomic_write(path, "wb", inputs=inputs) as handle:
            frames[0].save(
                handle, format="GIF", save_all=True, append_images=frames[1:], duration=1000.0 / self.fps, loop=0
            )

    def _save_mp4(self, path: str | os.PathLike, inputs: Sequence[str | os.PathLike], progress: Progress | None) -> None:
        import imageio.v2 as iio2

        # ffmpeg writes to a path of its own; the finished file is then copied in atomically.
        with tempfile.TemporaryDirectory(prefix="segue-") as folder:
            encoded = os.path.join(folder, "animation.mp4")
            with iio2.get_writer(
                encoded,
                format="FFMPEG",
                mode="I",
                fps=self.fps,
                codec="libx264",
                quality=7,
                pixelformat="yuv420p",
                macro_block_size=1,
                ffmpeg_log_level="error",
            ) as writer:
                for image in self.images(progress):
                    writer.append_data(image)
            with open(encoded, "rb") as source, atomic_write(path, "wb", inputs=inputs) as handle:
                shutil.copyfileobj(source, handle)
