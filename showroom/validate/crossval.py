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

from ..assets.yarns import DEFAULT_MODEL, FABRICS, LIGHTINGS, default_cache_dir
from ..errors import InputError
from ..io.bundled import scenes_dir
from ..io.scene_toml import load_scene
from ..render.backends import render_scene
from ..render.mitsuba.patches import patch_check
from ..render.mitsuba.scene import load_mitsuba_scene, translate_scene
from ..render.mitsuba.session import MitsubaSession
from ..render.mitsuba.variants import select_variant
from .crossval_cups import cups_experiment
from .crossval_fabric import fabric_experiment
from .crossval_whatif import FRAME_SPP_SHARE, whatif_experiment
from .crossval_yarn import YARN_DYES, yarn_experiment

__all__ = [
    "CrossvalSettings",
    "NOISE_METHODS",
    "DEFAULT_SETTINGS",
    "FULL_SETTINGS",
    "QUICK_SETTINGS",
    "Picture",
    "second_render_from_halves",
    "CaseProgress",
    "plan_cases",
    "settings_for",
    "Renderer",
    "patches_experiment",
    "CrossvalResult",
    "run_crossval",
]

# How the noise floor is measured (CrossvalSettings.noise).
NOISE_METHODS = {
    "halves": "every render in two half-sample halves; the floor from their difference",
    "seeds": "a second full render of every target at noise_seed",
}


@dataclass(frozen=True)
class CrossvalSettings:
    """What :func:`run_crossval` renders.

    ``size`` ``(width, height)`` and ``spp`` of the cup renders (cups and what-if); ``binning``
    the side of the pixel blocks averaged before comparing (2: 2×2-binned pixels, which quarters
    the Monte-Carlo variance at the cost of resolution); ``seed`` of the renders and
    ``noise_seed`` of the second render of each target that measures the noise floor where
    ``noise`` is ``"seeds"``; ``noise`` ``"halves"`` (the default) takes every render's samples
    in two halves instead and the noise floor from them, at no cost beyond the picture's
    (:meth:`Renderer.picture`); ``crop`` renders only the film window around the cup
    (:func:`~showroom.validate.crossval_cups.cup_window`), the same pixels at the same samples;
    ``whatif_colourways`` the cups re-lit under ``whatif_illuminants``; the 2-D experiment renders
    weave ``fabric_weave`` of the swatch board in ``fabric_source`` and each of
    ``fabric_targets`` at ``fabric_size`` (square) and ``fabric_spp``; the yarn experiment renders
    ``yarn_fabrics`` under ``yarn_lightings`` at ``yarn_size`` (square) and ``yarn_spp`` with
    ``yarn_depth`` dye interactions (None: the yarn model's), mapping ``yarn_source`` to each of
    ``yarn_targets`` (:data:`~showroom.validate.crossval_yarn.YARN_DYES`); ``patch_spp`` the
    samples of the flat-patch check; ``variant`` the Mitsuba variant (None: automatic);
    ``quick`` and ``full`` mark the presets (:data:`QUICK_SETTINGS`, :data:`FULL_SETTINGS`).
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
    noise: str = "halves"
    crop: bool = True
    quick: bool = False
    full: bool = False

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
        if self.noise not in NOISE_METHODS:
            raise InputError(f"noise floor method {self.noise!r}; choose one of: "
                             f"{', '.join(NOISE_METHODS)}")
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
# The default's renders the way they used to be made: the whole frame, and a second full render of
# every target at another seed for the noise floor (twice the cups' samples and more).
FULL_SETTINGS = CrossvalSettings(noise="seeds", crop=False, full=True)
# Tiny renders for the tests (about 15 s here): structure and coarse bounds only.
QUICK_SETTINGS = CrossvalSettings(size=(64, 64), spp=64, whatif_colourways=("red",),
                                  fabric_targets=("indigo",), fabric_size=48, fabric_spp=64,
                                  yarn_fabrics=("twill",), yarn_targets=("rust",), yarn_size=24,
                                  yarn_spp=4, yarn_depth=3, quick=True)


def settings_for(quick: bool = False, full: bool = False, **overrides) -> CrossvalSettings:
    """The default (or quick, or full) settings with ``overrides`` (``None`` values ignored)."""
    if quick and full:
        raise InputError("choose --quick or --full, not both")
    base = QUICK_SETTINGS if quick else FULL_SETTINGS if full else DEFAULT_SETTINGS
    changes = {k: v for k, v in overrides.items() if v is not None}
    return replace(base, **changes) if changes else base


# --- rendering ----------------------------------------------------------------------------------


@dataclass
class Picture:
    """One render of the experiments: ``xyz`` the picture ``(H, W, 3)`` with all its samples and
    ``noise`` a stand-in for a second, independent render of it (same samples, another seed), so
    that ``ΔE(xyz, noise)`` is the Monte-Carlo noise floor as the experiments define it; ``None``
    where it was not asked for.  :meth:`Renderer.picture` says how each is made."""
    xyz: np.ndarray
    noise: np.ndarray | None = None


def second_render_from_halves(xyz, half_a, half_b, n_a: int, n_b: int) -> np.ndarray:
    """A stand-in for a second render of ``xyz`` (the sample-weighted mean of two independent
    halves of ``n_a`` and ``n_b`` samples): ``xyz + k·(a − b)``, ``k = √(2·n_a·n_b)/(n_a + n_b)``.

    With a per-sample variance σ² and N = n_a + n_b, two independent renders of N samples differ by
    variance 2σ²/N, the halves by σ²(1/n_a + 1/n_b) = σ²·N/(n_a·n_b); ``k`` makes the stand-in
    differ from the picture as a second render would (zero mean, variance 2σ²/N), so a ΔE
    between the two is, to first order, the ΔE a second render at another seed gives:
    ``k = 1/√2`` for equal halves, the factor :mod:`.crossval_yarn` divides its halves' ΔE by."""
    n_a, n_b = int(n_a), int(n_b)
    if n_a < 1 or n_b < 1:
        raise ValueError("both halves need samples!")
    k = np.sqrt(2.0 * n_a * n_b) / (n_a + n_b)
    a, b = (np.asarray(h, dtype=np.float64) for h in (half_a, half_b))
    return np.asarray(xyz, dtype=np.float64) + k * (a - b)


