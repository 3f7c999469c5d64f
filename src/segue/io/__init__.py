"""Files users hand us: BVH, contact files, support points, joint limits and body-map mappings; and safe (atomic,
never an input) output. Readers check a file's form and return plain data or model types."""

from .bvh import BVHError, BVHWarning, read_bvh, write_bvh
from .contact_files import ContactFileError, read_contacts, write_contacts
from .files import OverwriteError, atomic_write
from .limits import LimitFileError, read_limit_ranges, write_limit_ranges
from .mapping import MappingFileError, read_mapping
from .support_points import SupportPointFileError, read_support_entries
from .textfiles import InputFileError
