"""segue: motion transitions with balance control, for motion-capture clips (BVH)."""

from .balance import balance
from .bvh import BVHError, BVHWarning, read_bvh, write_bvh
from .contacts import Contacts, detect_contacts, read_contacts, write_contacts
from .footskate import FootTargets, cleanup, plant_feet
from .ik import IKResult, JointLimits, LimbChain, limb_chain, solve_limb
from .kinematics import fk, forward_kinematics, world_positions
from .matching import MotionLibrary, match_inbetween
from .metrics import measure
from .motion import Motion, concatenate, resample
from .skeleton import Skeleton
from .transition import TransitionResult, inbetween, transition

__version__ = "0.1.0"

__all__ = [
    "BVHError",
    "BVHWarning",
    "Contacts",
    "FootTargets",
    "IKResult",
    "JointLimits",
    "LimbChain",
    "Motion",
    "MotionLibrary",
    "Skeleton",
    "TransitionResult",
    "balance",
    "cleanup",
    "concatenate",
    "detect_contacts",
    "fk",
    "inbetween",
    "forward_kinematics",
    "limb_chain",
    "match_inbetween",
    "measure",
    "plant_feet",
    "read_bvh",
    "read_contacts",
    "resample",
    "transition",
    "solve_limb",
    "world_positions",
    "write_bvh",
    "write_contacts",
]
