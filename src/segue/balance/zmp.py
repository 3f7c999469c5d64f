"""The zero moment point of a motion, from its kinematics: the whole body's linear and angular momentum.

Gravity acts along ``−Scene.up`` with g in file units (``9.80665 / metres_per_unit``). The ground reaction
balances gravity and the rate of change of the body's momentum. With ``f_i = m_i (ẍ_i + g u)`` per segment of
the body model (:mod:`segue.character.segments`), ``F = Σ f_i`` and its moment about the origin
``S = Σ x_i × f_i + Σ L̇_i``, the point ``p`` of the floor about which the reaction has no horizontal moment is

    p = (u × S + floor · F) / (u · F)

(``u × (S − p × F) = 0`` with ``u · p = floor``; with z up it is ``p_x = [Σ m_i (z̈_i + g) x_i − Σ m_i ẍ_i z_i −
Σ L̇_y] / Σ m_i (z̈_i + g)``). ``L_i`` is segment ``i``'s angular momentum about its own COM. For a rigid segment
with second moment ``J`` in its joint's frame (:attr:`segue.kinematics.com.BodyModel.moments`) and world rotation
``R``, ``L = ε : (R J Ṙᵀ)`` (``ε`` the Levi-Civita symbol), so ``L̇ = ε : (R J R̈ᵀ)``: the familiar
``R (I ω̇ + ω × I ω)`` without extracting angular velocities, and exactly the angular momentum of point masses
``R d_k`` with ``Σ m_k d_k d_kᵀ = J``. The **cart-table** form (Kajita et al. 2003) keeps the COM alone:
``p = c − (c_h / g) c̈``.

Positions and rotation matrices are differentiated through a zero-phase Butterworth low-pass filter
(:func:`segue.kinematics.derivatives.low_pass_derivatives`; 4 Hz by default, the lowest cut-off that keeps every
captured free fall within 10 % of g, ``docs/balance.md``). Where the vertical load ``u · F`` is under
:attr:`~segue.balance.settings.ZmpSettings.min_load` body weights (a flight, and the frames next to one where the
filter smears the reaction's step: a horizontal force error ``δF`` moves the ZMP by ``h δF / F_z``) the ZMP is
undefined (NaN), and consumers count those frames apart.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..character.scene import Scene
from ..kinematics.com import BodyModel, segment_positions
from ..kinematics.derivatives import low_pass_derivatives
from ..kinematics.forward import WorldPose
from ..model.motion import Motion
from ..model.rotation import quat_to_matrix
from .settings import ZmpSettings

#: standard gravity, m/s².
GRAVITY = 9.80665
#: the ZMP's forms: the whole body (every segment's linear and angular momentum) or the COM alone.
METHODS = ("multibody", "cart-table")


def filter_reach(fps: float, settings: ZmpSettings = ZmpSettings()) -> int:
    """Frames on either side of a frame that its filtered ZMP reads: about the low-pass filter's memory (two
    periods of the cut-off) and the derivatives' stencil. A window measured with fewer real frames around it
    reads the filter's edge instead.

    Parameters
    ----------
    fps : float
        Frames per second.
    settings : ZmpSettings
        Its ``cutoff`` (Hz).
    """
    return 3 + int(np.ceil(2.0 * fps / settings.cutoff))


@dataclass(frozen=True, eq=False)
class ZmpResult:
    """The zero moment point of every frame, and what it was computed from.

    Attributes
    ----------
    zmp : numpy.ndarray, shape (F, 2)
        Ground-plane coordinates (:meth:`segue.character.scene.Scene.ground`), file units; NaN where undefined.
    com : numpy.ndarray, shape (F, 3)
        The whole-body COM of the smoothed segment positions, world, file units.
    load : numpy.ndarray, shape (F,)
        The ground reaction's vertical component over the body weight (1 standing still, 0 in free fall).
    """

    zmp: np.ndarray
    com: np.ndarray
    load: np.ndarray

    @property
    def defined(self) -> np.ndarray:
        """Frames with a ZMP ``(F,)``: the load at least ``min_load``."""
        return ~np.isnan(self.zmp[:, 0])


def whole_body_zmp(
    positions: np.ndarray,
    rotations: np.ndarray | None,
    mass: np.ndarray,
    moments: np.ndarray | None,
    fps: float,
    scene: Scene,
    settings: ZmpSettings = ZmpSettings(),
) -> ZmpResult:
    """The zero moment point of a body of rigid segments (module docstring).

    Parameters
    ----------
    positions : numpy.ndarray, shape (F, S, 3)
        Segment COMs, world, file units.
    rotations : numpy.ndarray, shape (F, S, 4), optional
        World rotations of the segments (their owning joints'), unit quaternions; not read without ``moments``.
    mass : numpy.ndarray, shape (S,)
        Segment masses (any unit).
    moments : numpy.ndarray, shape (S, 3, 3), optional
        Second moments in the segments' own frames (mass × file units²); None for point masses.
    fps : float
        Frames per second.
    scene : Scene
        Up axis, floor and units.
    settings : ZmpSettings
        The filter and the least load.

    Returns
    -------
    ZmpResult
    """
    up, gravity = scene.up, GRAVITY / scene.metres_per_unit
    x, _, acceleration = low_pass_derivatives(positions, fps, settings.cutoff, settings.order)
    force = mass[:, None] * (acceleration + gravity * up)
    total = force.sum(axis=1)
    moment = np.cross(x, force).sum(axis=1)
    if moments is not None and settings.inertia:
        rot, _, rot_acc = low_pass_derivatives(quat_to_matrix(rotations), fps, settings.cutoff, settings.order)
        # Σ R J R̈ᵀ over the segments; its antisymmetric part as a vector is Σ L̇.
        spin = np.einsum("fsbi,sij,fscj->fbc", rot, moments, rot_acc)
        moment += np.stack((spin[:, 1, 2] - spin[:, 2, 1], spin[:, 2, 0] - spin[:, 0, 2],
                            spin[:, 0, 1] - spin[:, 1, 0]), axis=-1)
    com = np.einsum("s,fsc->fc", mass / mass.sum(), x)
    return _result(np.cross(up, moment), total, com, float(mass.sum()) * gravity, scene, settings)


def cart_table_zmp(com: np.ndarray, fps: float, scene: Scene, settings: ZmpSettings = ZmpSettings()) -> ZmpResult:
    """The cart-table zero moment point ``p = c − (c_h / g) c̈`` of a COM path.

    Parameters
    ----------
    com : numpy.ndarray, shape (F, 3)
        The whole-body COM, world, file units.
    fps : float
        Frames per second.
    scene : Scene
        Up axis, floor and units.
    settings : ZmpSettings
        The filter and the least load.

    Returns
    -------
    ZmpResult
    """
    return whole_body_zmp(np.asarray(com, dtype=float)[:, None], None, np.ones(1), None, fps, scene, settings)


def _result(turning: np.ndarray, force: np.ndarray, com: np.ndarray, weight: float, scene: Scene,
            settings: ZmpSettings) -> ZmpResult:
    """The ZMP from ``u × S (F, 3)`` and the reaction ``F (F, 3)``, NaN where the load is under ``min_load``."""
    vertical = force @ scene.up
    load = vertical / weight
    defined = load >= settings.min_load
    point = (turning + scene.floor * force) / np.where(defined, vertical, 1.0)[:, None]
    ground = scene.ground(point)
    ground[~defined] = np.nan
    return ZmpResult(ground, com, load)


def pose_zmp(
    pose: WorldPose, fps: float, body: BodyModel, scene: Scene, method: str = "multibody",
    settings: ZmpSettings = ZmpSettings(),
) -> ZmpResult:
    """The zero moment point of frames whose world transforms are computed.

    Parameters
    ----------
    pose : WorldPose
        World transforms of the ``F`` frames.
    fps : float
        Frames per second.
    body : BodyModel
        Segment masses and second moments (:meth:`segue.character.Character.segments`).
    scene : Scene
        Up axis, floor and units.
    method : str
        ``'multibody'`` (every segment's linear and angular momentum) or ``'cart-table'`` (the COM alone).
    settings : ZmpSettings
        The filter, the least load and whether the segments' own spin counts.

    Returns
    -------
    ZmpResult
    """
    if method not in METHODS:
        raise ValueError(f"ZMP method {method!r}: expected 'multibody' or 'cart-table'")
    segments = segment_positions(body, pose.rotations, pose.positions)
    if method == "cart-table":
        return cart_table_zmp(np.einsum("s,fsc->fc", body.mass / body.total_mass, segments), fps, scene, settings)
    return whole_body_zmp(segments, pose.rotations[:, body.joint], body.mass, body.moments, fps, scene, settings)


def zmp(
    motion: Motion, body: BodyModel, scene: Scene, method: str = "multibody", *, settings: ZmpSettings = ZmpSettings()
) -> np.ndarray:
    """The zero moment point of every frame of a motion (module docstring).

    Parameters
    ----------
    motion : Motion
        The motion (``F`` frames).
    body : BodyModel
        Segment masses and second moments (:meth:`segue.character.Character.segments`).
    scene : Scene
        Up axis, floor and units.
    method : str
        ``'multibody'`` or ``'cart-table'``.
    settings : ZmpSettings
        The filter, the least load and whether the segments' own spin counts.

    Returns
    -------
    numpy.ndarray, shape (F, 2)
        Ground-plane coordinates, file units; NaN where the load is under ``settings.min_load``.
    """
    return pose_zmp(WorldPose.of(motion), motion.fps, body, scene, method, settings).zmp