class CaseProgress:
    """One line on stderr per finished case: its number, label, seconds, the time since the start
    and an estimate of the time left (the seconds per unit of planned cost measured so far times
    the cost still planned).  ``plan`` maps each case's label to its estimated cost
    (:func:`plan_cases`); a case not in the plan counts with the mean planned cost."""
    def __init__(self, plan: dict, enabled: bool = True, stream=None):
        self.plan = dict(plan)
        self.total = len(self.plan)
        self.left = float(sum(self.plan.values()))
        self.cost_done = 0.0
        self.done = 0
        self.enabled = enabled
        self.stream = stream
        self.t0 = time.perf_counter()

    def case(self, label: str, seconds: float) -> None:
        """Case ``label`` took ``seconds``: count it and print its line."""
        cost = self.plan.pop(label, None)
        if cost is None:
            cost = self.cost_done / self.done if self.done else 1.0
        else:
            self.left = max(self.left - cost, 0.0)
        self.cost_done += cost
        self.done += 1
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.t0
        eta = elapsed / self.cost_done * self.left if self.cost_done > 0 else 0.0
        width = len(str(max(self.total, self.done)))
        print(f"crossval [{self.done:{width}d}/{max(self.total, self.done)}] {label:<28s} "
              f"{seconds:6.1f} s  elapsed {_clock(elapsed)}  ETA {_clock(eta)}",
              file=self.stream or sys.stderr, flush=True)


def _clock(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 60}:{s % 60:02d}"


