"""File formats at the edge of the package: images, spectra, profiles."""

from .atomic import atomic_path
from .images import Image, read_image, read_mask, write_image

__all__ = ["Image", "atomic_path", "read_image", "read_mask", "write_image"]
