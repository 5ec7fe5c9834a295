"""File formats at the edge of the package: images, spectra, profiles."""

from .images import Image, read_image, read_mask, write_image
from .atomic import atomic_path

__all__ = ["Image", "atomic_path", "read_image", "read_mask", "write_image"]
