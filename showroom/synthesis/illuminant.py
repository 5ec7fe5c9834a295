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
  whites: not fitted, a model of the surfaces' shift that needs no training colours.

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

import numpy as np

from ..characterisation.camera import ROOT_POLYNOMIAL_TERMS, root_polynomial_expansion
from ..colour.difference import delta_E
from ..colour.science import colour_science
from ..errors import InputError, fold_name, validate_choice
from ..io.atomic import atomic_path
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
}
_METHOD_ALIASES = {
    "3x3": "3x3", "matrix": "3x3", "linear": "3x3", "tl": "3x3", "6.12": "3x3",
    "root-polynomial": "root-polynomial", "rootpolynomial": "root-polynomial",
    "rp": "root-polynomial", "finlayson2015": "root-polynomial",
    "cat": "cat", "chromatic-adaptation": "cat", "vonkries": "cat", "von-kries": "cat",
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
        if isinstance(data, (str, bytes)):
            try:
                data = json.loads(data)
            except ValueError as exc:
                raise InputError(f"not JSON ({exc.msg} at line {exc.lineno})", path) from None
        if not isinstance(data, dict) or data.get("format") != _FORMAT:
            raise InputError(f"not a {_FORMAT} (no \"format\": \"{_FORMAT}\")", path)
        try:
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
        except InputError as exc:
            raise exc.with_path(path) if path is not None else exc
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"malformed illuminant transform ({exc.__class__.__name__}: {exc})",
                             path) from None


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
    with atomic_path(path) as tmp:
        tmp.write_text(transform.to_json() + "\n", encoding="utf-8")


# --- fitting -----------------------------------------------------------------------------------


def _check_pairs(v, v2) -> tuple[np.ndarray, np.ndarray]:
    v = np.asarray(v, dtype=np.float64)
    v2 = np.asarray(v2, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != 3 or v.shape != v2.shape:
        raise InputError(
            "training colours must be two (N, 3) arrays of the same N, not "
            f"{v.shape} and {v2.shape}"
        )
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(v2))):
        raise InputError("training colours contain NaN or infinite values")
    return v, v2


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


def transform_for(source="D65", target="A", device="srgb", method="3x3", training="colorchecker",
                  degree: int = 2, cat: str = "CAT02") -> IlluminantTransform:
    """``T_L`` for a pair of illuminants, from a training set (or CSV of pairs) or a CAT.

    The convenience behind ``showroom transfer --to A`` when no reflectance is known: the default
    is the chapter's 3×3 on the 24 ColorChecker patches for the linear-sRGB device.  In-sample
    errors are measured on the training colours (for ``cat``, on the training set as a test).
    """
    method = validate_method(method)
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
    out = {"n": int(len(pred)), "rms": float(np.sqrt(np.mean((pred - v2) ** 2)))}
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
