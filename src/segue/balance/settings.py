"""The tunable values of balancing, as frozen dataclasses with today's values as defaults, and the checks of the
balance target and term.

Lengths are in body heights ``H`` (:attr:`segue.character.scene.Scene.height`), times in seconds, angles in
radians unless a field says degrees. A caller changes a value with :func:`dataclasses.replace`::

    settings = replace(BalanceSettings(), jerk_tolerance=0.0)
    balance_window(motion, contacts, settings=settings)

:class:`BalanceSettings` holds what :func:`segue.balance.window.balance_window` uses (passes, scales,
acceptance, key frames, the foot guard) and nests :class:`PoseSettings` (one balance pose, with its
:class:`SolverSettings`) and :class:`ZmpSettings` (the zero moment point). The soles of the support polygons are
the character's (:attr:`segue.character.Character.sole`, :class:`segue.character.settings.SoleSettings`).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

from ..model.checks import expect_choice

#: the balance targets: the COM's ground projection (static balance) or the zero moment point (dynamic).
TARGETS = ("com", "zmp")
#: the balance terms of eq. 10: the distance outside the shrunk polygon, or the paper's sum of squared areas.
TERMS = ("distance", "area")
#: how the balance pose's gradient is computed.
GRADIENTS = ("analytic", "finite-differences")


def check_target(target: str) -> str:
    """Return a balance target after checking it.

    Parameters
    ----------
    target : str
        One of :data:`TARGETS`: ``'com'`` or ``'zmp'``.

    Returns
    -------
    str
        ``target``; ValueError naming it and the choices for any other value.
    """
    return expect_choice(target, TARGETS, "balance target")


def check_term(term: str) -> str:
    """:func:`check_target` for the balance term of eq. 10: ``term`` one of :data:`TERMS` (``'distance'``,
    ``'area'``)."""
    return expect_choice(term, TERMS, "balance term")


@dataclass(frozen=True)
class BalanceWeights:
    """Weights w1, w2, w3 of eq. 10 (lengths in body heights, angles in radians).

    The support weight holds the feet closely on small corrections (the leg IK then makes them exact): a
    stiffer support term makes the problem ill-conditioned for the quasi-Newton method for no visible gain
    (``docs/method.md`` §6.4 measures both). The drift grows with the correction; where it exceeds :attr:`PoseSettings.max_drift`, :func:`segue.balance.pose.balance_pose`
    solves again from its solution with the support weight :attr:`SolverSettings.support_stiffening` times
    larger.

    Attributes
    ----------
    balance : float
        w1, the balance term (squared body heights, or squared doubled areas in ``H⁴`` for ``'area'``).
    closeness : float
        w2, the squared change of the scaled variables (radians, body heights).
    support : float
        w3, the squared moves of the held support points (body heights).
    """

    balance: float = 1e3
    closeness: float = 1.0
    support: float = 3e2


@dataclass(frozen=True)
class SolverSettings:
    """How a balance pose is solved: Gauss–Newton steps, then scipy's L-BFGS-B (module docstring of
    :mod:`segue.balance.window`, *Balance pose*).

    Attributes
    ----------
    max_iterations : int
        L-BFGS-B iteration cap.
    gradient : str
        ``'analytic'`` (the COM and point Jacobians) or ``'finite-differences'`` (forward differences of the
        residuals for the Gauss–Newton steps, scipy's two-point differences of the objective in L-BFGS-B, one
        evaluation per variable each time: for checking and comparison).
    lbfgs_memory : int
        L-BFGS-B memory, pairs of correction vectors: the support term makes the problem stiff, and a longer
        memory than scipy's default of 10 needs fewer evaluations.
    lbfgs_ftol : float
        L-BFGS-B relative tolerance on the objective (dimensionless).
    gauss_newton_steps : int
        Gauss–Newton steps that warm-start L-BFGS-B, each kept only if it lowers the objective: the objective
        is a sum of squares nearly linear in the pose, so a few steps land near the optimum.
    support_stiffening : float
        When a pose moves a held support point by more than :attr:`PoseSettings.max_drift`, it is solved
        again from there with the support weight (w3) this many times larger (a penalty continuation).
    support_stiffening_steps : int
        How many times at most the support weight is stiffened.
    finite_difference_step : float
        Forward-difference step of the residuals' Jacobian with ``gradient='finite-differences'``, in the
        scaled variables (radians, body heights).
    """

    max_iterations: int = 200
    gradient: str = "analytic"
    lbfgs_memory: int = 30
    lbfgs_ftol: float = 1e-8
    gauss_newton_steps: int = 3
    support_stiffening: float = 10.0
    support_stiffening_steps: int = 2
    finite_difference_step: float = 1.5e-8

    def __post_init__(self) -> None:
        expect_choice(self.gradient, GRADIENTS, "gradient")


@dataclass(frozen=True)
class PoseSettings:
    """What one balance pose (paper eq. 10) asks for and accepts.

    Attributes
    ----------
    term : str
        ``'distance'`` (squared distance outside the polygon shrunk by ``margin``) or ``'area'`` (the paper's
        sum of squared triangle areas), see :data:`TERMS`.
    margin : float
        Safety margin inside the polygon, body heights (capped at half the polygon's depth); key frames are
        the frames within it of the edge or outside.
    weights : BalanceWeights
        w1, w2, w3 of eq. 10.
    max_drift : float
        Largest accepted move of a held support point, body heights.
    max_turn : float
        Largest accepted change of a joint's rotation, degrees (a balance pose stays close to the pose it
        corrects; a target that needs more is infeasible).
    solver : SolverSettings
        How the pose is solved.
    """

    term: str = "distance"
    margin: float = 0.02
    weights: BalanceWeights = BalanceWeights()
    max_drift: float = 0.005
    max_turn: float = 30.0
    solver: SolverSettings = SolverSettings()

    def __post_init__(self) -> None:
        check_term(self.term)

    def with_options(self, **options) -> PoseSettings:
        """These settings with keyword options of :func:`segue.balance.pose.balance_pose` applied, as
        :meth:`BalanceSettings.with_options` does.

        Parameters
        ----------
        **options
            Fields of this class or of :class:`SolverSettings` (``max_iterations``, ``gradient``, …).

        Returns
        -------
        PoseSettings
        """
        return _with_options(self, options)


@dataclass(frozen=True)
class ZmpSettings:
    """How the zero moment point is computed (:mod:`segue.balance.zmp`).

    Attributes
    ----------
    cutoff : float
        Cut-off of the zero-phase Butterworth filter the positions and rotations are differentiated through, Hz
        (4: the lowest that keeps every captured free fall within 10 % of g, ``docs/balance.md``).
    order : int
        The filter's order per pass (run forwards and backwards).
    min_load : float
        Where the vertical ground reaction is under this many body weights the ZMP is undefined (NaN): next to a
        flight the filter smears the reaction's step, and the ZMP's error grows as 1 / load.
    inertia : bool
        Count the segments' own angular momentum (de Leva's radii of gyration); False: point masses.
    """

    cutoff: float = 4.0
    order: int = 2
    min_load: float = 0.5
    inertia: bool = True


@dataclass(frozen=True)
class PreviewSettings:
    """Dynamic balance of generated frames: the COM path planned for a ZMP reference over the support
    (:mod:`segue.balance.preview`, :mod:`segue.balance.dynamic`). Weights act on lengths in body heights and
    times in seconds.

    Attributes
    ----------
    outside_weight : float
        Weight of the ZMP's distance from the reference on the frames whose predicted ZMP is outside the
        support polygon shrunk by ``margin`` (squared body heights).
    track_weight : float
        The same on the other supported frames (0: a ZMP inside the support is left where it is).
    jerk_weight : float
        λ, the weight of the displacement's squared jerk ((body heights / s³)²).
    closeness : float
        μ, the weight of the squared displacement (squared body heights).
    flight_weight : float
        ρ, the weight of the displacement's squared acceleration on flight frames ((body heights / s²)²): the
        frames whose ZMP is undefined (a vertical load under :attr:`ZmpSettings.min_load`) or farther than
        ``max_zmp_offset`` from the COM's projection; a flight phase keeps the dynamics it has. (Frames with no
        foot on the ground whose load carries the body are no flight, and free.)
    margin : float
        The support polygon is shrunk by this much for the active set, body heights.
    max_zmp_offset : float
        A frame whose measured ZMP lies farther than this from its COM's ground projection, body heights, gets no
        tracking weight: its vertical acceleration nears −g, where the ZMP is ill-defined.
    max_shift : float
        The largest horizontal move of the COM (the root), body heights: a larger planned path is scaled down.
    seam_seconds : float
        The displacement rises from each seam over this time, seconds, as a quintic smoothstep (0: no ramp; the
        jerk term over the stencils that reach into the held ends then joins the seams smoothly).
    seam_holds : tuple of float
        The holds tried in turn, seconds: the displacement is zero over this time next to a seam with a foot
        contact starting or ending within the limb IK's blend time of it (before its ramp), so that no foot
        correction the limb IK blends out is cut at that seam; the other seams have the ramp alone. The next
        hold is tried only where the support feet would not stay exact with this one (the path scaled down for
        the legs' reach) or a seam would pop (see ``seam_pop``). First no hold: the displacement starts at the seam with zero value, velocity and
        acceleration anyway (the jerk term), and the frames next to a seam are the ones a hold leaves
        unbalanced (``docs/balance.md``).
    seam_pop : float
        The next of ``seam_holds`` is also tried where the largest joint second difference over the stencils
        that cross a seam grows beyond 1.5 times the input's plus this, body heights per frame² (a leg re-solved
        next to a seam makes its knee pop there).
    hold_swing_feet : bool
        The limb IK holds the swing feet on their world paths too (else they move with the body).
    reach_tries : int
        Where a support foot is out of the displaced hip's reach, the path is halved this many times at most,
        then dropped (the support feet are exact).
    active_set_passes : int
        How many times the frames counted outside are chosen again from the predicted ZMP.
    corrections : int
        How many times the ZMP is measured again on the displaced motion (legs re-solved, whole body) and the
        path planned again from the measured error.
    toward_reference : bool
        A ZMP counted outside is moved towards the planned reference (:func:`segue.balance.preview.zmp_reference`,
        heel to ball over the stance foot), or, when False, to the nearest point ``margin`` inside the support
        polygon: the least move of the body that balances the frame, so the generated frames stay nearest the
        path the method made (LaFAN1's L2P).
    """

    outside_weight: float = 1.0
    track_weight: float = 0.0
    jerk_weight: float = 1e-6
    closeness: float = 0.3
    flight_weight: float = 1.0
    margin: float = 0.01
    max_zmp_offset: float = 0.5
    max_shift: float = 0.1
    seam_seconds: float = 0.0
    seam_holds: tuple[float, ...] = (0.0, 0.15)
    seam_pop: float = 1e-3
    hold_swing_feet: bool = False
    reach_tries: int = 3
    active_set_passes: int = 3
    corrections: int = 1
    toward_reference: bool = False


@dataclass(frozen=True)
class BalanceSettings:
    """What :func:`segue.balance.window.balance_window` uses: passes, scales, acceptance, key frames and the foot
    guard (module docstring of :mod:`segue.balance.window`), with the settings of one pose and of the ZMP.

    Attributes
    ----------
    passes : int
        Most passes; each balances the motion the last accepted one left.
    scales : tuple of float
        The scales at which a pass's displacement is tried, largest first (a line search along the step the
        key poses ask for).
    min_gain : float
        A pass is applied only if it lowers the mean distance of the target outside the polygon over the
        supported frames by at least this fraction (and raises neither it nor the share outside).
    jerk_tolerance : float
        A pass is refused if it raises the window's mean joint jerk above ``1 + jerk_tolerance`` times the
        input's (fraction) …
    jerk_floor : float
        … or by ``jerk_floor`` body heights per s³, whichever allows more: a window standing still has a jerk
        near zero, where any relative rise is infinite …
    max_jerk : float or None
        … or up to ``max_jerk`` body heights per s³ where that allows more: the mean jerk of the captured motion
        of the same window (:func:`segue.balance.acceptance.window_jerk` of the truth, the reference), when the
        caller has it. An interpolated window is far smoother than the motion it stands for, and a tolerance
        relative to its own jerk refuses the displacements that bring it towards the captured motion's
        balance (``docs/balance.md``, Fig. 9). None: no such bound.
    cross_tolerance : float
        A pass is refused if it puts the other target (the ZMP when balancing the COM, and vice versa) farther
        outside, on average over the supported frames, than ``1 + cross_tolerance`` times the input's …
    cross_floor : float
        … or ``cross_floor`` body heights more, whichever allows more.
    static_speed : float
        A frame is quasi-static, where the COM target applies, when its COM moves over the ground slower than
        this, body heights per second …
    static_zmp_offset : float
        … and its ZMP lies within this of the COM projection, body heights.
    max_keys : int or None
        Most automatic key frames per pass (no cap when None: one at least every ``max_gap`` seconds of the
        frames that need balance).
    min_gap : float
        Automatic key frames lie at least this far apart, seconds.
    max_gap : float
        Every frame near or outside the polygon lies at most this far from a key frame, seconds; also how far
        from a sliding foot key frames are dropped.
    edge_seconds : float
        How close to a held end of the window (a seam) a key frame may lie, seconds.
    tolerance : float
        Displacement-map tolerance for rotation offsets, radians (translation: this times the body height).
    plant : bool
        After adding the displacement, put the supporting feet back where they were with the leg IK.
    reach_margin : float
        Before the leg IK puts the support feet back, the body is lowered where a supporting hip would lie
        farther from its foot's place than ``1 − reach_margin`` of the leg's reach (or than in the input, where
        the input's leg is straighter): the knees bend instead of a foot sliding
        (:func:`segue.balance.feet.within_reach`) …
    drop_seconds : float
        … by a drop spread over this many seconds on either side (and tapered to zero over ``edge_seconds`` at
        the window's held ends).
    max_foot_slide : float
        The largest slide of a support foot that balancing may leave after the leg IK, body heights; key frames
        whose displacement slides a foot farther are dropped …
    foot_guard_tries : int
        … this many times at most.
    foot_exact : float
        A support foot counts as exact after balancing within this many body heights of its input place;
        frames where it is not are reported (:attr:`segue.balance.window.BalanceReport.loose_feet`).
    pose : PoseSettings
        One balance pose (term, margin, weights, acceptance, solver).
    zmp : ZmpSettings
        The zero moment point.
    preview : PreviewSettings
        Dynamic balance of generated frames (:func:`segue.balance.dynamic.follow_zmp`).
    """

    passes: int = 3
    scales: tuple[float, ...] = (1.0, 0.5, 0.25, 0.125, 0.0625)
    min_gain: float = 0.02
    jerk_tolerance: float = 0.1
    jerk_floor: float = 0.5
    cross_tolerance: float = 0.1
    cross_floor: float = 0.002
    max_jerk: float | None = None
    static_speed: float = 0.25
    static_zmp_offset: float = 0.05
    max_keys: int | None = None
    min_gap: float = 0.2
    max_gap: float = 0.25
    edge_seconds: float = 0.2
    tolerance: float = 0.01
    plant: bool = True
    reach_margin: float = 0.005
    drop_seconds: float = 0.4
    max_foot_slide: float = 0.01
    foot_guard_tries: int = 4
    foot_exact: float = 1e-6
    pose: PoseSettings = PoseSettings()
    zmp: ZmpSettings = ZmpSettings()
    preview: PreviewSettings = PreviewSettings()

    def with_options(self, **options) -> BalanceSettings:
        """These settings with the keyword options of :func:`segue.balance.window.balance_window` applied:
        fields of this class (``passes``, ``max_keys``, ``tolerance``, ``min_gap``, ``max_gap``, ``plant``, …)
        or of :class:`PoseSettings` and :class:`SolverSettings` (``term``, ``margin``, ``weights``, …).

        Parameters
        ----------
        **options
            Field names and values.

        Returns
        -------
        BalanceSettings
            A new instance (``self`` when ``options`` is empty).

        Raises
        ------
        TypeError
            For a name that is no field of these classes.
        """
        return _with_options(self, options)


def _with_options(settings, options: dict):
    """``settings`` with ``options`` applied, each to the settings (``settings`` or one nested in it: ``pose``,
    ``solver``) that has a field of its name; TypeError for a name that none has."""
    if not options:
        return settings
    own = {f.name for f in fields(settings)}
    changes = {name: value for name, value in options.items() if name in own}
    rest = {name: value for name, value in options.items() if name not in own}
    nested = next((name for name in ("pose", "solver") if name in own), None)
    if rest and nested is None:
        raise TypeError(f"no setting {', '.join(map(repr, rest))} (settings are the fields of "
                        f"{type(settings).__name__} and of the settings nested in it)")
    if rest:
        changes[nested] = _with_options(changes.get(nested, getattr(settings, nested)), rest)
    return replace(settings, **changes)