class Renderer:
    """Renders for the experiments through :func:`showroom.render.backends.render_scene` (one
    :class:`~showroom.render.mitsuba.session.MitsubaSession`: the loaded scene re-dressed between
    colourways and lights), with the render time summed and a line per case on stderr
    (:class:`CaseProgress`; ``plan`` the cases' estimated costs, default ``total`` equal ones;
    ``progress`` None: only when stderr is a terminal)."""
    def __init__(self, settings: CrossvalSettings, total: int = 0, progress: bool | None = True,
                 plan: dict | None = None):
        self.settings = settings
        self.seconds = 0.0
        self.sampling = 0.0  # of which Mitsuba's sampling (mi.render), the rest loads and updates
        self.count = 0
        self.variant = None
        self.session = None
        enabled = sys.stderr.isatty() if progress is None else bool(progress)
        if plan is None:
            plan = {f"render {k + 1}": 1.0 for k in range(int(total))}
        self.progress = CaseProgress(plan, enabled)

    def tick(self, label: str, seconds: float, renders: int = 1) -> None:
        """Count ``renders`` renders of ``seconds`` as the finished case ``label``."""
        self.seconds += seconds
        self.count += renders
        self.progress.case(label, seconds)

    def _render(self, scene, **options):
        if options.get("backend", "mitsuba") == "mitsuba":
            # one loaded scene while the experiments change only dyes, textures and lights
            if self.session is None:
                self.session = MitsubaSession()
            options = {**options, "session": self.session}
        result = render_scene(scene, variant=self.settings.variant, progress=False, **options)
        self.variant = result.variant
        self.sampling += result.timings.get("render", 0.0)
        return result

    def xyz(self, scene, label: str, **options) -> np.ndarray:
        """``render_scene(scene, **options)``'s XYZ ``(H, W, 3)`` float64."""
        t0 = time.perf_counter()
        result = self._render(scene, **options)
        self.tick(label, time.perf_counter() - t0)
        return np.asarray(result.xyz, dtype=np.float64)

    def picture(self, scene, label: str, *, noise: bool = False, crop=None, **options) -> Picture:
        """A :class:`Picture` of ``scene`` (``render_scene`` options; ``crop`` a film window
        ``(x, y, w, h)``).  With ``settings.noise == "halves"`` the picture's samples are taken in
        two halves with their own seeds (every picture, so that the renders an experiment
        compares share their noise as renders of one seed do) and the noise stand-in is
        :func:`second_render_from_halves`; with ``"seeds"`` the picture is one render at
        ``settings.seed`` and the noise a second full render at ``settings.noise_seed``."""
        st = self.settings
        t0 = time.perf_counter()
        extra = {} if crop is None else {"crop": tuple(int(v) for v in crop)}
        if st.noise == "halves":
            r = self._render(scene, seed=st.seed, halves=True, **extra, **options)
            xyz = np.asarray(r.xyz, dtype=np.float64)
            second = None
            if noise:
                (a, b), (na, nb) = r.extra["halves"], r.extra["half_spp"]
                second = second_render_from_halves(xyz, a, b, na, nb)
            self.tick(label, time.perf_counter() - t0)
            return Picture(xyz, second)
        r = self._render(scene, seed=st.seed, more_seeds=(st.noise_seed,) if noise else (),
                         **extra, **options)
        xyz = np.asarray(r.xyz, dtype=np.float64)
        second = np.asarray(r.extra["more_xyz"][0], dtype=np.float64) if noise else None
        self.tick(label, time.perf_counter() - t0, renders=2 if noise else 1)
        return Picture(xyz, second)

    def coverage(self, scene, obj: str, size, spp: int = 16) -> dict:
        """Per-pixel coverage, position and normal of object ``obj`` alone (box filter): Mitsuba's
        ``aov`` integrator over the scene without its lights and other objects.  Returns
        ``{"alpha": (H, W), "position": (H, W, 3), "normal": (H, W, 3)}``, position and normal
        averaged over the covered samples."""
        import mitsuba as mi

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
        t1 = time.perf_counter()
        # Mitsuba's stub types ``seed`` as mi.UInt32; the binding converts a Python int.
        img = np.asarray(mi.render(loaded, spp=spp, seed=0),  # type: ignore[arg-type]
                         dtype=np.float64)
        self.sampling += time.perf_counter() - t1
        self.tick(f"mask {obj}", time.perf_counter() - t0)
        alpha = img[..., 3]
        safe = np.maximum(alpha, 1e-12)[..., None]
        return {"alpha": alpha, "position": img[..., 4:7] / safe, "normal": img[..., 7:10] / safe}

    def close(self) -> None:
        """Drop the loaded scene."""
        if self.session is not None:
            self.session.close()
            self.session = None


# --- d. the renderer's own colorimetry ----------------------------------------------------------


