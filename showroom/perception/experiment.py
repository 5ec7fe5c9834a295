"""Psychophysics kit for texture and perceived colour difference (Shen & Xin §6.4.2, Fig. 6.8).

The chapter's experiment, as built here:

* **stimuli** — five colour centres × textures × lightness pairs: a *standard* at the centre and a
  *sample* differing from it by ``ΔL* = ±5`` (other steps on request).  A textured patch is the
  2-D linear mapping of a weave to the colour, in linear light (docs/architecture.md §Shading): ``XYZ(p) = α(p)·XYZ``
  with ``α`` the weave's body coefficient (:func:`showroom.assets.weaves.weave_maps`, mean 1, so
  the patch's mean colour — what a large-aperture instrument reads — is the specified colour).
  A texture's contrast is ``α^s / mean(α^s)`` for a strength ``s`` (0: flat, 1: the weave as
  generated); where the lighter patch of a pair would leave the screen's gamut, ``s`` is lowered
  until it fits (recorded per colour centre, never silently clipped).  XYZ becomes drive values
  through a display profile (:mod:`showroom.characterisation.display`), or through sRGB
  (IEC 61966-2-1) when none is given, and the design says which;
* **grey scale** — the nine ISO 105-A02 pairs, rendered as neutral patches through the same
  screen: the first chip of every pair is neutral grey of ``Y = 12`` (ISO 105-A02), the
  second lighter by the step's ΔE*ab; the colour differences *as displayed* (after 8-bit
  quantisation) are recorded and are what the grade → ΔV polynomial is fitted on;
* **texture strength** — ``W_Y`` (6.5) of every displayed patch, measured on its device code
  values as the chapter did (:func:`showroom.texture.analysis.analyse_texture`);
* **order** — every observer grades every pair ``repeats`` times, once per sitting; within a
  sitting the order and the side the sample is shown on are random, from a generator seeded by
  the design's seed and the observer's id (:func:`trial_order`), so a session can be resumed
  and re-created.

Analysis (:func:`analyse_experiment`): a grade ``G`` becomes ``ΔV = P(G)`` through the
third-order polynomial fitted to the displayed grey-scale steps (§6.4.2,
:func:`showroom.perception.greyscale.fit_grade_polynomial`); ``ΔV_t,W`` (6.7) is the mean over
observers and repeats; ``K_W`` (6.8) the ratio of a textured pair's ΔV_t,W to the flat pair's of
the same centre and ``|ΔL*|`` (both signs pooled); the Table 6.2 slopes are straight lines of
``K_W`` and ``ΔV_t,W`` against ``W_Y``, pooled and per centre; observer accuracy is PF/3 (6.6)
of an observer's ΔV against the panel mean, repeatability PF/3 between an observer's sittings.

The kit's parts: this module (the stimuli, the design file), :mod:`.experiment_screens` (CIELAB
→ drive values), :mod:`.experiment_answers` (order and answers) and :mod:`.experiment_analysis`
(the analysis and its figures).

The colour centres: the chapter's Table 6.1 values were not available to this project; the five
CIE-recommended colour-difference centres are used instead (:data:`COLOUR_CENTRES_LAB`).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import shutil
import tempfile
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from ..version import __version__
from ..assets.weaves import pattern_stem
from ..assets.weave_surface import weave_maps
from ..assets.weave_patterns import weave_matrix
from ..colour.difference import delta_E
from ..errors import InputError
from ..io.images import write_image
from ..io.jsonio import write_json
from ..texture.analysis import analyse_texture

# The answers and the analysis live in their own modules; their names stay importable here.
from .experiment_answers import (
    trial_order,
    validate_observer,
)
from .experiment_screens import in_gamut, ProfileScreen, SRGBScreen
from .greyscale import ISO_105_A02_SOURCE, ISO_105_A02_STEPS, grade_label

__all__ = [
    "EXPERIMENT_FORMAT",
    "COLOUR_CENTRES_LAB",
    "COLOUR_CENTRES_SOURCE",
    "DEFAULT_TEXTURES",
    "GREY_SCALE_REFERENCE_Y",
    "WEB_FILES",
    "TextureSpec",
    "parse_texture",
    "parse_centres",
    "allowed_grades",
    "ExperimentOptions",
    "generate_experiment",
    "load_design",
]

EXPERIMENT_FORMAT = "showroom psychophysics experiment"
# The five CIE-recommended colour-difference centres (CIE 1978 guidelines, Robertson, Color Res.
# Appl. 3, 149-151; also the centres of Witt's and of the CIE TC 1-29 data), rounded to whole
# units.  Stand-ins for the chapter's Table 6.1, which this project does not have.
COLOUR_CENTRES_LAB = {
    "grey": (62.0, 0.0, 0.0),
    "red": (44.0, 37.0, 23.0),
    "yellow": (87.0, -7.0, 47.0),
    "green": (56.0, -32.0, 0.0),
    "blue": (36.0, 5.0, -31.0),
}
COLOUR_CENTRES_SOURCE = (
    "the five CIE-recommended colour-difference centres (CIE 1978; Robertson, Color Res. Appl. 3, "
    "149), rounded: stand-ins for Shen & Xin's Table 6.1, whose values were not available"
)
# Flat, then four weaves of rising strength: W_Y (6.5) of about 13, 23, 36 and 54 code values on
# the grey centre (measured when this default was chosen; the design records the actual values).
DEFAULT_TEXTURES = ("flat", "plain@0.5", "twill@1.0", "satin@1.5", "rhomb@2.0")
DEFAULT_STEPS = (5.0,)  # |ΔL*| of the pairs: the chapter's ±5 L*
# ISO 105-A02: the first chip of each grey-scale pair is neutral grey of Y = 12 ± 1.
GREY_SCALE_REFERENCE_Y = 0.12
# The page's surround: a neutral mid grey, as a viewing booth's (ISO 3664 asks for a neutral
# surround; L* 50 is this project's choice).
BACKGROUND_LAB = (50.0, 0.0, 0.0)
WEB_FILES = ("index.html", "app.js", "style.css")
_WEB_DIR = Path(__file__).with_name("web")
_STRENGTH_ITERATIONS = 30  # bisection steps for the gamut-limited strength (2^-30 of s)


# --- textures and centres -----------------------------------------------------------------------


@dataclass(frozen=True)
class TextureSpec:
    """A texture of the experiment: ``flat`` or a weave at a contrast strength ``s``."""
    id: str
    pattern: str | None  # None: flat
    strength: float = 0.0

    @property
    def flat(self) -> bool:
        return self.pattern is None

    def text(self) -> str:
        return "flat" if self.flat else f"{self.pattern}@{self.strength:g}"


def parse_texture(text: str) -> TextureSpec:
    """``flat``, ``PATTERN[@STRENGTH]`` or ``ID=PATTERN[@STRENGTH]`` (a weave of
    :data:`showroom.assets.weaves.WEAVES`, strength ``s ≥ 0``, default 1)."""
    raw = str(text).strip()
    ident, sep, rest = raw.partition("=")
    if not sep:
        ident, rest = "", raw
    pattern, _, strength = rest.strip().partition("@")
    pattern = pattern.strip().lower()
    if pattern == "flat":
        if strength:
            raise InputError(f"texture {raw!r}: a flat texture has no strength")
        return TextureSpec(ident.strip() or "flat", None, 0.0)
    try:
        s = float(strength) if strength else 1.0
    except ValueError:
        raise InputError(f"texture {raw!r}: the strength after '@' must be a number") from None
    if not (math.isfinite(s) and s > 0):
        raise InputError(f"texture {raw!r}: the strength must be a positive number")
    weave_matrix(pattern)  # validates the weave, listing the choices
    ident = ident.strip() or pattern_stem(pattern)
    if not re.fullmatch(r"[a-z0-9][a-z0-9_-]{0,31}", ident):
        raise InputError(f"texture id {ident!r}: use lower-case letters, digits, '-' and '_'")
    return TextureSpec(ident, pattern, s)


def parse_centres(items: Iterable[str] | None = None) -> dict[str, tuple[float, float, float]]:
    """Colour centres: names of :data:`COLOUR_CENTRES_LAB` or ``NAME=L,a,b`` (default all five)."""
    if items is None:
        return dict(COLOUR_CENTRES_LAB)
    out = {}
    for item in items:
        raw = str(item).strip()
        name, sep, lab = raw.partition("=")
        name = name.strip().lower()
        if not re.fullmatch(r"[a-z0-9][a-z0-9_-]{0,31}", name):
            raise InputError(f"colour centre {raw!r}: use a name of letters, digits, '-', '_'")
        if sep:
            try:
                values = tuple(float(v) for v in lab.split(","))
            except ValueError:
                values = ()
            if len(values) != 3 or not all(math.isfinite(v) for v in values) or \
                    not 0 <= values[0] <= 100:
                raise InputError(f"colour centre {raw!r}: expected NAME=L,a,b with L in 0-100")
        elif name in COLOUR_CENTRES_LAB:
            values = COLOUR_CENTRES_LAB[name]
        else:
            raise InputError(f"unknown colour centre {name!r}; choose from "
                             f"{', '.join(COLOUR_CENTRES_LAB)} or give NAME=L,a,b")
        if name in out:
            raise InputError(f"colour centre {name!r} is named twice")
        out[name] = values
    if not out:
        raise InputError("no colour centres given")
    return out


def allowed_grades(step: float = 0.5) -> list[float]:
    """Grades an observer may give: 1 … 5 in ``step`` (0.5: the grey scale's half steps)."""
    if step not in (0.5, 0.25):
        raise InputError(f"the grade step must be 0.5 (the grey scale's steps) or 0.25, "
                         f"not {step!r}")
    return [float(g) for g in np.arange(1.0, 5.0 + 1e-9, step)]


def _grade_label(g: float) -> str:

    return grade_label(g) if (2 * g) == int(2 * g) else f"{g:g}"


def _alpha_at_strength(alpha: np.ndarray, s: float) -> np.ndarray:
    if s == 0:
        return np.ones_like(alpha)
    a = np.power(np.maximum(alpha, 0.0), s)
    return a / a.mean()


# --- generation ---------------------------------------------------------------------------------


def _nearest_uniform_codes(screen, lab) -> np.ndarray:
    """The 8-bit codes ``(3,)`` whose displayed colour is nearest (ΔE*ab) to ``lab``: the rounded
    codes and their 26 neighbours are tried, since rounding each channel alone can miss by a
    quarter of a CIELAB unit at 8 bits."""
    xyz = np.asarray(screen.Lab_to_XYZ(np.asarray(lab, dtype=np.float64)))
    c0 = screen.codes(screen.scalars(xyz)).astype(np.int64)
    steps = np.stack(np.meshgrid(*([np.arange(-1, 2)] * 3), indexing="ij"), -1).reshape(-1, 3)
    grid = np.clip(c0 + steps, 0, 255)
    shown = np.asarray(screen.XYZ_to_Lab(screen.displayed_XYZ(grid)))
    err = np.linalg.norm(shown - np.asarray(lab, dtype=np.float64), axis=-1)
    return grid[int(np.argmin(err))].astype(np.uint8)


def _patch(screen, lab, alpha) -> tuple[np.ndarray, int, np.ndarray]:
    """``α·XYZ(lab)`` on the screen: 8-bit codes, clipped-pixel count, displayed mean CIELAB.

    A uniform patch (constant α) takes the codes nearest in CIELAB (:func:`_nearest_uniform_codes`).
    """
    xyz = np.asarray(screen.Lab_to_XYZ(np.asarray(lab, dtype=np.float64)))
    s = screen.scalars(alpha[..., None] * xyz)
    clipped = int(np.count_nonzero(~in_gamut(s)))
    if np.ptp(alpha) == 0 and alpha.flat[0] == 1:
        codes = np.broadcast_to(_nearest_uniform_codes(screen, lab), s.shape).copy()
    else:
        codes = screen.codes(s)
    shown = screen.XYZ_to_Lab(screen.displayed_XYZ(codes).reshape(-1, 3).mean(axis=0))
    return codes, clipped, np.asarray(shown)


def _fitting_strength(screen, labs, alphas, s: float) -> float:
    """The largest strength ``≤ s`` at which every pixel of every patch is in gamut.

    The screen's scalars are affine in XYZ, so a patch fits when its darkest and lightest α do.
    """
    extremes = []
    for lab in labs:
        xyz = np.asarray(screen.Lab_to_XYZ(np.asarray(lab, dtype=np.float64)))
        extremes.append(xyz)

    def fits(strength: float) -> bool:
        for alpha in alphas:
            a = _alpha_at_strength(alpha, strength)
            lo, hi = float(a.min()), float(a.max())
            for xyz in extremes:
                if not in_gamut(screen.scalars(np.array([lo * xyz, hi * xyz]))).all():
                    return False
        return True

    if fits(s):
        return s
    lo, hi = 0.0, s
    for _ in range(_STRENGTH_ITERATIONS):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return lo


def _delta_E(a, b) -> dict:

    return {m: float(delta_E(np.asarray(a), np.asarray(b), m)) for m in ("CIE 1976", "CIE 2000")}


def _W_Y(codes) -> float:

    return float(analyse_texture(codes.astype(np.float64) / 255.0).W_Y)


def _step_tag(d: float) -> str:
    return ("p" if d > 0 else "m") + f"{abs(d):g}".replace(".", "_")


def _design_id(design: dict) -> str:
    key = json.dumps([design["seed"], design["repeats"], design["grades"],
                      [p["id"] for p in design["pairs"]]], sort_keys=True)
    return hashlib.sha256(key.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class ExperimentOptions:
    """What an experiment shows and how: ``centres`` a dict name → CIELAB or names
    (:func:`parse_centres`; ``None``: all built-in centres); ``textures`` texture specs or their
    text (:func:`parse_texture`); ``steps`` the ``|ΔL*|`` of the pairs (each gives a lighter and
    a darker sample); ``repeats`` sittings per observer; ``seed`` of the weaves and the trial
    orders; ``size`` the patch side in pixels; ``yarn_px`` the weave's yarn pitch in pixels;
    ``grade_step`` between the grades offered; ``observers`` ids whose trial orders are written
    into the design (any other id gets its order from the seed when it starts); ``blank_ms``
    the blank screen between trials."""
    centres: Iterable[str] | dict | None = None
    textures: Sequence[str | TextureSpec] = DEFAULT_TEXTURES
    steps: Sequence[float] = DEFAULT_STEPS
    repeats: int = 2
    seed: int = 0
    size: int = 160
    yarn_px: float = 10.0
    grade_step: float = 0.5
    observers: Iterable[str] = ()
    blank_ms: int = 500


def generate_experiment(
    folder: str | Path,
    options: ExperimentOptions = ExperimentOptions(),
    *,
    display: Any = None,
    display_source: str = "",
    progress: Callable[..., Any] | None = None,
) -> dict:
    """Write an experiment into ``folder`` (new or empty) and return its design.

    ``folder`` receives ``design.json``, ``images/`` (8-bit PNG drive values: ``std_*`` standards,
    ``smp_*`` samples, ``grey_*`` grey-scale pairs), the page (``index.html``, ``app.js``,
    ``style.css``) and an empty ``answers/``.  ``options`` (:class:`ExperimentOptions`) says what
    it shows; ``display`` is a :class:`~showroom.characterisation.display.DisplayProfile`
    (``None``: sRGB, with a note).  Everything is built in a temporary folder beside ``folder``
    and renamed into place at the end.
    """
    folder = Path(folder)
    if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
        raise InputError("the experiment folder exists and is not empty; choose a new one "
                         "(answers already collected are never overwritten)", folder)
    grades, centre_labs, specs, step_values = _checked(options)
    observers = list(options.observers)
    screen = SRGBScreen() if display is None else ProfileScreen(display, display_source)
    notes = _screen_notes(centre_labs, screen, sRGB=display is None)
    size, seed = options.size, options.seed
    weaves = {}
    for k, t in enumerate(specs):
        if not t.flat:  # standard and sample are two pieces of the same cloth: two seeds
            weaves[t.id] = tuple(
                weave_maps(t.pattern, (size, size), yarn_px=options.yarn_px,
                           seed=seed + 1000 * k + j).alpha for j in (0, 1))

    parent = folder.parent
    parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{folder.name}.partial-", dir=parent))
    try:
        (stage / "images").mkdir()
        (stage / "answers").mkdir()
        design = _build(stage, screen, centre_labs, specs, weaves, step_values, size, progress)
        design.update({
            "format": EXPERIMENT_FORMAT,
            "version": 1,
            "generator": f"showroom {__version__} (showroom.perception.experiment)",
            "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "seed": int(seed),
            "repeats": int(options.repeats),
            "grade_step": float(options.grade_step),
            "grades": grades,
            "grade_labels": [_grade_label(g) for g in grades],
            "blank_ms": int(options.blank_ms),
            "patch_px": int(size),
            "yarn_px": float(options.yarn_px),
            "screen": screen.describe(),
            "notes": notes + design.pop("_notes"),
        })
        design["id"] = _design_id(design)
        design["order"] = {
            "method": "per observer: numpy PCG64 seeded by (seed, first 8 bytes of SHA-256 of the "
                      "observer id); each sitting a random permutation of the pairs and a random "
                      "side for the sample",
            "seed": int(seed),
            "orders": {name: trial_order(design, name) for name in observers},
        }
        _write_folder(stage, design, folder)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    return design


def _checked(options: ExperimentOptions):
    """The options checked: ``(grades, centre CIELAB by name, texture specs, ΔL* steps largest
    first)``; bad values raise :class:`InputError`."""
    repeats, size, blank_ms = options.repeats, options.size, options.blank_ms
    if int(repeats) != repeats or not 1 <= repeats <= 10:
        raise InputError(f"repeats must be a whole number 1-10, not {repeats!r}")
    if int(size) != size or not 16 <= size <= 2048:
        raise InputError(f"the patch size must be 16-2048 pixels, not {size!r}")
    if int(blank_ms) != blank_ms or not 0 <= blank_ms <= 10000:
        raise InputError(f"the blank interval must be 0-10000 ms, not {blank_ms!r}")
    grades = allowed_grades(options.grade_step)
    centres = options.centres
    centre_labs = centres if isinstance(centres, dict) else parse_centres(centres)
    specs = [t if isinstance(t, TextureSpec) else parse_texture(t) for t in options.textures]
    ids = [t.id for t in specs]
    if len(set(ids)) != len(ids):
        raise InputError(f"textures {', '.join(ids)}: an id is used twice; name them ID=PATTERN")
    if sum(t.flat for t in specs) != 1:
        raise InputError("the textures must include exactly one 'flat' (the solid reference "
                         "pair that K_W (6.8) divides by)")
    try:
        step_values = sorted({float(s) for s in options.steps}, reverse=True)
    except (TypeError, ValueError):
        raise InputError("the ΔL* steps must be numbers") from None
    if not step_values or not all(math.isfinite(s) and 0 < s <= 20 for s in step_values):
        raise InputError("each ΔL* step must be a number in (0, 20]")
    for name in options.observers:
        validate_observer(name)
    return grades, centre_labs, specs, step_values


def _screen_notes(centre_labs, screen, *, sRGB: bool) -> list[str]:
    """Where the centres come from and what the screen needs during the experiment."""
    builtin = [c for c, v in centre_labs.items()
               if tuple(v) == COLOUR_CENTRES_LAB.get(c)]
    notes = []
    if builtin:
        notes.append(f"colour centres {', '.join(builtin)}: {COLOUR_CENTRES_SOURCE}")
    if len(builtin) < len(centre_labs):
        notes.append("colour centres " + ", ".join(c for c in centre_labs if c not in builtin)
                     + ": CIELAB given by the user")
    if sRGB:
        notes.append(screen.describe()["note"])
    notes.append("drive values reach the screen unchanged only without browser colour "
                 "management: run Chromium with --force-color-profile=srgb (or the OS with no "
                 "display profile) during the experiment")
    return notes


def _write_folder(stage: Path, design: dict, folder: Path) -> None:
    """The design and the page into the staged folder, then the stage renamed to ``folder``."""
    write_json(stage / "design.json", design)
    for name in WEB_FILES:
        shutil.copyfile(_WEB_DIR / name, stage / name)
    if folder.exists():
        folder.rmdir()  # empty, checked above
    os.replace(stage, folder)


def _build(stage: Path, screen, centre_labs, specs, weaves, steps, size, progress) -> dict:
    """The stimuli written into ``stage/images`` and the design's records of them."""
    notes: list[str] = []

    def write(name: str, codes: np.ndarray) -> str:
        write_image(stage / "images" / name, codes, bit_depth="uint8", encoding="srgb")
        return f"images/{name}"

    textures = {t.id: {"kind": "flat" if t.flat else "weave", "pattern": t.pattern,
                       "strength_requested": t.strength, "strength_by_centre": {},
                       "W_Y_by_centre": {}} for t in specs}
    pairs = []
    jobs = [(c, t) for c in centre_labs for t in specs]
    for centre, t in (jobs if progress is None else progress(jobs)):
        cloth = (np.ones((size, size)), np.ones((size, size))) if t.flat else weaves[t.id]
        pairs += _centre_pairs(screen, centre, np.asarray(centre_labs[centre], dtype=np.float64),
                               t, cloth, steps, write, textures[t.id], notes)
    for entry in textures.values():
        entry["W_Y"] = float(np.mean(list(entry["W_Y_by_centre"].values())))
    bg_codes, _, bg_shown = _patch(screen, np.asarray(BACKGROUND_LAB), np.ones((1, 1)))
    return {
        "centres": {c: {"Lab": list(v)} for c, v in centre_labs.items()},
        "centres_source": COLOUR_CENTRES_SOURCE,
        "Lab_reference": "CIELAB relative to the screen's white",
        "textures": textures,
        "steps": steps,
        "pairs": pairs,
        "grey_scale": _grey_scale(screen, size, write),
        "background": {"Lab": list(BACKGROUND_LAB), "drive": bg_codes[0, 0].tolist(),
                       "displayed_Lab": bg_shown.tolist()},
        "_notes": notes,
    }


def _centre_pairs(screen, centre, lab0, t, cloth, steps, write, entry, notes) -> list:
    """The standard of one centre in one texture and its samples ``±step`` in L*, written
    (``cloth`` the two pieces' weave α maps, ones for the flat texture); the texture's ``entry``
    gets the strength and W_Y used, ``notes`` what was lowered or clipped."""
    samples = [(d, lab0 + np.array([d, 0.0, 0.0])) for s in steps for d in (s, -s)]
    for d, lab in samples:
        if not 0 <= lab[0] <= 100:
            raise InputError(f"centre {centre}: L* {lab[0]:g} of the ΔL* {d:+g} sample lies "
                             "outside 0-100")
    if t.flat:
        alphas = cloth
        strength = 0.0
    else:
        strength = _fitting_strength(screen, [lab0] + [lab for _, lab in samples],
                                     cloth, t.strength)
        if strength < t.strength:
            notes.append(f"{centre} × {t.id}: strength lowered from {t.strength:g} to "
                         f"{strength:.3f} to keep the lightest pixels in the screen's gamut")
        alphas = tuple(_alpha_at_strength(a, strength) for a in cloth)
    codes, clipped, shown0 = _patch(screen, lab0, alphas[0])
    standard = {"Lab": lab0.tolist(), "image": write(f"std_{centre}_{t.id}.png", codes),
                "displayed_Lab": shown0.tolist(), "clipped_pixels": clipped,
                "W_Y": _W_Y(codes)}
    entry["strength_by_centre"][centre] = strength
    entry["W_Y_by_centre"][centre] = standard["W_Y"]
    pairs = []
    for d, lab in samples:
        # A uniform sample is placed against the standard as displayed (8-bit codes would
        # otherwise put the pair's difference up to ±0.3 off); a textured patch's mean is
        # already within ~0.002 of its target, its pixels' rounding averaging out.
        target = shown0 + (lab - lab0) if t.flat else lab
        codes, clipped_s, shown = _patch(screen, target, alphas[1])
        tag = _step_tag(d)
        sample = {"Lab": lab.tolist(),
                  "image": write(f"smp_{centre}_{t.id}_{tag}.png", codes),
                  "displayed_Lab": shown.tolist(), "clipped_pixels": clipped_s,
                  "W_Y": _W_Y(codes)}
        if clipped or clipped_s:
            notes.append(f"{centre} × {t.id} ΔL* {d:+g}: {clipped + clipped_s} pixel(s) "
                         "outside the screen's gamut, clipped")
        pairs.append({
            "id": f"{centre}-{t.id}-{tag}",
            "centre": centre,
            "texture": t.id,
            "delta_L": float(d),
            "W_Y": standard["W_Y"],
            "standard": standard,
            "sample": sample,
            "delta_E": _delta_E(lab0, lab),
            "delta_E_displayed": _delta_E(shown0, shown),
        })
    return pairs


def _grey_scale(screen, size, write) -> dict:
    """The ISO 105-A02 grey-scale pairs, written, and their record."""
    grey = []
    chip = max(8, size // 3)
    # L* of the reference chip, Y/Y_n = 0.12 (CIE 15:2004 eq. 8.1; above the 0.008856 knee).
    l_ref = 116.0 * GREY_SCALE_REFERENCE_Y ** (1.0 / 3.0) - 16.0
    for step in ISO_105_A02_STEPS:
        ref = np.array([l_ref, 0.0, 0.0])
        ca, _, shown_a = _patch(screen, ref, np.ones((chip, chip)))
        # The second chip is placed against the reference as displayed, so that the pair's
        # displayed difference is as near the step's as 8 bits allow.
        other = shown_a + np.array([step.delta_E, 0.0, 0.0])
        cb, _, shown_b = _patch(screen, other, np.ones((chip, chip)))
        grey.append({
            "id": f"gs-{step.label}",
            "grade": step.grade,
            "label": step.label,
            "delta_E_nominal": step.delta_E,
            "Lab": [ref.tolist(), other.tolist()],
            "displayed_Lab": [shown_a.tolist(), shown_b.tolist()],
            "delta_E_displayed": float(_delta_E(shown_a, shown_b)["CIE 1976"]),
            "image": write(f"grey_{step.label}.png", np.concatenate([ca, cb], axis=1)),
        })
    return {"source": ISO_105_A02_SOURCE,
            "reference_Y": GREY_SCALE_REFERENCE_Y,
            "reference_L": l_ref,
            "chip_px": chip,
            "pairs": grey}


def load_design(folder: str | Path) -> dict:
    """``design.json`` of an experiment folder, checked."""
    path = Path(folder) / "design.json"
    if not Path(folder).is_dir():
        raise InputError("no such experiment folder", folder)
    try:
        design = json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError("no design.json: not an experiment folder (showroom experiment "
                         "generate makes one)", folder) from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"not a readable design ({exc})", path) from None
    if not isinstance(design, dict) or design.get("format") != EXPERIMENT_FORMAT:
        raise InputError(f"not a {EXPERIMENT_FORMAT!r} file", path)
    for key in ("id", "seed", "repeats", "grades", "pairs", "grey_scale", "textures"):
        if key not in design:
            raise InputError(f"design lacks {key!r}", path)
    return design
