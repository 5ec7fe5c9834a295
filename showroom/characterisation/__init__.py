"""Device characterisation: displays (GOG, LUT + matrix) and cameras or scanners (a chart →
an RGB-to-XYZ model).

Displays turn device-independent colour into drive values (the model *out*); cameras turn their
RGB into XYZ (the model *in*), so that a colour difference between two photographs is one
between colours, not between device values (docs/architecture.md §Colour conventions).
"""

from .camera import (
    CAMERA_METHODS,
    CameraModel,
    fit_camera,
    load_camera_model,
    reference_chart,
    save_camera_model,
)
from .chart import COLORCHECKER_LAYOUT, ChartLayout, patch_means, sample_chart
from .display_profile import (
    DISPLAY_MODELS,
    DisplayProfile,
    load_display_profile,
    save_display_profile,
)
from .display import HoldOut, characterise_display, fit_display, read_display_measurements

__all__ = [
    "CAMERA_METHODS",
    "CameraModel",
    "fit_camera",
    "load_camera_model",
    "reference_chart",
    "save_camera_model",
    "COLORCHECKER_LAYOUT",
    "ChartLayout",
    "patch_means",
    "sample_chart",
    "DISPLAY_MODELS",
    "DisplayProfile",
    "HoldOut",
    "characterise_display",
    "fit_display",
    "load_display_profile",
    "read_display_measurements",
    "save_display_profile",
]
