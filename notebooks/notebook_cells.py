"""The notebooks of this folder, as ``name -> [(kind, source), ...]`` (kind "md" or "code")."""

from cells_inclined_plane import CELLS as INCLINED_PLANE
from cells_quickstart import CELLS as QUICKSTART
from cells_rebound_and_fit import CELLS as REBOUND_AND_FIT

NOTEBOOKS = {
    "quickstart": QUICKSTART,
    "rebound_and_fit": REBOUND_AND_FIT,
    "inclined_plane": INCLINED_PLANE,
}
