"""The tunable values of the metrics report, in one frozen dataclass passed to :func:`segue.metrics.measure`.

Definitions stay constants (:mod:`segue.metrics.skating`: ``SKATE_SPEED_M_S`` and the other thresholds of
GMD's skating ratio); what a user may choose differently — how near the floor a foot must be to slide on it,
how deep below it counts, the perceptual floors of the seam ratios — lives here. Lengths are in body heights
``H`` (:attr:`segue.character.scene.Scene.height`), times in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..balance.settings import ZmpSettings
from ..feet.settings import SoleContactSettings


@dataclass(frozen=True)
class MeasureSettings:
    """How the metrics report measures; every default is segue 0.1's value.

    Attributes
    ----------
    resting_clearance : float
        Body heights above a contact point's resting level within which the point rests on the floor (8.5 mm
        at 1.7 m; the clearance below which the cleanup's plants hold a foot wholly): the foot skate of resting
        points counts slides, not a heel rolling off or a toe coming down while their contact lasts.
    floor_clearance : float
        Body heights above a foot point's resting level within which the foot lies on the floor (the floor
        slide); 0.02, the contact height of :func:`segue.feet.detection.detect_contacts`.
    penetration_tolerance : float
        Depth below the floor, body heights, beyond which a frame counts in the penetration share.
    seam_window : float
        Half-width, seconds, of the window around a seam whose typical velocity and acceleration changes the
        seam's jumps are compared with.
    seam_velocity_floor : float
        Perceptual floor of the velocity-jump ratio's denominator, body heights per second. A velocity step
        ``Δv`` moves the joints ``Δv·t`` away from where they were heading: over 0.1 s (about as long as a
        viewer needs to see a change of motion) 0.03 H/s makes 0.003 H (5 mm at 1.7 m), about the jitter
        of optical mocap and not visible on a whole body.
    seam_acceleration_floor : float
        The same for the acceleration-jump ratio, body heights per second squared: a step ``Δa`` moves the
        joints ``½·Δa·t²``, the same 5 mm in 0.1 s at 0.6 H/s². Both floors lie below the typical changes of
        walking, so they change only ratios measured against a body nearly at rest.
    balance_tolerances : tuple of float
        The balance section reports the shares of the supported frames whose COM and ZMP lie more than each
        of these outside the support polygon, body heights; the last, 3 % H, is the measure's accuracy on
        clean captures (``docs/balance.md``).
    support_reach : float
        The ZMP's second reading is against the support of the frames within this many seconds, the reach of
        its 4 Hz filter.
    zmp : ZmpSettings
        How the zero moment point is computed.
    sole_contacts : SoleContactSettings
        How the sole parts' contacts are detected (when no contacts are given).
    """

    resting_clearance: float = 0.005
    floor_clearance: float = 0.02
    penetration_tolerance: float = 1e-3
    seam_window: float = 0.5
    seam_velocity_floor: float = 0.03
    seam_acceleration_floor: float = 0.6
    balance_tolerances: tuple[float, ...] = (0.01, 0.02, 0.03)
    support_reach: float = 0.1
    zmp: ZmpSettings = ZmpSettings()
    sole_contacts: SoleContactSettings = SoleContactSettings()

    @property
    def balance_tolerance(self) -> float:
        """The validated tolerance, body heights: the last of :attr:`balance_tolerances` (3 % H), the measure's
        accuracy on clean captures; goals on the COM and the ZMP count the frames beyond it."""
        return self.balance_tolerances[-1]
