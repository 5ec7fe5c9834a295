"""showroom: colour-accurate simulation of textiles.

The main operations as plain functions, in the style of colour-science's flat namespace::

    import showroom

    image, report = showroom.recolour("fabric.png", "lab:45,25,-30")
    sep = showroom.separate("cup.png", estimate="max-rgb")
    linear, report = showroom.transfer("cup.png", "#2a6f3b")
    t = showroom.fit_illuminant_transform("D65", "A")
    relit = showroom.apply_illuminant_transform(t, linear)
    result = showroom.render_scene("showroom/scenes/cups.toml", size=(64, 64), spp=16)
    frame = showroom.preview_scene("showroom/scenes/cups.toml", size=(64, 64))
    summary = showroom.crossval(quick=True).summary
    showroom.export("showroom/scenes/cups.toml", "colourways.toml", "cups.glb")

Each function imports the modules it needs when it is called, so ``import showroom`` stays light
(renderers, the web server and Dask are never imported by it).  The renderers are
``render_scene`` and ``preview_scene``, not ``render``: importing the subpackage
:mod:`showroom.render` binds that name on the package.  A wrong *type* or an impossible
value from the calling program raises :class:`TypeError` or :class:`ValueError`; a problem with
the user's input (a file, a colour, a name) raises :class:`showroom.errors.ShowroomError`, which the
command line prints as one line.  The layers behind these functions: docs/architecture.md.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np

    from .colour.targets import ColourTarget
    from .colour.whatif import Prediction
    from .io.images import Image
    from .pipeline.texture import ColourwayTexture
    from .render.protocol import RenderResult
    from .model.scene import Scene
    from .synthesis.illuminant import IlluminantTransform
    from .synthesis.transfer import Separation
    from .validate.crossval import CrossvalResult

from .version import __version__

__all__ = [
    "__version__",
    "product",
    "recolour",
    "colourway_texture",
    "separate",
    "transfer",
    "relight",
    "fit_illuminant_transform",
    "apply_illuminant_transform",
    "predict_colour",
    "render_scene",
    "preview_scene",
    "crossval",
    "export",
]

PathLike = str | os.PathLike


# --- argument checks: programmer errors are TypeError / ValueError --------------------------------


def _is_path(value: object) -> bool:
    return isinstance(value, (str, os.PathLike))


def _image(image: Image | PathLike, what: str = "image") -> Image:
    from .io.images import Image, read_image

    if isinstance(image, Image):
        return image
    if _is_path(image):
        return read_image(image)  # type: ignore[arg-type]
    raise TypeError(f"{what} must be a showroom.io.Image or a path, not {type(image).__name__}")


def _linear(image: Image | PathLike | np.ndarray, what: str = "image") -> tuple[np.ndarray, str]:
    """Linear-light ``(H, W, 3)`` values and the stored encoding: an Image or file decoded, an
    array taken as linear float values."""
    import numpy as np

    if isinstance(image, np.ndarray):
        if image.ndim != 3 or image.shape[-1] != 3:
            raise ValueError(f"{what} must be an (H, W, 3) array of linear values, not shape "
                             f"{image.shape}")
        if image.dtype.kind != "f":
            raise TypeError(f"{what} as an array must be linear float values, not {image.dtype}; "
                            "read integer images with showroom.io.read_image")
        return image, "linear"
    img = _image(image, what)
    return img.linear_rgb(), img.encoding


def _mask(mask: np.ndarray | PathLike | None, shape: tuple[int, ...]) -> np.ndarray | None:
    import numpy as np

    if mask is None:
        return None
    if _is_path(mask):
        from .io.images import read_mask

        return read_mask(mask, shape[:2])  # type: ignore[arg-type]
    if not isinstance(mask, np.ndarray):
        raise TypeError(f"mask must be a boolean array or a path, not {type(mask).__name__}")
    if mask.shape != tuple(shape[:2]):
        raise ValueError(f"mask must be {tuple(shape[:2])} like the image, not {mask.shape}")
    return mask.astype(bool, copy=False)


def _target(target: str | ColourTarget, what: str = "target") -> ColourTarget:
    from .colour.targets import ColourTarget
    from .io.targets import parse_target

    if isinstance(target, ColourTarget):
        return target
    if isinstance(target, str):
        return parse_target(target)
    raise TypeError(f"{what} must be a colour string (e.g. 'lab:50,10,-20') or a ColourTarget, "
                    f"not {type(target).__name__}")


def _scene(scene: Scene | PathLike) -> Scene:
    from .io.scene_toml import load_scene
    from .model.scene import Scene

    if isinstance(scene, Scene):
        return scene
    if _is_path(scene):
        return load_scene(scene)  # type: ignore[arg-type]
    raise TypeError(f"scene must be a showroom Scene or a path to a scene file, not "
                    f"{type(scene).__name__}")


def _size(size: Sequence[int] | None) -> tuple[int, int] | None:
    if size is None:
        return None
    if isinstance(size, (str, bytes)) or not isinstance(size, Sequence) or len(size) != 2:
        raise TypeError(f"size must be (width, height), not {size!r}")
    w, h = size
    if not all(isinstance(v, int) and not isinstance(v, bool) for v in (w, h)):
        raise TypeError(f"size must be two integers, not {size!r}")
    if w < 1 or h < 1:
        raise ValueError(f"size must be positive, not {size!r}")
    return int(w), int(h)


def _illuminant_colour(linear: np.ndarray, mask: np.ndarray | None,
                       illuminant_colour: Sequence[float] | None, estimate: str) -> Any:
    from .synthesis import illuminant_colour as ic

    if illuminant_colour is not None:
        if isinstance(illuminant_colour, str) or len(illuminant_colour) != 3:
            raise ValueError("illuminant_colour must be three linear values (r, g, b)")
        return ic.from_user(list(illuminant_colour))
    if not isinstance(estimate, str):
        raise TypeError(f"estimate must be a method name, not {type(estimate).__name__}")
    return ic.estimate_illuminant_colour(linear, estimate, mask)


# --- the operations ---------------------------------------------------------------------------------


def product(source: PathLike, out_dir: PathLike, *, colourways: Mapping[str, str] | Sequence[str]
            | str, progress: bool = False, **options: Any) -> dict:
    """Dress a 3-D product in each colourway, render it under several lights and cross-validate
    every picture against the physical render (what ``showroom product`` runs).

    Parameters
    ----------
    source : path or str
        A GLB/glTF product, a scene file (TOML) or a generated product's name (``"cushion"``).
    out_dir : path
        The output folder: renders (EXR in CIE XYZ, PNG), masks, ΔE maps, ``product.glb``,
        ``index.html`` and ``results.json``; written atomically, never over an input.
    colourways : mapping, sequence of ``"NAME=COLOUR"`` or ``"variants"``
        The colours (any target syntax), or the product's own glTF colourways.
    progress : bool
        Show a progress bar on stderr.
    **options
        Fields of :class:`showroom.pipeline.options.ProductOptions` (``illuminants``, ``size``,
        ``spp``, ``part``, ``mask``, ``regions``, ``method``, ``preview_only``, ``variant``, …).

    Returns
    -------
    dict
        The content of ``results.json``: the product, settings, colourways, renders and the
        cross-validation routes with their ΔE00 and noise floors.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "cushion"
    >>> res = product("cushion", out, colourways={"navy": "lab:25,2,-25"},
    ...               illuminants=["D65"], size=(16, 12), spp=1, preview_only=True)
    >>> sorted(res["colourways"]), (out / "results.json").is_file()
    (['navy'], True)
    """
    import dataclasses

    from .pipeline.options import ProductOptions
    from .pipeline.product import run_product

    if not _is_path(source):
        raise TypeError(f"source must be a path or a product name, not {type(source).__name__}")
    if not _is_path(out_dir):
        raise TypeError(f"out_dir must be a path, not {type(out_dir).__name__}")
    known = {f.name for f in dataclasses.fields(ProductOptions)} - {"colourways"}
    unknown = sorted(set(options) - known)
    if unknown:
        raise TypeError(f"unknown product option(s) {', '.join(unknown)}; known: "
                        f"{', '.join(sorted(known))}")
    opts = ProductOptions(colourways=colourways, **options)
    return run_product(source, Path(out_dir), opts, progress=bool(progress))


def recolour(image: Image | PathLike, target: str | ColourTarget, method: str | None = None, *,
             mask: np.ndarray | PathLike | None = None, **params: Any) -> tuple[Image, dict]:
    """Recolour a photographed or scanned fabric to a target colour, keeping its texture.

    Parameters
    ----------
    image : Image or path
        The fabric (PNG, TIFF, JPEG, EXR; 8/16-bit or float), as read by
        :func:`showroom.io.read_image`.
    target : str or ColourTarget
        ``lab:L,a,b``, ``lch:L,C,h``, ``#rrggbb``, ``srgb:r,g,b``, ``spectrum:FILE`` or ``mean``
        (see :func:`showroom.io.targets.parse_target`).
    method : str, optional
        A mapping method of :data:`showroom.texture.mapping.MAPPING_METHODS` (``additive`` (6.3),
        ``scaled`` (6.4), ``linear``, ``interreflection``); default ``interreflection``.
    mask : (H, W) bool array or path, optional
        The pixels to recolour; the rest is kept.
    **params
        Method parameters (``sigma``, ``relation`` for ``scaled``; ``ridge``).

    Returns
    -------
    image : Image
        The result, same size, encoding and bit-depth family as the input.
    report : dict
        Method, clipped pixels, the target's sRGB values, notes.
    """
    from .errors import ShowroomError
    from .texture.engine import recolour_image

    img = _image(image)
    try:
        return recolour_image(img, _target(target), method, _mask(mask, img.rgb.shape), **params)
    except ShowroomError as exc:  # "the image is constant": say which image, as the CLI does
        raise exc.with_path(img.path) if img.path else exc


def colourway_texture(source: PathLike, target: str | ColourTarget, *, part: str | None = None,
                      variant: str | None = None, regions: str | None = None,
                      mask: np.ndarray | PathLike | None = None, method: str | None = None,
                      cache: PathLike | None = None) -> ColourwayTexture:
    """A product's colourway texture, the one every view shows (``showroom product``, the web
    page's 3-D view): the part's texture as a viewer shows it, recoloured inside the product's
    region (docs/architecture.md §Rendering).

    Parameters
    ----------
    source : path or str
        A GLB/glTF product, a scene file (TOML) or a generated product's name (``"cushion"``).
    target : str or ColourTarget
        The colourway's colour (any target syntax, see :func:`recolour`).
    part : str, optional
        The part to dress (material or object name); default the one textured part.
    variant : str, optional
        The KHR_materials_variants variant to start from (the colourway on show).
    regions : str, optional
        ``"auto"``: the product's own region (docs/regions.md), as ``--regions auto``.
    mask : (H, W) bool array or path, optional
        The region in texture space instead.
    method : str, optional
        The mapping method (default ``interreflection``).
    cache : path, optional
        Where images taken out of glTF files are kept (default: the product flow's cache).

    Returns
    -------
    ColourwayTexture
        ``png`` (the encoded bytes), ``image``, ``report`` and ``region``.
    """
    from .pipeline.load import cache_root, load_product
    from .pipeline.options import ProductOptions
    from .pipeline.texture import setup_texture

    if not _is_path(source):
        raise TypeError(f"source must be a path or a product name, not {type(source).__name__}")
    setup = load_product(source, Path(cache) if cache is not None else cache_root(),
                         ProductOptions(part=part, variant=variant, regions=regions,
                                        mask=Path(mask) if isinstance(mask, os.PathLike)
                                        else mask))
    return setup_texture(setup, _target(target), method)


def separate(image: Image | PathLike | np.ndarray, *, mask: np.ndarray | PathLike | None = None,
             illuminant_colour: Sequence[float] | None = None,
             estimate: str = "max-rgb") -> Separation:
    """Dichromatic separation ``V = α·V_B + β·V_S`` (chapter eq. 6.10) of a photographed object.

    Parameters
    ----------
    image : Image, path or (H, W, 3) float array
        The photograph; an array is taken as linear device values.
    mask : (H, W) bool array or path, optional
        The object's pixels (default: the whole image).
    illuminant_colour : sequence of 3 floats, optional
        ``V_S`` as the device sees the light; default: estimated by ``estimate``.
    estimate : str
        An estimate of :data:`showroom.synthesis.illuminant_colour.ESTIMATION_METHODS`.

    Returns
    -------
    Separation
        ``V_S``, and per region ``V_B`` (6.11), ``V_BR`` and the ``α``, ``β`` maps.
    """
    linear, encoding = _linear(image)
    return _separate(linear, encoding, mask, illuminant_colour, estimate)


def _separate(linear: np.ndarray, encoding: str, mask: np.ndarray | PathLike | None,
              illuminant_colour: Sequence[float] | None, estimate: str) -> Separation:
    from .synthesis.illuminant_colour import linear_clip_level
    from .synthesis.transfer import separate_image

    m = _mask(mask, linear.shape)
    ill = _illuminant_colour(linear, m, illuminant_colour, estimate)
    return separate_image(linear, ill, m, clip_level=linear_clip_level(encoding))


def transfer(image: Image | PathLike | np.ndarray, body: str | ColourTarget, *,
             mask: np.ndarray | PathLike | None = None,
             illuminant_colour: Sequence[float] | None = None,
             estimate: str = "max-rgb") -> tuple[np.ndarray, dict]:
    """Give a photographed object another body colour: ``I' = α·V_B2 + β·V_S`` (chapter §6.5).

    Parameters
    ----------
    image : Image, path or (H, W, 3) float array
        The source photograph (an array is linear device values).
    body : str or ColourTarget
        The new body colour as the brightest body pixel shows it (any target syntax but ``mean``).
    mask, illuminant_colour, estimate
        As :func:`separate`.

    Returns
    -------
    linear : (H, W, 3) float64 array
        The synthesised image in linear light, unclipped (clip when storing it).
    report : dict
        The scaled body colours and the count of pixels outside [0, 1].
    """
    from .synthesis.transfer import body_from_colour, synthesise_transfer

    target = _target(body, "body")
    if target.is_mean:
        raise ValueError("body 'mean' has no meaning for a transfer; give a colour")
    linear, encoding = _linear(image)
    sep = _separate(linear, encoding, mask, illuminant_colour, estimate)
    return synthesise_transfer(linear, sep, [body_from_colour(target.linear_srgb(), sep.V_S)])


def fit_illuminant_transform(source: str = "D65", target: str = "A", *, device: str = "srgb",
                             method: str = "3x3", training: str = "colorchecker",
                             degree: int = 2) -> IlluminantTransform:
    """``T_L`` (chapter eq. 6.12): device responses under ``source`` → under ``target``.

    Parameters
    ----------
    source, target : str
        CIE illuminant names (``A``, ``D50``, ``D65``, ``FL11``, …) or SPD files.
    device : str
        ``srgb`` (linear sRGB), ``xyz`` or a camera model file.
    method : str
        ``3x3`` (the chapter's least squares), ``root-polynomial`` (Finlayson et al. 2015) or
        ``cat`` (a von Kries chromatic adaptation, not fitted).
    training : str
        ``colorchecker`` (24 patches), ``cie2017`` (99 reflectances) or a CSV of pairs.
    degree : int
        The root-polynomial degree, 2 or 3.

    Returns
    -------
    IlluminantTransform
        Apply it with :func:`apply_illuminant_transform`; its ``errors`` hold the in-sample ΔE.
    """
    from .synthesis.illuminant import transform_for

    for name, value in (("source", source), ("target", target), ("device", device),
                        ("method", method), ("training", training)):
        if not isinstance(value, (str, os.PathLike)):
            raise TypeError(f"{name} must be a name, not {type(value).__name__}")
    if isinstance(degree, bool) or not isinstance(degree, int):
        raise TypeError(f"degree must be an integer, not {type(degree).__name__}")
    return transform_for(str(source), str(target), str(device), method, str(training), degree)


def apply_illuminant_transform(transform: IlluminantTransform | PathLike,
                               linear: np.ndarray) -> np.ndarray:
    """``V' = T_L·V`` (chapter eq. 6.12) on linear responses ``(..., 3)``; float32 stays float32.

    Parameters
    ----------
    transform : IlluminantTransform or path
        From :func:`fit_illuminant_transform` or a JSON file of ``showroom illuminant fit``.
    linear : (..., 3) float array
        Linear device values under the transform's source illuminant.

    Returns
    -------
    (..., 3) array
        The predicted values under its target illuminant.
    """
    import numpy as np

    from .synthesis.illuminant import IlluminantTransform, load_transform

    if _is_path(transform):
        transform = load_transform(transform)
    if not isinstance(transform, IlluminantTransform):
        raise TypeError(f"transform must be an IlluminantTransform or a path, not "
                        f"{type(transform).__name__}")
    v = np.asarray(linear)
    if v.shape[-1:] != (3,):
        raise ValueError(f"linear must be (..., 3) values, not shape {v.shape}")
    return transform.apply(v)


def relight(linear: np.ndarray, source: str = "D65", target: str = "A", *,
            device: str = "srgb", method: str = "3x3",
            training: str = "colorchecker") -> np.ndarray:
    """Predict linear responses under another light: :func:`fit_illuminant_transform` then
    :func:`apply_illuminant_transform` (chapter eq. 6.12) in one call.

    Parameters
    ----------
    linear : (..., 3) float array
        Linear device values under ``source``.
    source, target, device, method, training
        As :func:`fit_illuminant_transform`.

    Returns
    -------
    (..., 3) array
        The predicted values under ``target``.

    Examples
    --------
    >>> import numpy as np
    >>> white = relight(np.array([1.0, 1.0, 1.0]), "D65", "D65", method="cat")
    >>> np.allclose(white, 1.0)
    True
    """
    t = fit_illuminant_transform(source, target, device=device, method=method,
                                 training=training)
    return apply_illuminant_transform(t, linear)


def predict_colour(xyz: Any, source: Any = "D65", target: Any = "A",
                   observer: str | int = "10", *, bound: bool = False) -> Prediction:
    """The most likely colour of a surface under ``target`` from its colour under ``source``,
    with the ΔE00 radius that holds the true colour with 95 % probability.

    A Gaussian-mixture prior over measured reflectances, conditioned on the source colour
    (:mod:`showroom.colour.whatif`, docs/whatif.md), gives the likely spectra and so the likely
    colour under the other light; the physical metamer mismatch region stays the absolute bound.

    Parameters
    ----------
    xyz : (N, 3) or (3,) array_like
        CIE XYZ under ``source`` for ``observer``, relative to the source white (Y = 1).
    source, target : str or spectrum
        CIE illuminant names (``D65``, ``A``, ``FL11``, ``LED-B3``, …) or spectra.
    observer : str or int
        ``"2"`` (CIE 1931) or ``"10"`` (CIE 1964).
    bound : bool
        Also ``.bound``: the largest ΔE00 from the prediction to the physical metamer mismatch
        region (:func:`showroom.synthesis.metamerism.mismatch_bound`; a linear program per
        colour, about 0.3 s each).

    Returns
    -------
    Prediction
        ``.xyz`` (N, 3) relative to the target white (Y = 1) and ``.radius`` (N) in ΔE00.

    Examples
    --------
    >>> p = predict_colour([[0.2, 0.2, 0.2]], "D65", "D65")
    >>> p.xyz.shape, p.radius.shape
    ((1, 3), (1,))
    """
    import dataclasses

    import numpy as np

    from .colour.whatif import predict_colour as _predict
    from .colour.whatif import resolve_light

    result = _predict(xyz, source, target, observer)
    if not bound:
        return result
    from .synthesis.metamerism import mismatch_bound

    reach = mismatch_bound(np.asarray(xyz, dtype=np.float64), result.xyz,
                           resolve_light(source)[1], resolve_light(target)[1], observer)
    return dataclasses.replace(result, bound=reach.reshape(result.radius.shape))


def render_scene(scene: Scene | PathLike, *, illuminant: str | None = None, spp: int | None = None,
           size: Sequence[int] | None = None, variant: str | None = None, seed: int | None = None,
           colourway: str | None = None, progress: bool = False) -> RenderResult:
    """A physical, spectral render of a scene with Mitsuba 3 (CIE XYZ out).

    Parameters
    ----------
    scene : Scene or path
        A scene file (TOML, see showroom/scenes/README.md) or a loaded :class:`showroom.model.Scene`.
    illuminant : str, optional
        Re-light every light with this CIE illuminant or SPD file.
    spp : int, optional
        Samples per pixel (default: the scene's).
    size : (width, height), optional
        Image size in pixels (default: the scene's).
    variant : str, optional
        A Mitsuba spectral variant; default the automatic choice (CUDA, LLVM, scalar).
    seed : int, optional
        The sampler's seed.
    colourway : str, optional
        One of the scene's colourways.
    progress : bool
        Show Mitsuba's progress bar.

    Returns
    -------
    RenderResult
        ``xyz`` (H, W, 3), the part masks, timings, the variant and notes.
    """
    from .render import backends

    wh = _size(size)
    return backends.render_scene(_scene(scene), backend="mitsuba", illuminant=illuminant, spp=spp,
                                 size=wh, variant=variant, seed=seed, progress=progress,
                                 colourway=colourway)


def preview_scene(scene: Scene | PathLike, *, illuminant: str | None = None,
            size: Sequence[int] | None = None, colourway: str | None = None) -> RenderResult:
    """A real-time pyrender preview of a scene (EGL, headless): not colorimetric, and it says so.

    Parameters
    ----------
    scene : Scene or path
        As :func:`render_scene`.
    illuminant, size, colourway
        As :func:`render_scene`.

    Returns
    -------
    RenderResult
        With ``colorimetric=False``: its XYZ is the 8-bit sRGB frame decoded.
    """
    from .render import backends

    wh = _size(size)
    return backends.render_scene(_scene(scene), backend="pyrender", illuminant=illuminant,
                                 size=wh, progress=False, colourway=colourway)


def crossval(*, quick: bool = True, progress: bool = False, scenes: PathLike | None = None,
             **settings: Any) -> CrossvalResult:
    """Cross-validate the image pipeline against physical renders (cups, what-if, 2-D, patches).

    Parameters
    ----------
    quick : bool
        Small renders (minutes on two cores); ``False`` for the README's figures.
    progress : bool
        Show progress on stderr.
    scenes : path, optional
        The folder with ``cups.toml`` and ``swatch-board.toml`` (default the project's).
    **settings
        Fields of :class:`showroom.validate.crossval.CrossvalSettings` (``size``, ``spp``, …).

    Returns
    -------
    CrossvalResult
        ``summary`` (JSON-ready ΔE tables with noise floors) and ``images``.
    """
    import dataclasses

    from .validate.crossval import CrossvalSettings, run_crossval, settings_for

    known = {f.name for f in dataclasses.fields(CrossvalSettings)}
    unknown = sorted(set(settings) - known)
    if unknown:
        raise TypeError(f"unknown crossval setting(s) {', '.join(unknown)}; known: "
                        f"{', '.join(sorted(known))}")
    folder = None if scenes is None else Path(scenes)
    return run_crossval(settings_for(quick, **settings), progress=progress, scenes=folder)


def export(source: Scene | PathLike, colourways: PathLike | Mapping[str, Any] | Sequence[Any],
           out_path: PathLike, *, method: str | None = None) -> Path:
    """A GLB whose KHR_materials_variants are the colourways, with recoloured textures.

    Parameters
    ----------
    source : Scene or path
        A scene (TOML) or a GLB product.
    colourways : path, mapping or sequence
        A colourways file (TOML or JSON), or its parsed content (a list of colourways or
        ``{"colourways": [...]}``).
    out_path : path
        The GLB to write (atomically; never over an input).
    method : str, optional
        The mapping method for textured parts (default as :func:`recolour`).

    Returns
    -------
    Path
        The written file.
    """
    from .io.gltf.export import export_colourways

    from .model.scene import Scene

    if not (_is_path(source) or isinstance(source, Scene)):
        raise TypeError(f"source must be a scene, a scene file or a GLB, not "
                        f"{type(source).__name__}")
    if not (_is_path(colourways) or isinstance(colourways, (Mapping, list, tuple))):
        raise TypeError(f"colourways must be a file, a mapping or a list, not "
                        f"{type(colourways).__name__}")
    if not _is_path(out_path):
        raise TypeError(f"out_path must be a path, not {type(out_path).__name__}")
    return export_colourways(source, colourways, Path(out_path), method=method)
