"""Illuminant transforms (6.12): device responses under one illuminant predicted from another.

The chapter: a device's linear responses to the same surfaces under two illuminants are related
approximately by ``V' = T_L·V``, ``T_L`` a 3×3 matrix fitted by least squares on at least three
training colours (24 ColorChecker patches there, mean ΔE94 0.385 in sample for a mild change).
Methods (:data:`TRANSFORM_METHODS`):

* ``3x3``: the chapter's ``T_L``, unweighted least squares on the linear responses;
* ``root-polynomial``: Finlayson, Mackiewicz & Hurlbert 2015, degree 2 (6 terms) or 3 (13 terms);
  exposure invariant (every term is homogeneous of degree 1), so the fit does not depend on the
  level of the light;
* ``cat``: a von Kries chromatic adaptation (CAT02, Bradford, …) between the two illuminants'
  whites: not fitted, a model of the surfaces' shift that needs no training colours;
* ``whatif``: a 3×3 fitted to what the reflectance prior of :mod:`showroom.colour.whatif`
  predicts for the image's own colours (:func:`image_transform`, docs/whatif.md §Images): the
  prior is not scale-invariant, so it is asked once per colour at the colour's unshaded level and
  the per-pixel map stays linear (shading scales through, noise is not amplified).

A known reflectance needs no transform: :func:`.spectral.reilluminate_reflectance` gives its
responses under both illuminants exactly; :func:`.spectral.recover_reflectance` guesses one from a
colour (metamerism makes it a guess).

Errors are CIELAB differences under the target illuminant (ΔE94 with the graphic-arts weights, as
the chapter, and ΔE00): see :func:`evaluate_transform` for how each device's responses become XYZ.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..characterisation.camera import ROOT_POLYNOMIAL_TERMS, root_polynomial_expansion
from ..colour.difference import delta_E
from ..colour.science import colour_science
from ..colour.spaces import paired_colours
from ..colour.whatif import predict_colour
from ..errors import InputError, fold_name, validate_choice
from ..io.profiles import document_fields, json_document, write_json_document
from .clustering import kmeans_features
from .spectral import (
    TRAINING_SETS,
    get_device,
    illuminant_response,
    resolve_illuminant,
    responses_to_XYZ,
    training_pairs,
)

__all__ = [
    "TRANSFORM_METHODS",
    "IlluminantTransform",
    "validate_method",
    "cat_name",
    "fit_transform",
    "cat_transform",
    "image_transform",
    "transform_for",
    "evaluate_transform",
    "evaluate_prediction",
    "other_training_set",
    "load_transform",
    "save_transform",
]

TRANSFORM_METHODS = {
    "3x3": "T_L by least squares, equation (6.12)",
    "root-polynomial": "root-polynomial regression (Finlayson, Mackiewicz & Hurlbert 2015)",
    "cat": "von Kries chromatic adaptation between the illuminants' whites (CIE 160:2004, CAT02)",
    "whatif": "3x3 fitted to the reflectance prior's predictions of the image's own colours "
              "(docs/whatif.md)",
}
_METHOD_ALIASES = {
    "3x3": "3x3", "matrix": "3x3", "linear": "3x3", "tl": "3x3", "6.12": "3x3",
    "root-polynomial": "root-polynomial", "rootpolynomial": "root-polynomial",
    "rp": "root-polynomial", "finlayson2015": "root-polynomial",
    "cat": "cat", "chromatic-adaptation": "cat", "vonkries": "cat", "von-kries": "cat",
    "whatif": "whatif", "what-if": "whatif", "prior": "whatif", "image": "whatif",
}
_FORMAT = "showroom illuminant transform"
_CHUNK = 1 << 20  # pixels per block when expanding root-polynomial terms (bounded memory)
# A design matrix whose smallest singular value is below this fraction of its largest is singular.
_RCOND = 1e-10



def validate_method(method: str) -> str:
    """The canonical transform name; ``spectral`` and unknown names raise :class:`InputError`."""
    if fold_name(method) == "spectral":
        raise InputError(
            "'spectral' is not a fitted transform: re-illuminate a known reflectance "
            "(reilluminate_reflectance) or one recovered from its colour (recover_reflectance)"
        )
    return validate_choice(method, TRANSFORM_METHODS, "illuminant transform",
                           aliases=_METHOD_ALIASES)


def cat_name(transform: str) -> str:
    """colour-science's name of a chromatic adaptation transform (CAT02, Bradford, Von Kries, …)."""
    return validate_choice(transform, colour_science().CHROMATIC_ADAPTATION_TRANSFORMS,
                           "chromatic adaptation transform",
                           fold=lambda s: s.strip().lower().replace(" ", ""))


