"""The tunable values of transitions and in-betweening, as frozen dataclasses with today's values as defaults.

Lengths are in body heights ``H`` (:attr:`segue.character.scene.Scene.height`; 1 H is 170 cm for a 1.7 m person),
times in seconds, speeds in body heights per second. A caller changes a value with :func:`dataclasses.replace`,
e.g. ``replace(Settings(), support=replace(SupportSettings(), step_s=0.15))``, and passes the result as
``settings=`` to :func:`segue.synthesis.transition.transition`, :func:`segue.synthesis.inbetween.inbetween` or
:func:`segue.synthesis.inbetween.match_inbetween`.

What the synthesis does (its methods and defaults: :data:`segue.synthesis.checks.METHODS`,
:data:`segue.synthesis.transition.DEFAULT_METHOD`, …) are constants, not settings. The lower layers' settings are
their own (:mod:`segue.feet.settings`, :mod:`segue.balance.settings`), passed on as :attr:`Settings.contacts`,
:attr:`Settings.planting` and :attr:`Settings.balance`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

from ..balance.settings import BalanceSettings
from ..feet.settings import ContactSettings, LiftSettings, PlantSettings


@dataclass(frozen=True)
class SupportSettings:
    """How the support feet of the new frames are planned and held (``docs/transitions.md``, *Support feet*).

    Attributes
    ----------
    seam_rest_speed : float
        Ankle ground speed (H/s) above which a source foot is moving at a seam rather than resting (the exit
        speed of :func:`segue.feet.detection.detect_contacts`): no plant within a blend of such a seam.
    glide_speed : float
        A detected plant over a whole gap with the foot apart at the two seams glides between them if that is
        slower than this (H/s; 5 cm/s at 1.7 m); else it splits in two with a step between, or, where the gap
        is too short for a step with blends (three blends), it makes a quick step (:attr:`step_s`).
    step_s : float
        Seconds a quick step takes to carry the foot from one seam's pose to the other's (clipped to the gap).
    step_lift : float
        How high a step lifts the ankle, as a share of the distance it carries the foot ...
    step_lift_max : float
        ... but no more than this (H; 4.25 cm at 1.7 m): a shuffle, not a stride (LaFAN1's L2P counts a foot
        held high against the truth's as much as a foot put far off) ...
    step_rise : float
        ... reaching that height over this share of the step, and coming down over the same at its end ...
    step_hold : float
        ... and moving along the ground only after this share of the step, stopping this share before its end.
    slide_lift : float
        A swing of the new frames slides over the floor if the blend never lifts the ankle higher than this
        above the straight path between the plants (H; 3.4 cm at 1.7 m, the contact height of
        :func:`segue.feet.detection.detect_contacts`) ...
    slide_min : float
        ... while carrying it farther than this (H; 1.7 cm at 1.7 m): it then becomes a step ...
    swing_s : float
        ... lasting at least this (seconds), its frames taken from the plants on either side where it needs more.
    plant_reach : float
        A detected plant lets go of the foot where its pose lies farther from the hip than this share of the
        leg's length and than the unconstrained ankle (plus :attr:`plant_shift` at the last seam): the foot
        steps rather than drag the body.
    plant_shift : float
        How far beyond that the pose of a plant reaching the last seam may lie and still be held (H; 1.7 cm at
        1.7 m), the body shifted towards it by :func:`segue.feet.planting.plant_feet` where the leg cannot
        reach: the blend's hips trail a seam's straight standing leg (an idle's) by a centimetre or so in the
        frames before it.
    max_plant_splits : int
        How many times a detected plant out of reach is split into two plants with a step between (each split
        halves it; 6 splits cut a plant into up to 64 steps).
    plant_drift : float
        A plant reaching a seam is cut where the new frames' foot lies farther than this from its seam pose
        (H; 8.5 cm at 1.7 m): the sources put the foot elsewhere there, so it steps.
    seam_contact_s : float
        Seconds a side's contact state at a seam goes on into a gap where the side has no frames of its own
        (beyond it the state is unknown and detection on the new frames stands in).
    contact_evidence : float
        Contact evidence (a blend weight, :class:`segue.synthesis.carried.CarriedContacts`) at which a foot of
        the new frames is in contact.
    release_in_air : bool
        Where a support-foot plant ends, make up its correction across the swing as the new frames' foot lifts
        and moves (the cleanup's rule: :func:`segue.feet.planting.swing_clock`), never as a low fast slide;
        False fades it over the blend in plain time.
    lift_low_feet : bool
        Lift a foot of the new frames where it still moves fast low over the floor once the support feet are held
        and the body balanced (:func:`segue.synthesis.support.lift_gap_feet`) ...
    lift : LiftSettings
        ... in in-betweening this high, from this speed (:class:`segue.feet.settings.LiftSettings`) ...
    transition_lift : LiftSettings
        ... and in transitions, whose lift grows slower off a released plant (``release_seconds`` 0.2 s, not
        0.07 s): a transition from a standing clip starts its first step from a held foot, where the quick
        release turned the hips and knees twice as fast as the sources do (``tests/test_transition.py``'s pops),
        while in-betweening's walks need it to lift their toe-offs (``tests/test_lifting.py``).
    """

    seam_rest_speed: float = 0.3
    glide_speed: float = 0.03
    step_s: float = 0.1
    step_lift: float = 0.25
    step_lift_max: float = 0.025
    step_rise: float = 0.35
    step_hold: float = 0.15
    slide_lift: float = 0.02
    slide_min: float = 0.01
    swing_s: float = 0.3
    plant_reach: float = 0.99
    plant_shift: float = 0.01
    max_plant_splits: int = 6
    plant_drift: float = 0.05
    seam_contact_s: float = 0.25
    contact_evidence: float = 0.5
    release_in_air: bool = True
    lift_low_feet: bool = True
    lift: LiftSettings = field(default_factory=LiftSettings)
    transition_lift: LiftSettings = field(default_factory=lambda: LiftSettings(release_seconds=0.2))


@dataclass(frozen=True)
class StepSettings:
    """How the footsteps of a gap the body travels over are planned (:mod:`segue.synthesis.steps`,
    ``docs/transitions.md``, *Footsteps*).

    Attributes
    ----------
    cadence : float
        Steps per second at :attr:`walking_speed` where the seams show no step of their own.
    walking_speed : float
        Travel speed (H/s) below which the cadence falls as ``sqrt(v / walking_speed)``: a constant walk ratio
        (step length over cadence), slower walks shortening their steps as much as they slow them.
    duty : float
        The time a foot rests, in steps (above 1: both feet rest together for ``duty - 1`` steps).
    touchdown_lead : float
        How far ahead of the pelvis a foot touches down, in step lengths.
    half_width : float
        The feet's distance to the side of the pelvis's path (H) where the seams' double support does not
        show it.
    turn_lever : float
        Body heights of travel per radian the body turns (turning on the spot takes steps too).
    lift : tuple of float
        The swing's highest ankle lift above its resting level: ``lift[0] + lift[1] · stride`` (H, the stride
        the distance the foot travels) ...
    lift_share : float
        ... at most this share of the stride, and at least the highest lift the known frames show.
    bob : float
        The pelvis's vertical bob per step length (0 leaves the pelvis as the method made it).
    seam_taper : float
        Seconds over which the bob fades in and out at the seams.
    min_steps : float
        A gap where the cadence predicts fewer steps than this and the plan needs no touchdown is left to the
        support feet of the sources (it stands).
    same_plant : float
        Two seams' plants of one foot are one plant if they lie within this distance (H); a body with both feet
        on such plants at both seams takes no steps (it stands, sits down, bows: the pelvis moves over the feet).
    shortest_swing : float
        Seconds a swing lasts at least (a step count asking for less is not taken).
    seam_clearance : float
        A seam where detection finds no foot in contact (a lone target frame) stands on its lower foot if that
        foot's heel or toe is nearer its resting level than this (H).
    flight_window : float
        Seconds next to a seam in which a known frame with no foot in contact (a flight: a run, a jump) makes
        the planner decline.
    run_speed : float
        Pelvis ground speed (H/s) at a seam above which the motion is a run: the planner declines.
    fastest_swing : float
        The mean ground speed (H/s) a swing may not exceed (:func:`segue.synthesis.steps.feasible`).
    reach : float
        How far (H, on the ground) the pelvis may be from a planned plant while the foot rests flat on it.
    seam_free : float
        Seconds next to a seam that a foot not resting flat there is left to the method's frames (it leaves
        or arrives at the seam's velocity, the planned path fading in after).
    body_shift : float
        The farthest (H) the legs may move the body to reach the planned feet; a plan needing more is left to the
        support feet of the sources (the body would sink or lurch to follow it).
    shortest : float
        Gaps shorter than this (seconds, seam to seam) are left to the support feet of the sources: too short
        for a step of their own.
    """

    cadence: float = 1.86
    walking_speed: float = 0.9
    duty: float = 1.08
    touchdown_lead: float = 0.4
    half_width: float = 0.025
    turn_lever: float = 0.25
    lift: tuple[float, float] = (0.045, 0.05)
    lift_share: float = 0.4
    bob: float = 0.025
    seam_taper: float = 0.3
    min_steps: float = 0.5
    same_plant: float = 0.05
    shortest_swing: float = 0.2
    seam_clearance: float = 0.05
    flight_window: float = 0.2
    run_speed: float = 1.3
    fastest_swing: float = 3.0
    reach: float = 0.35
    seam_free: float = 0.15
    body_shift: float = 0.05
    shortest: float = 0.3


@dataclass(frozen=True)
class BlendSettings:
    """How the gap-fill kernels blend from one seam into the other (:func:`segue.synthesis.seams.fill_gap`).

    Attributes
    ----------
    blend_time : float
        Seconds over which ``inertialize`` (and ``match``'s warp) decays a seam's velocity offset (capped at the
        gap's duration).
    halflife : float
        Half-life (seconds) of the seam velocity in the extrapolated tracks of ``crossfade``.
    seam_frames : int
        Frames per side used to estimate a seam velocity (3: second-order one-sided differences; 2: first order).
    """

    blend_time: float = 0.3
    halflife: float = 0.15
    seam_frames: int = 3


@dataclass(frozen=True)
class CutSettings:
    """How a transition's cut and length are searched when not given (:func:`segue.synthesis.cut.find_cut`).

    Attributes
    ----------
    comfortable_acceleration : float
        Ground acceleration (H/s²) assumed to choose a transition's length from the root speeds.
    min_length_s, max_length_s : float
        Shortest and longest transition chosen automatically (seconds).
    window_s : float
        Half-width (seconds) of the pose window compared by the cut search ...
    window_samples : int
        ... and the number of frames sampled in it.
    grid_s : float
        Grid spacing (seconds) of the coarse cut search.
    """

    comfortable_acceleration: float = 2.0
    min_length_s: float = 0.25
    max_length_s: float = 1.5
    window_s: float = 0.1
    window_samples: int = 5
    grid_s: float = 0.1


@dataclass(frozen=True)
class MatchSettings:
    """How method ``match`` searches, weighs and blends library segments (:mod:`segue.synthesis.matching`).

    The field names are the keyword options :func:`segue.synthesis.inbetween.match_inbetween` and
    :meth:`segue.synthesis.matching.GapMatcher.for_inbetween` accept.

    Attributes
    ----------
    limit : float
        Distance of the best segment's poses from the seams' (H, :class:`segue.synthesis.matching.Match`) above
        which a gap falls back (0.15: 25 cm for a 1.7 m person).
    travel_limit : float
        Error of the best segment's root travel (H) above which a gap falls back (0.3: 50 cm for a 1.7 m
        person; bent that far, a segment would glide).
    shortest : float
        Gaps shorter than this (seconds, seam to seam) fall back: too short for a step, their motion is what
        the seams' velocities predict.
    neighbours : int
        Segments blended per gap (k nearest neighbours).
    guard : float
        Seconds around each gap of the clip itself that its library leaves out.
    stretch : tuple of float
        Segment lengths searched, as shares ``(low, high)`` of the gap's length.
    velocity_time : float
        Seconds by which velocities (H/s) are multiplied to compare them with positions.
    turn_lever : float
        Body heights per radian of heading change in the trajectory distance.
    twist_lever : float
        Body heights per unit of difference of the joints' orientation axes (0.1 for an axis turned by 6°).
    spin : float
        Radians of heading error a segment's full turn beyond the seams' shorter way costs as much as.
    foot_weight : float
        Weight of each of the four foot points (ankles and toes) relative to a joint in the pose distances.
    offset_time : float
        Seconds over which a seam's pose offset fades into the segment (the whole gap when it is shorter).
    sharpness : float
        The blend weighs each segment by its cost to the power ``-sharpness``.
    exhaustive_frames : int
        Libraries of fewer frames are searched exhaustively (one array operation over every candidate is
        quicker there); larger ones through their frame index, with the same result
        (:func:`segue.synthesis.matching.search`).
    index_dimensions : int
        Principal axes of the frame index (:class:`segue.synthesis.frame_index.FrameIndex`).
    index_frames : int
        Frames nearest each seam the indexed search starts from, four times more each time that does not prove
        its result the exhaustive search's ...
    index_frames_max : int
        ... up to this many: the search then keeps the best it found (``docs/benchmarks.md`` shows how often
        that is the exhaustive search's result on large libraries).
    """

    limit: float = 0.15
    travel_limit: float = 0.3
    shortest: float = 0.3
    neighbours: int = 8
    guard: float = 1.0
    stretch: tuple[float, float] = (0.8, 1.25)
    velocity_time: float = 0.1
    turn_lever: float = 0.5
    twist_lever: float = 1.0
    spin: float = math.pi
    foot_weight: float = 3.0
    offset_time: float = 1.0
    sharpness: float = 2.0
    exhaustive_frames: int = 50_000
    index_dimensions: int = 12
    index_frames: int = 256
    index_frames_max: int = 16_384


@dataclass(frozen=True)
class Settings:
    """All the settings of transitions and in-betweening, one group per concept.

    Attributes
    ----------
    support : SupportSettings
        Planning and holding the support feet.
    steps : StepSettings
        Planning the footsteps of a gap the body travels over (``steps=True``, the default).
    blend : BlendSettings
        The gap-fill kernels.
    cut : CutSettings
        The cut search of transitions.
    match : MatchSettings
        Method ``match``.
    contacts : ContactSettings
        Detecting the sources' and the new frames' foot contacts (:mod:`segue.feet.settings`).
    planting : PlantSettings
        Holding the support feet by the limb IK; its ``blend_seconds`` is how fast their corrections fade in
        and out.
    balance : BalanceSettings
        Balancing the new frames (``balance=True``; :mod:`segue.balance.settings`).
    """

    support: SupportSettings = field(default_factory=SupportSettings)
    steps: StepSettings = field(default_factory=StepSettings)
    blend: BlendSettings = field(default_factory=BlendSettings)
    cut: CutSettings = field(default_factory=CutSettings)
    match: MatchSettings = field(default_factory=MatchSettings)
    contacts: ContactSettings = field(default_factory=ContactSettings)
    planting: PlantSettings = field(default_factory=PlantSettings)
    balance: BalanceSettings = field(default_factory=BalanceSettings)

    def with_options(self, blend_time: float | None = None, halflife: float | None = None, **match) -> Settings:
        """These settings with keyword options applied, as the entry points take them.

        Parameters
        ----------
        blend_time, halflife : float, optional
            :class:`BlendSettings` fields (seconds); None keeps the value.
        **match
            :class:`MatchSettings` fields by name (``limit``, ``travel_limit``, ``shortest``, ``neighbours``,
            ``guard``, …).

        Returns
        -------
        Settings
            A new instance (these are left unchanged).
        """
        unknown = sorted(set(match) - {f.name for f in fields(MatchSettings)})
        if unknown:
            raise TypeError(f"unexpected option(s) {', '.join(map(repr, unknown))}: expected the fields of "
                            "MatchSettings, blend_time or halflife")
        blend = {name: value for name, value in (("blend_time", blend_time), ("halflife", halflife))
                 if value is not None}
        return replace(self, blend=replace(self.blend, **blend), match=replace(self.match, **match))
