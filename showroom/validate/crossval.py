"""Cross-validation against physical renders (docs/architecture.md §Cross-validation).

Physical renders are the ground truth that no formula here wrote: Mitsuba 3 integrates the scene's
spectra (dye reflectances, CIE illuminants) along light paths, and the image pipeline must predict
what it renders.  Four experiments, one module each:

* :mod:`.crossval_cups` — the chapter's Table 6.3: four plastic cups, every target colour
  synthesised from every source through the dichromatic pipeline, mean ΔE94 against the rendered
  target, beside the Monte-Carlo noise floor;
* :mod:`.crossval_whatif` — the illuminant what-if: A and FL11 predicted from the D65 render by the
  3×3 ``T_L`` (6.12), root-polynomial, CAT02 and the spectral route, ΔE00 against the renders;
* :mod:`.crossval_fabric` — 2-D, the β = 0 sanity check: an α·R swatch rendered in two dyes, the
  2-D mapping X → Y (``linear`` is exact there by construction);
* :mod:`.crossval_yarn` — 2-D against yarn-level renders (fibre curves, light that meets the dye
  more than once): woven and knitted swatches in several dyes, every method and the dichromatic
  transfer;
* :func:`patches_experiment` — the renderer's own colorimetry (flat ColorChecker patches).

The device is linear sRGB computed from the rendered XYZ with no white adaptation (a camera with a
fixed D65 white balance: the ``srgb`` device of :mod:`showroom.synthesis.spectral`), scaled so
that the scene's white (:func:`scene_light`) has Y = 1.  :func:`run_crossval` runs everything and
returns a :class:`CrossvalResult` (a JSON-ready summary and the images for the report).
"""

from __future__ import annotations

import sys
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from ..assets.yarns import FABRICS, LIGHTINGS
from ..errors import InputError
from ..io.bundled import scenes_dir
from ..io.scene_toml import load_scene
from ..render.backends import render_scene
from ..render.mitsuba.patches import patch_check
from ..render.mitsuba.scene import load_mitsuba_scene, translate_scene
from ..render.mitsuba.variants import select_variant
from .crossval_cups import cups_experiment
from .crossval_fabric import fabric_experiment
from .crossval_whatif import whatif_experiment
from .crossval_yarn import YARN_DYES, yarn_experiment

__all__ = [
    "CrossvalSettings",
    "DEFAULT_SETTINGS",
    "QUICK_SETTINGS",
    "settings_for",
    "Renderer",
    "patches_experiment",
    "CrossvalResult",
    "run_crossval",
]

@dataclass(frozen=True)
class CrossvalSettings:
    """What :func:`run_crossval` renders.

    ``size`` ``(width, height)`` and ``spp`` of the cup renders (cups and what-if); ``binning``
    the side of the pixel blocks averaged before comparing (2: 2×2-binned pixels, which quarters
    the Monte-Carlo variance at the cost of resolution); ``seed`` of the renders and
    ``noise_seed`` of the second render of each target that measures the noise floor;
    ``whatif_colourways`` the cups re-lit under ``whatif_illuminants``; the 2-D experiment renders
    weave ``fabric_weave`` of the swatch board in ``fabric_source`` and each of
    ``fabric_targets`` at ``fabric_size`` (square) and ``fabric_spp``; the yarn experiment renders
    ``yarn_fabrics`` under ``yarn_lightings`` at ``yarn_size`` (square) and ``yarn_spp`` with
    ``yarn_depth`` dye interactions (None: the yarn model's), mapping ``yarn_source`` to each of
    ``yarn_targets`` (:data:`~showroom.validate.crossval_yarn.YARN_DYES`); ``patch_spp`` the
    samples of the flat-patch check; ``variant`` the Mitsuba variant (None: automatic).
    """
    size: tuple[int, int] = (192, 192)
    spp: int = 1024
    binning: int = 2
    seed: int = 0
    noise_seed: int = 1
    colourways: tuple[str, ...] = ("red", "green", "blue", "yellow")
    whatif_colourways: tuple[str, ...] = ("red", "yellow")
    whatif_illuminants: tuple[str, ...] = ("A", "FL11")
    fabric_weave: str = "twill"
    fabric_source: str = "madder"
    fabric_targets: tuple[str, ...] = ("indigo", "ochre", "sage")
    fabric_size: int = 128
    fabric_spp: int = 512
    yarn_fabrics: tuple[str, ...] = ("plain", "twill", "satin", "jersey")
    yarn_lightings: tuple[str, ...] = ("scanner", "showroom")
    yarn_source: str = "madder"
    yarn_targets: tuple[str, ...] = ("rust", "wine", "ochre", "indigo", "sage")
    yarn_size: int = 96
    yarn_spp: int = 48
    yarn_depth: int | None = None
    patch_spp: int = 144
    variant: str | None = None
    quick: bool = False

    def __post_init__(self):
        w, h = (int(v) for v in self.size)
        if w < 16 or h < 16:
            raise InputError(f"crossval size {w}x{h}: at least 16x16 pixels")
        if int(self.spp) < 1 or int(self.fabric_spp) < 1 or int(self.patch_spp) < 1:
            raise InputError("samples per pixel must be at least 1")
        if int(self.binning) < 1 or int(self.binning) > min(w, h) // 8:
            raise InputError(f"binning {self.binning}: choose 1 to {min(w, h) // 8} for {w}x{h}")
        if int(self.fabric_size) < 16:
            raise InputError("the fabric renders need at least 16x16 pixels")
        if int(self.seed) == int(self.noise_seed):
            raise InputError("the noise floor needs a second seed different from the first")
        _check_yarn(self)
        object.__setattr__(self, "size", (w, h))

    def to_dict(self) -> dict:
        return asdict(self)


