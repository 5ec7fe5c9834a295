"""Camera and scanner characterisation: a photographed chart → an RGB-to-XYZ model.

The chapter's colour differences are computed in device-independent colour: the scanner or
camera is characterised on a chart first, its RGB mapped to XYZ by a fitted model, and CIELAB
follows.  Models (:data:`CAMERA_METHODS`), both fitted by least squares in XYZ with
colour-science:

* ``3x3``: ``XYZ = M·RGB`` on linear RGB (the classic colour-correction matrix);
* ``root-polynomial``: Finlayson, Mackiewicz & Hurlbert 2015, degree 2 (6 terms) or 3 (13 terms);
  every term has degree 1 in the RGB scale, so the fit is exposure invariant.

The RGB a model takes is the image's *linear* RGB as read (an 8-bit JPEG or PNG is sRGB-decoded
first; a camera-linear EXR or TIFF is used as stored).  The XYZ it gives is relative to the
reference's white (``Y = 1``), and CIELAB is taken relative to that white.

References: colour-science's ``ColorChecker24 - After November 2014`` (X-Rite's post-2014
formulation, xyY under D50) by default, or a 24-row CSV (headerless 8-bit sRGB as in the
macduff colour tables; or a header naming R,G,B (sRGB), X,Y,Z or L,a,b (both D50, 2°, as X-Rite
and BabelColor publish them)).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..colour.difference import delta_E
from ..colour.encoding import srgb_decode, srgb_encode
from ..colour.science import colour_science
from ..colour.spaces import Lab_to_XYZ, linear_srgb_to_XYZ, paired_colours
from ..errors import InputError, validate_choice
from ..io.jsonio import to_jsonable
from ..io.profiles import (
    Table,
    load_json_document,
    numeric_columns,
    read_table,
    write_json_document,
)

__all__ = [
    "CAMERA_METHODS",
    "CAMERA_FORMAT",
    "DEFAULT_REFERENCE",
    "ROOT_POLYNOMIAL_TERMS",
    "root_polynomial_expansion",
    "ReferenceChart",
    "CameraModel",
    "validate_method",
    "reference_chart",
    "fit_camera",
    "load_camera_model",
    "save_camera_model",
    "lab_as_srgb",
]

CAMERA_METHODS = {
    "3x3": "XYZ = M RGB, a 3×3 matrix by least squares on linear RGB",
    "root-polynomial": "root-polynomial regression (Finlayson, Mackiewicz & Hurlbert 2015)",
}
_ALIASES = {"3x3": "3x3", "matrix": "3x3", "linear": "3x3", "root-polynomial": "root-polynomial",
            "rootpolynomial": "root-polynomial", "rp": "root-polynomial",
            "finlayson2015": "root-polynomial"}
CAMERA_FORMAT = "showroom camera model"
DEFAULT_REFERENCE = "ColorChecker24 - After November 2014"
# Terms in colour-science's order (Finlayson et al. 2015 eq. 4; polynomial_expansion_Finlayson2015).
ROOT_POLYNOMIAL_TERMS = {
    1: ("R", "G", "B"),
    2: ("R", "G", "B", "(RG)^1/2", "(GB)^1/2", "(RB)^1/2"),
    3: ("R", "G", "B", "(RG)^1/2", "(GB)^1/2", "(RB)^1/2", "(RG^2)^1/3", "(GB^2)^1/3",
        "(RB^2)^1/3", "(GR^2)^1/3", "(BG^2)^1/3", "(BR^2)^1/3", "(RGB)^1/3"),
}
_CHUNK = 1 << 20  # pixels per block of the expansion (bounded memory on large photographs)
_RCOND = 1e-10



def validate_method(method: str) -> str:
    return validate_choice(method, CAMERA_METHODS, "camera model", aliases=_ALIASES)


# --- references -------------------------------------------------------------------------------


@dataclass(frozen=True)
class ReferenceChart:
    """Reference colours of a chart: ``XYZ`` ``(P, 3)`` relative to ``white_xy`` (white ``Y = 1``),
    patch ``labels`` and where they came from."""
    XYZ: np.ndarray
    white_xy: np.ndarray
    labels: tuple[str, ...]
    source: str

    @property
    def Lab(self) -> np.ndarray:
        return colour_science().XYZ_to_Lab(self.XYZ, self.white_xy)


def _d50_xy() -> np.ndarray:
    return np.asarray(colour_science().CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D50"])


def reference_chart(path: str | Path | None = None, patches: int = 24) -> ReferenceChart:
    """The chart's reference colours: colour-science's ColorChecker (``path`` None) or a CSV."""
    colour = colour_science()
    cc = colour.CCS_COLOURCHECKERS[DEFAULT_REFERENCE]
    labels = tuple(cc.data)
    if path is None:
        xyy = np.array(list(cc.data.values()), dtype=np.float64)
        return ReferenceChart(colour.xyY_to_XYZ(xyy), np.asarray(cc.illuminant, dtype=np.float64),
                              labels, f"colour-science {DEFAULT_REFERENCE} (xyY, D50)")

    table = read_table(path)
    if len(table.rows) != patches:
        raise InputError(f"{len(table.rows)} reference rows for a {patches}-patch chart", path)
    names = labels if patches == len(labels) else tuple(f"patch {k + 1}" for k in range(patches))

    def has(t: Table, *cols) -> bool:
        return all(t.column(c, aliases) is not None for c, aliases in cols)

    lab_cols = (("L", ("L", "LAB_L", "L*")), ("a", ("A", "LAB_A", "A*")))
    if table.fields is not None and has(table, *lab_cols):
        b = table.column("b", ("LAB_B", "B*", "B"))
        if b is None:
            raise InputError("reference has L and a columns but no b", path)
        lab = numeric_columns(replace(table, fields=_rename(table, {
            table.column(*lab_cols[0]): "LAB_L", table.column(*lab_cols[1]): "LAB_A",
            b: "LAB_B"})), ("LAB_L", "LAB_A", "LAB_B"))
        xyz = colour.Lab_to_XYZ(lab, _d50_xy())
        return ReferenceChart(xyz, _d50_xy(), names, f"{path} (CIELAB, D50, 2°)")
    if table.fields is not None and table.column("X") is not None:
        xyz = numeric_columns(table, ("X", "Y", "Z"))
        if xyz[:, 1].max() > 1.5:  # percent, white Y = 100
            xyz = xyz / 100.0
        return ReferenceChart(xyz, _d50_xy(), names, f"{path} (XYZ, D50, 2°)")
    rgb = numeric_columns(table, ("R", "G", "B"), headerless=(0, 1, 2),
                          what="a reference needs R,G,B (sRGB), X,Y,Z or L,a,b")
    if rgb.min() < 0 or rgb.max() > 255:
        raise InputError("reference sRGB values must lie in 0-255 (or 0-1)", path)
    scale = 255.0 if rgb.max() > 1.0 else 1.0
    xyz = linear_srgb_to_XYZ(srgb_decode(rgb / scale))
    white = colour.XYZ_to_xy(linear_srgb_to_XYZ(np.ones(3)))
    depth = "8-bit " if scale == 255.0 else ""
    return ReferenceChart(xyz, white, names, f"{path} ({depth}sRGB, D65, 2°)")


def _rename(table, mapping: dict) -> tuple[str, ...]:
    return tuple(mapping.get(i, f) for i, f in enumerate(table.fields))


# --- the model --------------------------------------------------------------------------------


def root_polynomial_expansion(rgb, degree: int) -> np.ndarray:
    """The root-polynomial terms ``(N, n_terms)`` of ``(N, 3)`` values (Finlayson, Mackiewicz &
    Hurlbert 2015, eq. 4), in the order of :data:`ROOT_POLYNOMIAL_TERMS`; degree 1 is the values.

    The package's one expansion: colour-science's ``polynomial_expansion_Finlayson2015``, used
    by camera models here and by the illuminant transforms of :mod:`showroom.synthesis.illuminant`.
    """
    if int(degree) == 1:
        return np.asarray(rgb)
    return np.asarray(colour_science().characterisation.polynomial_expansion_Finlayson2015(
        rgb, int(degree), True))


_expand = root_polynomial_expansion


@dataclass(frozen=True)
class CameraModel:
    """A fitted RGB → XYZ model: ``matrix`` ``(3, n_terms)`` over :attr:`terms` of linear RGB;
    XYZ relative to ``white_xy`` (white ``Y = 1``)."""
    method: str
    matrix: np.ndarray
    degree: int = 1
    white_xy: np.ndarray = field(default_factory=lambda: _d50_xy())
    reference: str = ""
    errors: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def __post_init__(self):
        for name in ("matrix", "white_xy"):
            a = np.array(getattr(self, name), dtype=np.float64)
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    @property
    def terms(self) -> tuple[str, ...]:
        return ROOT_POLYNOMIAL_TERMS[self.degree]

    def apply(self, linear_rgb) -> np.ndarray:
        """Linear RGB ``(..., 3)`` → XYZ ``(..., 3)`` (float64, never modifying the input)."""
        v = np.asarray(linear_rgb)
        if v.shape[-1:] != (3,):
            raise InputError(f"a camera model takes (..., 3) RGB, not shape {v.shape}")
        flat = v.reshape(-1, 3).astype(np.float64, copy=False)
        if self.degree == 1:
            return (flat @ self.matrix.T).reshape(v.shape)
        out = np.empty((flat.shape[0], 3))
        for i in range(0, flat.shape[0], _CHUNK):
            out[i : i + _CHUNK] = _expand(flat[i : i + _CHUNK], self.degree) @ self.matrix.T
        return out.reshape(v.shape)

    __call__ = apply

    def to_Lab(self, linear_rgb) -> np.ndarray:
        """CIELAB relative to the reference white of the model's XYZ."""
        return colour_science().XYZ_to_Lab(self.apply(linear_rgb), self.white_xy)

    def describe(self) -> str:
        degree = f" degree {self.degree}" if self.method == "root-polynomial" else ""
        return f"{self.method}{degree} RGB → XYZ (white xy {self.white_xy.round(4).tolist()})"

    def to_dict(self) -> dict:
        return {
            "format": CAMERA_FORMAT,
            "version": 1,
            "model": self.method,
            "description": CAMERA_METHODS[self.method],
            "degree": self.degree,
            "input": "linear RGB of the image as read (8-bit and 16-bit sRGB files decoded by "
                     "IEC 61966-2-1)",
            "terms": list(self.terms),
            "matrix": self.matrix.tolist(),
            "white_xy": self.white_xy.tolist(),
            "white": colour_science().xy_to_XYZ(self.white_xy).tolist(),
            "reference": self.reference,
            "errors": self.errors,
            "notes": list(self.notes),
        }

    @classmethod
    def from_dict(cls, data: dict) -> "CameraModel":
        """From the dict :meth:`to_dict` made (:func:`load_camera_model` names the file)."""
        method = validate_method(data["model"])
        degree = int(data.get("degree", 1)) if method == "root-polynomial" else 1
        if degree not in ROOT_POLYNOMIAL_TERMS:
            raise InputError(f"root-polynomial degree must be 2 or 3, not {degree}")
        m = np.array(data["matrix"], dtype=np.float64)
        n = len(ROOT_POLYNOMIAL_TERMS[degree])
        if m.shape != (3, n):
            raise InputError(f"matrix must be 3×{n} for {method}, not {m.shape}")
        white = np.array(data["white_xy"], dtype=np.float64)
        if white.shape != (2,) or not (np.all(np.isfinite(m)) and np.all(np.isfinite(white))):
            raise InputError("matrix or white_xy malformed (NaN, or white_xy not two values)")
        return cls(method=method, matrix=m, degree=degree, white_xy=white,
                   reference=str(data.get("reference", "")),
                   errors=dict(data.get("errors") or {}),
                   notes=tuple(str(x) for x in data.get("notes") or ()))