def _terms(method: str, degree: int) -> int:
    return len(ROOT_POLYNOMIAL_TERMS[degree if method == "root-polynomial" else 1])


def _expand(v: np.ndarray, method: str, degree: int) -> np.ndarray:
    """The design terms of ``(N, 3)`` values: the values for ``3x3`` and ``cat``, else the
    root-polynomial expansion (colour-science's, through the camera models' one owner)."""
    if method != "root-polynomial" or degree == 1:
        return v
    return root_polynomial_expansion(v, degree)


@dataclass(frozen=True)
class IlluminantTransform:
    """A fitted (or modelled) ``T_L``: responses under ``source`` → responses under ``target``.

    ``matrix`` is ``(3, n_terms)``: 3×3 for ``3x3`` and ``cat``, 6 or 13 columns for
    ``root-polynomial`` of degree 2 or 3 (terms :data:`ROOT_POLYNOMIAL_TERMS`).  ``errors`` holds
    the measured errors (``in_sample`` and, where measured, ``out_of_sample``).
    """

    method: str
    matrix: np.ndarray
    degree: int = 1
    source: str = "D65"
    target: str = "A"
    device: str = "srgb"
    training: str = ""
    cat: str | None = None
    errors: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def __post_init__(self):
        m = np.array(self.matrix, dtype=np.float64)
        m.setflags(write=False)
        object.__setattr__(self, "matrix", m)

    @property
    def terms(self) -> tuple[str, ...]:
        return ROOT_POLYNOMIAL_TERMS[self.degree if self.method == "root-polynomial" else 1]

    def describe(self) -> str:
        extra = f" degree {self.degree}" if self.method == "root-polynomial" else ""
        extra += f" ({self.cat})" if self.cat else ""
        return (f"{self.method}{extra}, {self.source} -> {self.target}, device {self.device}"
                + (f", trained on {self.training}" if self.training else ""))

    def apply(self, linear) -> np.ndarray:
        """``V' = T_L·V`` (6.12) on linear responses ``(..., 3)``; float32 stays float32."""
        v = np.asarray(linear)
        if v.shape[-1:] != (3,):
            raise InputError(f"an illuminant transform takes (..., 3) values, not shape {v.shape}")
        out_dtype = np.float32 if v.dtype == np.float32 else np.float64
        if self.method != "root-polynomial" or self.degree == 1:
            # float32 images stay float32 (a 3×3 product loses nothing visible: 1e-7 relative).
            return v.astype(out_dtype, copy=False) @ self.matrix.T.astype(out_dtype)
        flat = v.reshape(-1, 3).astype(np.float64, copy=False)
        out = np.empty((flat.shape[0], 3), dtype=out_dtype)
        for i in range(0, flat.shape[0], _CHUNK):
            block = flat[i : i + _CHUNK]
            out[i : i + _CHUNK] = _expand(block, self.method, self.degree) @ self.matrix.T
        return out.reshape(v.shape)

    __call__ = apply

    def to_dict(self) -> dict:
        return {
            "format": _FORMAT,
            "version": 1,
            "equation": "V' = T_L V (Shen & Xin, eq. 6.12)",
            "method": self.method,
            "degree": self.degree,
            "cat": self.cat,
            "source": self.source,
            "target": self.target,
            "device": self.device,
            "training": self.training,
            "terms": list(self.terms),
            "matrix": self.matrix.tolist(),
            "errors": self.errors,
            "notes": list(self.notes),
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, ensure_ascii=False, allow_nan=False)

    @classmethod
    def from_json(cls, data, path=None) -> "IlluminantTransform":
        """From a JSON string or the dict :meth:`to_dict` made; :class:`InputError` if malformed."""
        data = json_document(data, _FORMAT, path)
        with document_fields("illuminant transform", path):
            method = validate_method(data["method"])
            degree = int(data.get("degree", 1))
            if method == "root-polynomial" and degree not in ROOT_POLYNOMIAL_TERMS:
                raise InputError(f"root-polynomial degree must be 2 or 3, not {degree}")
            m = np.array(data["matrix"], dtype=np.float64)
            n = _terms(method, degree)
            if m.shape != (3, n):
                raise InputError(f"matrix must be 3×{n} for {method}, not {m.shape}")
            if not np.all(np.isfinite(m)):
                raise InputError("matrix contains NaN or infinite values")
            device = get_device(data.get("device", "srgb")).name
            cat = data.get("cat")
            return cls(
                method=method, matrix=m, degree=degree if method == "root-polynomial" else 1,
                source=str(data.get("source", "")), target=str(data.get("target", "")),
                device=device, training=str(data.get("training", "")),
                cat=None if cat is None else str(cat), errors=dict(data.get("errors") or {}),
                notes=tuple(str(n) for n in data.get("notes") or ()),
            )