def _check_yarn(st) -> None:

    for what, given, known in (("yarn fabric", st.yarn_fabrics, FABRICS),
                               ("yarn lighting", st.yarn_lightings, LIGHTINGS),
                               ("yarn dye", (st.yarn_source, *st.yarn_targets), YARN_DYES)):
        for v in given:
            if v not in known:
                raise InputError(f"unknown {what} {v!r}; choose one of: {', '.join(known)}")
    if int(st.yarn_size) < 8 or int(st.yarn_spp) < 2:
        raise InputError("the yarn renders need at least 8x8 pixels and 2 samples per pixel")
    if st.yarn_depth is not None and not 1 <= int(st.yarn_depth) <= 16:
        raise InputError(f"yarn depth {st.yarn_depth}: choose 1 to 16 dye interactions")


DEFAULT_SETTINGS = CrossvalSettings()
# Tiny renders for the tests (about 15 s here): structure and coarse bounds only.
QUICK_SETTINGS = CrossvalSettings(size=(64, 64), spp=64, whatif_colourways=("red",),
                                  fabric_targets=("indigo",), fabric_size=48, fabric_spp=64,
                                  yarn_fabrics=("twill",), yarn_targets=("rust",), yarn_size=24,
                                  yarn_spp=4, yarn_depth=3, quick=True)


def settings_for(quick: bool = False, **overrides) -> CrossvalSettings:
    """The default (or quick) settings with ``overrides`` (``None`` values ignored)."""
    base = QUICK_SETTINGS if quick else DEFAULT_SETTINGS
    changes = {k: v for k, v in overrides.items() if v is not None}
    return replace(base, **changes) if changes else base


# --- rendering ----------------------------------------------------------------------------------


class Renderer:
    """Renders for the experiments through :func:`showroom.render.backends.render_scene`, with one
    progress bar (tqdm on stderr) over all of them and the render time summed."""
    def __init__(self, settings: CrossvalSettings, total: int, progress: bool | None = True):
        from tqdm import tqdm

        self.settings = settings
        self.seconds = 0.0
        self.count = 0
        self.variant = None
        disable = (not sys.stderr.isatty()) if progress is None else not progress
        self.bar = tqdm(total=total, desc="crossval", unit="render", file=sys.stderr,
                        disable=disable, leave=False)

    def xyz(self, scene, label: str, **options) -> np.ndarray:
        """``render_scene(scene, **options)``'s XYZ ``(H, W, 3)`` float64."""
        self.bar.set_postfix_str(label, refresh=False)
        t0 = time.perf_counter()
        if options.get("backend", "mitsuba") == "mitsuba":
            # one loaded scene while the experiments change only dyes, textures and lights
            if getattr(self, "session", None) is None:
                from ..render.mitsuba.session import MitsubaSession

                self.session = MitsubaSession()
            options = {**options, "session": self.session}
        result = render_scene(scene, variant=self.settings.variant, progress=False, **options)
        self.seconds += time.perf_counter() - t0
        self.count += 1
        self.variant = result.variant
        self.bar.update(1)
        return np.asarray(result.xyz, dtype=np.float64)

    def coverage(self, scene, obj: str, size, spp: int = 16) -> dict:
        """Per-pixel coverage, position and normal of object ``obj`` alone (box filter): Mitsuba's
        ``aov`` integrator over the scene without its lights and other objects.  Returns
        ``{"alpha": (H, W), "position": (H, W, 3), "normal": (H, W, 3)}``, position and normal
        averaged over the covered samples."""
        import mitsuba as mi


        self.bar.set_postfix_str(f"mask {obj}", refresh=False)
        t0 = time.perf_counter()
        select_variant(self.settings.variant)
        w, h = size
        d = translate_scene(scene.only(obj), spp=spp, size=(w, h), importance=False).scene_dict
        d = {k: v for k, v in d.items() if not k.startswith("light_")}
        d["integrator"] = {"type": "aov", "aovs": "pp:position,nn:geo_normal",
                           "integrator": {"type": "direct"}}
        # Box filter: a pixel's alpha is the share of its own samples that hit the object.
        d["camera"]["film"] = {"type": "hdrfilm", "width": int(w), "height": int(h),
                               "pixel_format": "rgba", "rfilter": {"type": "box"}}
        loaded = load_mitsuba_scene(d, self.settings.variant)
        img = np.asarray(mi.render(loaded, spp=spp, seed=0), dtype=np.float64)
        self.seconds += time.perf_counter() - t0
        self.bar.update(1)
        alpha = img[..., 3]
        safe = np.maximum(alpha, 1e-12)[..., None]
        return {"alpha": alpha, "position": img[..., 4:7] / safe, "normal": img[..., 7:10] / safe}

    def close(self) -> None:
        self.bar.close()


