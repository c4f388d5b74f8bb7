"""lfcl: densely sampled light fields from a few views by shearlet-domain EPI inpainting."""

from .api import Reconstruction, reconstruct, reconstruct_with_info
from .cache import clear_caches
from .grid import reconstruct_grid, reconstruct_grid_with_info
from .rectification import check_rectification
from .shearlets import Frame, build_frame, frame_spectra

__version__ = "0.1.0"

__all__ = [
    "reconstruct", "reconstruct_with_info", "reconstruct_grid", "reconstruct_grid_with_info", "Reconstruction",
    "build_frame", "frame_spectra", "Frame", "clear_caches", "check_rectification",
]