def load_transform(path) -> IlluminantTransform:
    """Read a transform written by :func:`save_transform` (``showroom illuminant fit -o``)."""
    path = Path(path)
    if not path.is_file():
        raise InputError("no such transform file", path)
    try:
        text = path.read_text(encoding="utf-8")
    except (UnicodeDecodeError, OSError) as exc:
        raise InputError(f"cannot read transform ({exc.__class__.__name__})", path) from None
    return IlluminantTransform.from_json(text, path)


def save_transform(transform: IlluminantTransform, path) -> None:
    """Write a transform as JSON, atomically."""
    write_json_document(path, transform.to_dict())


# --- fitting -----------------------------------------------------------------------------------


def _check_pairs(v, v2) -> tuple[np.ndarray, np.ndarray]:
    return paired_colours(v, v2, ("training colours", "their pairs under the target"),
                          ("colour", "colours"))


def fit_transform(v, v2, method: str = "3x3", degree: int = 2, *, source="D65", target="A",
                  device="srgb", training="pairs", evaluate: bool = True) -> IlluminantTransform:
    """Fit ``T_L`` (6.12) by least squares on training pairs ``V`` → ``V2``, both ``(N, 3)``.

    ``method`` is ``3x3`` or ``root-polynomial`` (``degree`` 2 or 3; ignored for 3x3).  A design
    that is singular (fewer colours than terms, or colours on a line or plane through black)
    raises :class:`InputError`.  With ``evaluate`` the in-sample errors are measured, which needs
    ``target`` and ``device`` to form CIELAB.
    """
    method = validate_method(method)
    if method == "cat":
        raise InputError("a chromatic adaptation is not fitted from pairs; use cat_transform "
                         "(or transform_for with method='cat')")
    if method == "whatif":
        raise InputError("the what-if transform is fitted to an image's colours, not to pairs; "
                         "use image_transform (or transform_for with method='whatif')")
    v, v2 = _check_pairs(v, v2)
    degree = int(degree) if method == "root-polynomial" else 1
    if degree not in ROOT_POLYNOMIAL_TERMS:
        raise InputError(f"root-polynomial degree must be 2 or 3, not {degree}")
    x = _expand(v, method, degree)
    n_terms = x.shape[1]
    s = np.linalg.svd(x, compute_uv=False) if len(x) else np.zeros(1)
    rank = int(np.sum(s > _RCOND * s.max())) if s.size and s.max() > 0 else 0
    if len(v) < n_terms or rank < n_terms:
        need = "three" if n_terms == 3 else str(n_terms)
        raise InputError(
            f"singular fit: {len(v)} training colour(s) give rank {rank} of the {n_terms} terms "
            f"of {method}{'' if degree == 1 else f' degree {degree}'}; give at least {need} "
            "colours "
            "that are not collinear (not multiples of one colour, nor on one plane through black)"
        )
    m = np.linalg.lstsq(x, v2, rcond=None)[0].T
    t = IlluminantTransform(method=method, matrix=m, degree=degree, source=str(source),
                            target=str(target), device=get_device(device).name,
                            training=str(training))
    if evaluate:
        t = replace(t, errors={"in_sample": evaluate_transform(t, v, v2)})
    return t