def patches_experiment(settings: CrossvalSettings, renderer: Renderer,
                       illuminants=("A", "D65", "FL11")) -> dict:
    """:func:`showroom.render.mitsuba.patches.patch_check`: the 24 ColorChecker reflectances as
    flat head-on patches under each illuminant against colour-science's XYZ (ΔE00)."""
    select_variant(settings.variant)
    per_illuminant: dict[str, dict] = {}
    out: dict[str, object] = {"illuminants": per_illuminant, "spp": settings.patch_spp}
    for ill in illuminants:
        t0 = time.perf_counter()
        r = patch_check((ill,), spp=settings.patch_spp, variant=settings.variant)
        renderer.tick(f"patches {ill}", time.perf_counter() - t0)
        per_illuminant[ill] = r["illuminants"][ill]
        out.update({k: r[k] for k in ("film", "observer", "size", "variant")})
    out["max_dE00"] = max(max(e["max_dE00"], e["white_dE00"])
                          for e in per_illuminant.values())
    out["mean_dE00"] = float(np.mean([e["mean_dE00"] for e in per_illuminant.values()]))
    out["reference"] = "colour-science sd_to_XYZ (ASTM E308), ColorChecker N Ohta"
    return out


# --- everything ---------------------------------------------------------------------------------


@dataclass
class CrossvalResult:
    """``summary`` (JSON-ready: settings, cups, whatif, fabric, patches, timings) and
    ``images``: per experiment, the arrays the report shows (device linear sRGB, ΔE maps, masks)."""
    summary: dict
    images: dict = field(default_factory=dict)


# Seconds per million samples of each kind of render (2 cores, llvm_ad_spectral, the renders of
# one default run; the yarn's a bounce stack's), and of the cases that cost little else: only the
# progress lines' estimate of the time left depends on them, through their ratios.
_SECONDS_PER_MSAMPLE = {"cup": 0.7, "fabric": 0.65, "yarn": 15.0}
_SECONDS_MASK, _SECONDS_PATCHES, _SECONDS_CACHED_STACK = 3.0, 0.5, 0.1
# The share of the cups' frame the film window holds (cup_window at 192², measured): the planned
# cost of a cropped render, before the mask render has given the window.
_WINDOW_SHARE = 0.4


def _stack_cached(fabric: str, lighting: str, size: int) -> bool:
    """Whether a bounce stack of this fabric, lighting and size is in the yarn cache (any model
    or samples: a guess for the time left, not a promise)."""
    return any(default_cache_dir().glob(f"stack-{fabric}-{lighting}-{int(size)}-*.npz"))


def plan_cases(settings: CrossvalSettings) -> dict:
    """Every case :func:`run_crossval` reports a line for, in order, with its estimated seconds:
    the cups' mask and colours, the what-if renders, the fabric renders, the yarn stacks and the
    flat patches (:class:`CaseProgress`)."""
    w, h = settings.size
    share = _WINDOW_SHARE if settings.crop else 1.0
    seconds = lambda kind, px, spp: _SECONDS_PER_MSAMPLE[kind] * px * spp / 1e6  # noqa: E731
    twice = 1 if settings.noise == "halves" else 2
    cup = seconds("cup", w * h * share, settings.spp)
    plan = {"mask cup": _SECONDS_MASK}
    plan.update({f"cup {c}": twice * cup for c in settings.colourways})
    frame = seconds("cup", w * h, settings.spp) * FRAME_SPP_SHARE
    for c in settings.whatif_colourways:
        if c not in settings.colourways:
            plan[f"what-if {c} D65"] = cup
        if settings.crop:
            plan[f"what-if {c} frame"] = frame
        plan.update({f"what-if {c} {t}": cup for t in settings.whatif_illuminants})
    n = int(settings.fabric_size)
    fabric = seconds("fabric", n * n, settings.fabric_spp)
    plan[f"fabric {settings.fabric_source}"] = fabric
    plan.update({f"fabric {t}": twice * fabric for t in settings.fabric_targets})
    depth = settings.yarn_depth
    if depth is None:
        depth = DEFAULT_MODEL.depth
    stack = seconds("yarn", int(settings.yarn_size) ** 2, settings.yarn_spp) * (int(depth) + 1)
    plan.update({f"yarn {f}/{li}": _SECONDS_CACHED_STACK
                 if _stack_cached(f, li, settings.yarn_size) else stack
                 for f in settings.yarn_fabrics for li in settings.yarn_lightings})
    plan.update({f"patches {i}": _SECONDS_PATCHES for i in ("A", "D65", "FL11")})
    return plan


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
    renderer = Renderer(settings, progress=progress, plan=plan_cases(settings))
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
    timings["sampling"] = renderer.sampling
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
