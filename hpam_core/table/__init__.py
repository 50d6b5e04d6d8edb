"""Force lookup tables (moved from hpam_core/table.py; split into modules next)."""

from .container import *  # noqa: F403
from .container import __all__  # noqa: F401