def load_camera_model(path) -> CameraModel:
    """Read a model written by :func:`save_camera_model` (``showroom characterise camera``)."""
    return load_json_document(path, CAMERA_FORMAT, "camera model", CameraModel.from_dict)


def save_camera_model(model: CameraModel, path) -> None:

    write_json_document(path, to_jsonable(model.to_dict()))


# --- fitting ----------------------------------------------------------------------------------


def _matrix(rgb, xyz, degree: int) -> np.ndarray:
    terms = _expand(rgb, degree)
    s = np.linalg.svd(terms, compute_uv=False)
    n = terms.shape[1]
    if len(rgb) < n or s.min() <= _RCOND * s.max():
        raise InputError(f"singular fit: {len(rgb)} patch(es) do not determine the {n} terms of "
                         "the model (too few patches, or their colours are not independent)")
    # colour-science's least-squares mapping (Moore-Penrose; Finlayson et al. 2015 eq. 5).
    return np.asarray(colour_science().characterisation.matrix_colour_correction_Finlayson2015(
        rgb, xyz, degree, True))


def _stats(dE: np.ndarray) -> dict:
    return {"patches": int(dE.size), "mean": float(dE.mean()), "median": float(np.median(dE)),
            "max": float(dE.max())}


def fit_camera(rgb, xyz, method: str = "3x3", degree: int = 2, *, white_xy=None,
               reference: str = "", labels=None, use=None) -> CameraModel:
    """Fit an RGB → XYZ model on chart patches: linear ``rgb`` ``(P, 3)`` → reference ``xyz``
    ``(P, 3)`` (white ``Y = 1`` at ``white_xy``, default D50).

    ``use`` (boolean ``(P,)``) excludes patches (e.g. clipped ones).  ``errors`` holds the
    CIEDE2000 statistics in CIELAB relative to the white: ``training`` (the model fitted on all
    used patches) and ``leave_one_out`` (each patch predicted by a model fitted on the others),
    and per-patch values.
    """
    method = validate_method(method)
    degree = int(degree) if method == "root-polynomial" else 1
    if method == "root-polynomial" and degree not in (2, 3):
        raise InputError(f"root-polynomial degree must be 2 or 3, not {degree}")
    r, x = paired_colours(rgb, xyz, ("patch RGB", "reference XYZ"),
                          ("patch", "patches"))
    white = _d50_xy() if white_xy is None else np.asarray(white_xy, dtype=np.float64)
    keep = np.ones(len(r), dtype=bool) if use is None else np.asarray(use, dtype=bool)
    idx = np.flatnonzero(keep)
    n_terms = len(ROOT_POLYNOMIAL_TERMS[degree])
    if idx.size < n_terms + 1:
        raise InputError(f"too few patches: {idx.size} for the {n_terms} terms of {method} (at "
                         f"least {n_terms + 1} are needed to leave one out)")
    m = _matrix(r[idx], x[idx], degree)
    model = CameraModel(method=method, matrix=m, degree=degree, white_xy=white,
                        reference=reference)
    colour = colour_science()
    lab_ref = colour.XYZ_to_Lab(x, white)
    dE_fit = delta_E(lab_ref, model.to_Lab(r), "CIE 2000")
    dE_loo = np.full(len(r), np.nan)
    for k in idx:
        others = idx[idx != k]
        mk = replace(model, matrix=_matrix(r[others], x[others], degree))
        dE_loo[k] = delta_E(lab_ref[k], mk.to_Lab(r[k]), "CIE 2000")
    names = list(labels) if labels is not None else [f"patch {k + 1}" for k in range(len(r))]
    errors = {
        "formula": "CIEDE2000, CIELAB relative to the reference white",
        "training": _stats(dE_fit[idx]),
        "leave_one_out": _stats(dE_loo[idx]),
        "patches": [{"patch": names[k], "used": bool(keep[k]), "dE00": float(dE_fit[k]),
                     "dE00_leave_one_out": None if np.isnan(dE_loo[k]) else float(dE_loo[k])}
                    for k in range(len(r))],
    }
    return replace(model, errors=errors)


def lab_as_srgb(lab) -> np.ndarray:
    """Encoded sRGB (unclipped) whose CIELAB under the sRGB reference (D65, 2°) is ``lab``.

    Lets code that computes colour differences from sRGB values (``validate.compare``) compare
    colours given in CIELAB from any source: ``srgb_to_Lab(lab_as_srgb(lab)) == lab`` up to
    rounding, because the sRGB transfer function and matrix are inverted exactly (negative and
    above-one values included).
    """
    # The exact inverse of the RGB → XYZ matrix that srgb_to_Lab uses (colour-science's
    # XYZ → sRGB matrix is IEC 61966-2-1's 4-decimal one, which differs in the 4th decimal).
    to_xyz = linear_srgb_to_XYZ(np.eye(3)).T
    xyz = Lab_to_XYZ(np.asarray(lab, dtype=np.float64))
    return srgb_encode(xyz @ np.linalg.inv(to_xyz).T)