# --- d. the renderer's own colorimetry ----------------------------------------------------------


def patches_experiment(settings: CrossvalSettings, renderer: Renderer,
                       illuminants=("A", "D65", "FL11")) -> dict:
    """:func:`showroom.render.mitsuba.patches.patch_check`: the 24 ColorChecker reflectances as
    flat head-on patches under each illuminant against colour-science's XYZ (ΔE00)."""
    select_variant(settings.variant)
    out = {"illuminants": {}, "spp": settings.patch_spp}
    for ill in illuminants:
        renderer.bar.set_postfix_str(f"patches {ill}", refresh=False)
        t0 = time.perf_counter()
        r = patch_check((ill,), spp=settings.patch_spp, variant=settings.variant)
        renderer.seconds += time.perf_counter() - t0
        renderer.bar.update(1)
        out["illuminants"][ill] = r["illuminants"][ill]
        out.update({k: r[k] for k in ("film", "observer", "size", "variant")})
    out["max_dE00"] = max(max(e["max_dE00"], e["white_dE00"])
                          for e in out["illuminants"].values())
    out["mean_dE00"] = float(np.mean([e["mean_dE00"] for e in out["illuminants"].values()]))
    out["reference"] = "colour-science sd_to_XYZ (ASTM E308), ColorChecker N Ohta"
    return out


# --- everything ---------------------------------------------------------------------------------


@dataclass
class CrossvalResult:
    """``summary`` (JSON-ready: settings, cups, whatif, fabric, patches, timings) and
    ``images``: per experiment, the arrays the report shows (device linear sRGB, ΔE maps, masks)."""
    summary: dict
    images: dict = field(default_factory=dict)


def _render_count(settings: CrossvalSettings) -> int:
    cups = 1 + 2 * len(settings.colourways)
    whatif = len(settings.whatif_colourways) * len(settings.whatif_illuminants)
    whatif += sum(c not in settings.colourways for c in settings.whatif_colourways)
    fabric = 1 + 2 * len(settings.fabric_targets)
    depth = settings.yarn_depth
    if depth is None:
        from ..assets.yarns import DEFAULT_MODEL

        depth = DEFAULT_MODEL.depth
    yarn = len(settings.yarn_fabrics) * len(settings.yarn_lightings) * 2 * (int(depth) + 1)
    return cups + whatif + fabric + yarn + 3


def run_crossval(settings: CrossvalSettings = DEFAULT_SETTINGS, progress: bool | None = True,
                 scenes: str | Path | None = None) -> CrossvalResult:
    """Run the four experiments (cups, what-if, 2-D fabric, patches) and summarise them.

    ``scenes`` is the folder with ``cups.toml`` and ``swatch-board.toml`` (default the project's
    ``scenes/``).  The summary's ``cups`` holds at least ``offdiag_mean``, ``offdiag_max`` and
    ``noise_floor``, ``patches`` holds ``max_dE00``.
    """
    folder = Path(scenes) if scenes is not None else scenes_dir()
    t0 = time.perf_counter()
    variant = select_variant(settings.variant)
    cups_scene = load_scene(folder / "cups.toml")
    board = load_scene(folder / "swatch-board.toml")
    renderer = Renderer(settings, _render_count(settings), progress)
    timings = {}
    try:
        t = time.perf_counter()
        cups, cups_images, cache = cups_experiment(cups_scene, settings, renderer)
        timings["cups"] = time.perf_counter() - t
        t = time.perf_counter()
        whatif, whatif_images = whatif_experiment(cups_scene, settings, renderer, cache)
        timings["whatif"] = time.perf_counter() - t
        t = time.perf_counter()
        fabric, fabric_images = fabric_experiment(board, settings, renderer)
        timings["fabric"] = time.perf_counter() - t
        t = time.perf_counter()
        yarn, yarn_images = yarn_experiment(settings, renderer)
        timings["yarn"] = time.perf_counter() - t
        t = time.perf_counter()
        patches = patches_experiment(settings, renderer)
        timings["patches"] = time.perf_counter() - t
    finally:
        renderer.close()
    timings["render"] = renderer.seconds
    timings["total"] = time.perf_counter() - t0
    summary = {
        "settings": settings.to_dict(),
        "variant": variant,
        "device": "linear sRGB of the rendered XYZ (IEC 61966-2-1 matrix, no white adaptation), "
                  "the scene's white at Y = 1",
        "cups": cups,
        "whatif": whatif,
        "fabric": fabric,
        "yarn": yarn,
        "patches": patches,
        "renders": renderer.count,
        "timings_s": {k: round(v, 3) for k, v in timings.items()},
    }
    return CrossvalResult(summary, {"cups": cups_images, "whatif": whatif_images,
                                    "fabric": fabric_images, "yarn": yarn_images})