def cat_transform(source="D65", target="A", device="srgb",
                  transform="CAT02") -> IlluminantTransform:
    """A von Kries chromatic adaptation between the illuminants' whites, as a 3×3 ``T_L``.

    For ``xyz`` the matrix is colour-science's ``matrix_chromatic_adaptation_VonKries``; for
    ``srgb`` it is carried through the sRGB matrix; for a camera through its 3×3 characterisation
    under ``source`` (:func:`~showroom.synthesis.spectral.responses_to_XYZ`), so that the
    source white maps onto the target white in every case.
    """
    colour = colour_science()
    dev = get_device(device)
    cat = cat_name(transform)
    src_name, _ = resolve_illuminant(source)
    tgt_name, _ = resolve_illuminant(target)
    w_s, w_t = illuminant_response(source, dev), illuminant_response(target, dev)
    # Device → XYZ: the identity, the sRGB matrix, or the camera's characterisation under source.
    c = np.eye(3) if dev.kind == "xyz" else responses_to_XYZ(np.eye(3), dev, source)[0].T
    m_cat = colour.adaptation.matrix_chromatic_adaptation_VonKries(c @ w_s, c @ w_t, cat)
    m = np.linalg.inv(c) @ m_cat @ c
    return IlluminantTransform(method="cat", matrix=m, source=src_name, target=tgt_name,
                               device=dev.name, training="", cat=cat)


# --- the what-if transform (docs/whatif.md §Images) --------------------------------------------

# The image's colours: k-means centres of its pixels' chromaticities, at most this many.
WHATIF_CLUSTERS = 8
# A colour's unshaded level: this percentile of its pixels' luminance (the bright end), at most
# WHATIF_MAX_LEVEL of the white (a reflectance's luminance factor is below 1; brighter pixels are
# highlights or interreflection).
WHATIF_LEVEL_PERCENTILE = 90.0
WHATIF_MAX_LEVEL = 0.9
# Pixels darker than this fraction of the white carry no usable chromaticity.
WHATIF_MIN_LEVEL = 0.005
# The training set's share of the fit's weight: it keeps the 3×3 determined where an image has
# fewer than three distinct colours, and pulls little where it has more.
WHATIF_TRAINING_SHARE = 0.1


def _observer_of(dev) -> str:
    if dev.kind not in ("xyz", "rgb"):
        raise InputError(f"the what-if transform works on CIE XYZ or linear sRGB, not the camera "
                         f"{dev.name}: fit it with device xyz, xyz2 or srgb")
    return "10" if dev.name == "xyz" else "2"


def _to_xyz(v: np.ndarray, dev) -> np.ndarray:
    return v if dev.matrix is None else v @ np.linalg.inv(dev.matrix).T


def _from_xyz(xyz: np.ndarray, dev) -> np.ndarray:
    return xyz if dev.matrix is None else xyz @ dev.matrix.T


def _image_colours(image, mask, dev, white_Y: float, clusters: int):
    """``(colours (K, 3) in XYZ at their unshaded level, white Y = 1; pixel counts (K,))``."""
    v = np.asarray(image, dtype=np.float64)
    if v.ndim < 2 or v.shape[-1] != 3:
        raise InputError(f"an image for the what-if transform is (..., 3) values, not shape "
                         f"{v.shape}")
    if mask is not None:
        m = np.asarray(mask, dtype=bool)
        if m.shape != v.shape[:-1]:
            raise InputError(f"mask of shape {m.shape} does not match the image's "
                             f"{v.shape[:-1]}")
        v = v[m]
    if not white_Y > 0:
        raise InputError(f"white_Y must be positive, not {white_Y}")
    xyz = _to_xyz(v.reshape(-1, 3), dev) / float(white_Y)
    y = xyz[:, 1]
    ok = np.all(np.isfinite(xyz), axis=1) & (y > WHATIF_MIN_LEVEL) & np.all(xyz > -1e-6, axis=1)
    xyz, y = xyz[ok], y[ok]
    if len(xyz) == 0:
        raise InputError("the image (or its masked region) has no lit pixels to fit the "
                         "what-if transform to")
    unit = xyz / y[:, None]  # the colour at Y = 1: its chromaticity, free of shading
    s = unit.sum(axis=1, keepdims=True)
    chroma = unit[:, :2] / s  # CIE x, y
    fit = chroma[:: max(len(chroma) // 20000, 1)]  # as kmeans_features samples them
    k = max(1, min(int(clusters), len(np.unique(np.round(fit, 9), axis=0))))
    labels, _, _ = kmeans_features(chroma, k)
    colours, counts = [], []
    for j in range(k):
        sel = labels == j
        if not sel.any():
            continue
        level = min(float(np.percentile(y[sel], WHATIF_LEVEL_PERCENTILE)), WHATIF_MAX_LEVEL)
        colours.append(unit[sel].mean(axis=0) * level)
        counts.append(int(sel.sum()))
    return np.array(colours), np.array(counts, dtype=np.float64)


def _fit_to_prior(colours, counts, source, target, dev, training, training_share, label,
                  notes) -> IlluminantTransform:
    """A 3×3 from ``colours`` (XYZ, white Y = 1) to the prior's predictions of them, weighted by
    ``counts``, with the training set's true pairs at ``training_share`` of the weight."""
    src_name, src_sd = resolve_illuminant(source)
    tgt_name, tgt_sd = resolve_illuminant(target)
    obs = _observer_of(dev)
    named = colour_science().SDS_ILLUMINANTS  # by name where it is one: its operator is cached
    pred = predict_colour(colours, src_name if src_name in named else src_sd,
                          tgt_name if tgt_name in named else tgt_sd, obs, radius=False).xyz
    x, x2 = _from_xyz(colours, dev), _from_xyz(pred, dev)
    v, v2 = training_pairs(training, source, target, dev.name)
    v, v2 = _check_pairs(v, v2)

    def unit_rows(a, b, weight):  # each pair at unit luminance, then weighted (√w per row)
        yl = np.maximum(_to_xyz(a, dev)[:, 1], 1e-9)[:, None]
        w = np.sqrt(weight)[:, None]
        return w * a / yl, w * b / yl

    share = float(training_share) if len(colours) >= 3 else max(float(training_share), 0.25)
    a1, b1 = unit_rows(x, x2, (1.0 - share) * counts / counts.sum())
    a2, b2 = unit_rows(v, v2, np.full(len(v), share / len(v)))
    m = np.linalg.lstsq(np.vstack([a1, a2]), np.vstack([b1, b2]), rcond=None)[0].T
    t = IlluminantTransform(method="whatif", matrix=m, source=src_name, target=tgt_name,
                            device=dev.name, training=label, notes=tuple(notes))
    return replace(t, errors={"in_sample": evaluate_transform(t, v, v2),
                              "to_prior": evaluate_transform(t, x, x2)})


def image_transform(image, source="D65", target="A", device="srgb", *, mask=None,
                    white_Y: float = 1.0, clusters: int = WHATIF_CLUSTERS,
                    training: str = "colorchecker",
                    training_share: float = WHATIF_TRAINING_SHARE) -> IlluminantTransform:
    """The what-if transform of an image: a 3×3 ``T_L`` fitted to the reflectance prior's
    predictions of the image's own colours (docs/whatif.md §Images).

    :func:`showroom.colour.whatif.predict_colour` predicts a colour under ``target`` from a
    prior over reflectances, which is not scale-invariant: a shaded pixel would read as a darker
    fabric.  So the image's colours are found first and each is predicted once, at its unshaded
    level: the pixels (of ``mask``, where given) are clustered by CIE chromaticity (k-means,
    at most ``clusters``), and each cluster's colour is its mean chromaticity at the
    :data:`WHATIF_LEVEL_PERCENTILE` percentile of its luminance (the bright end, relative to
    ``white_Y``, the luminance of the image's white; at most :data:`WHATIF_MAX_LEVEL`).  A 3×3
    is then fitted by least squares from those colours to their predictions, each weighted by its
    pixel count, with the ``training`` set's true pairs at ``training_share`` of the weight
    (a quarter where the image has fewer than three colours) so the fit stays determined.  The
    result is applied per pixel like any ``T_L`` (6.12): linear, so shading scales through and
    noise is not amplified.

    ``image`` is ``(..., 3)`` responses of ``device`` (``srgb``: linear sRGB, ``xyz``: CIE XYZ
    1964 10°, ``xyz2``: 1931 2°) under ``source``; cameras are refused.  ``errors`` holds
    ``in_sample`` (on the training pairs) and ``to_prior`` (the fit's distance from the
    predictions it was fitted to).
    """
    dev = get_device(device)
    _observer_of(dev)
    colours, counts = _image_colours(image, mask, dev, white_Y, clusters)
    notes = (f"fitted to {len(colours)} colour(s) of the image (k-means on chromaticity, each "
             f"at the {WHATIF_LEVEL_PERCENTILE:g}th percentile of its luminance) as the "
             "reflectance prior predicts them (docs/whatif.md)",)
    return _fit_to_prior(colours, counts, source, target, dev, training, training_share,
                         f"image + {training}", notes)


def transform_for(source="D65", target="A", device="srgb", method="3x3", training="colorchecker",
                  degree: int = 2, cat: str = "CAT02", *, image=None) -> IlluminantTransform:
    """``T_L`` for a pair of illuminants, from a training set (or CSV of pairs) or a CAT.

    The convenience behind ``showroom transfer --to A`` when no reflectance is known: the default
    is the chapter's 3×3 on the 24 ColorChecker patches for the linear-sRGB device.  In-sample
    errors are measured on the training colours (for ``cat``, on the training set as a test).
    ``whatif`` is :func:`image_transform` of ``image`` (the other methods ignore it; a mask or
    an image white other than Y = 1 go to :func:`image_transform` itself); with no image, of the
    training colours themselves (each one colour, at its own level).
    """
    method = validate_method(method)
    if method == "whatif":
        if image is not None:
            return image_transform(image, source, target, device, training=training)
        dev = get_device(device)
        _observer_of(dev)
        v = _check_pairs(*training_pairs(training, source, target, dev.name))[0]
        note = (f"fitted to the {len(v)} {training} colours as the reflectance prior predicts "
                "them (docs/whatif.md); fit it to an image with image_transform",)
        return _fit_to_prior(_to_xyz(v, dev), np.ones(len(v)), source, target, dev, training,
                             WHATIF_TRAINING_SHARE, str(training), note)
    src_name, tgt_name = resolve_illuminant(source)[0], resolve_illuminant(target)[0]
    v, v2 = training_pairs(training, source, target, device)
    label = str(training)
    if method == "cat":
        t = cat_transform(source, target, device, cat)
        return replace(t, training=label, errors={"in_sample": evaluate_transform(t, v, v2)})
    return fit_transform(v, v2, method, degree, source=src_name, target=tgt_name, device=device,
                         training=label)


# --- evaluation --------------------------------------------------------------------------------


def _stats(d: np.ndarray) -> dict:
    return {"mean": float(np.mean(d)), "max": float(np.max(d)), "median": float(np.median(d))}


def evaluate_transform(transform: IlluminantTransform, v, v2, target=None) -> dict:
    """Errors of a transform on pairs ``V → V2`` (:func:`evaluate_prediction` of its output)."""
    v, v2 = _check_pairs(v, v2)
    return evaluate_prediction(transform.apply(v), v2, transform.device,
                               transform.target if target is None else target)


def evaluate_prediction(pred, v2, device="xyz", target="A") -> dict:
    """Errors of predicted responses against true ones under ``target``, both ``(N, 3)``.

    Returns ``n``, ``rms`` (device units, white = 1) and, where CIELAB can be formed, ``dE94``
    (graphic-arts weights, as the chapter reports it) and ``dE00``, each with mean, max and
    median.  CIELAB is formed with the target's white as the device sees it: ``xyz`` directly;
    ``srgb`` through the RGB→XYZ matrix (2°), no adaptation; a camera through its 3×3
    characterisation on the ColorChecker under the target (XYZ 10°), the same matrix for the
    prediction and the truth.
    """
    colour = colour_science()
    pred, v2 = _check_pairs(pred, v2)
    out: dict[str, Any] = {"n": int(len(pred)), "rms": float(np.sqrt(np.mean((pred - v2) ** 2)))}
    try:
        xyz_p, white = responses_to_XYZ(pred, device, target)
        xyz_r, _ = responses_to_XYZ(v2, device, target)
    except InputError as exc:
        out["note"] = f"no CIELAB: {exc}"
        return out
    wxy = colour.XYZ_to_xy(white)
    lab_p = colour.XYZ_to_Lab(xyz_p / white[1], wxy)
    lab_r = colour.XYZ_to_Lab(xyz_r / white[1], wxy)
    out["dE94"] = _stats(delta_E(lab_p, lab_r, "CIE 1994"))
    out["dE00"] = _stats(delta_E(lab_p, lab_r, "CIE 2000"))
    return out


def other_training_set(name: str) -> str | None:
    """The named training set a transform fitted on ``name`` is tested on out of sample."""
    key = str(name).strip().lower()
    if key not in TRAINING_SETS:
        return None
    return next(k for k in TRAINING_SETS if k != key)
