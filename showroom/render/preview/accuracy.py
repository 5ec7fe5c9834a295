"""The preview measured against the physical renderer (docs/architecture.md §Rendering): a board of
flat diffuse patches both back-ends render (:func:`patch_board`, :func:`patch_board_mitsuba`), its
cell means, and :func:`measure_preview_error`, the CIEDE2000 of the preview's patch colours against
Mitsuba's (the figures :data:`~showroom.render.preview.colour.MEASURED_ERROR` states).
"""

from __future__ import annotations

import math

import numpy as np

from ...colour.difference import delta_E
from ...colour.encoding import srgb_decode, srgb_encode
from ...colour.science import colour_science
from ...colour.spaces import XYZ_to_Lab, XYZ_to_linear_srgb, linear_srgb_to_XYZ
from ...colour.spectral import reflectance_to_XYZ
from ...io.spectrum_syntax import illuminant_spectrum
from ...model.geometry import GeneratedMesh, Object, Transform
from ...model.lights import Camera, Light, Render
from ...model.materials import Material
from ...model.scene import Scene
from ...model.spectrum import Spectrum
from ..mitsuba.render import look_at, render_xyz, xyz_film_dict
from ..mitsuba.spectra import reflectance_dict, spectrum_dict
from ..mitsuba.variants import current_variant
from .colour import PREVIEW_OBSERVER
from .scene import Preview

__all__ = ["PATCH_BOARD_COLUMNS", "patch_board", "patch_board_mitsuba", "cell_means",
           "colorchecker_reflectances", "measure_preview_error"]

PATCH_BOARD_COLUMNS = 6
PATCH_FILL = 0.8  # patch side / cell side
# Camera distance in cells: far enough that the view is nearly orthographic.
_BOARD_DISTANCE = 40.0


def patch_board(reflectances, names=None, illuminant: str = "D65", *,
                columns: int = PATCH_BOARD_COLUMNS, cell_px: int = 16,
                irradiance: float = 1.0):
    """A :class:`~showroom.model.Scene` of flat diffuse patches (one per reflectance, a
    :class:`~showroom.model.Spectrum`) in a grid of unit cells facing +Z, lit head-on by
    a directional light of ``irradiance`` (default 1: a patch's Y on the reflectance-factor
    scale of ``showroom render`` is then its reflectance's), seen by a distant camera framing
    the grid exactly at ``cell_px`` pixels a cell.  The scene both renderers are compared on
    (:func:`measure_preview_error`)."""
    refl = list(reflectances)
    names = list(names) if names is not None else [r.name or f"patch{i}" for i, r in
                                                   enumerate(refl)]
    cols = min(columns, len(refl))
    rows = -(-len(refl) // cols)
    materials, objects = {}, []
    mesh = GeneratedMesh("patch", {"size": PATCH_FILL})
    for i, (r, n) in enumerate(zip(refl, names)):
        row, col = divmod(i, cols)
        key = f"m{i:02d}"
        materials[key] = Material(name=key, kind="diffuse", dye=r)
        objects.append(Object(name=f"p{i:02d}-{n}", mesh=mesh, material=key, transform=Transform(
            translate=(col - (cols - 1) / 2.0, (rows - 1) / 2.0 - row, 0.0))))
    spec = illuminant_spectrum(illuminant)
    light = Light(name="sun", kind="directional", spectrum=spec, intensity=float(irradiance),
                  illuminant=illuminant, direction=(0.0, 0.0, -1.0))
    dist = _BOARD_DISTANCE * max(cols, rows)
    fov = math.degrees(2 * math.atan(0.5 * cols / dist))
    camera = Camera(position=(0.0, 0.0, dist), target=(0.0, 0.0, 0.0), fov=fov, fov_axis="x")
    return Scene(objects=tuple(objects), materials=materials, lights=(light,), camera=camera,
                 render=Render(width=cols * cell_px, height=rows * cell_px, spp=64),
                 name="patch-board", description="flat diffuse patches lit head-on")


def patch_board_mitsuba(scene, spp: int = 64, observer=PREVIEW_OBSERVER) -> dict:
    """The Mitsuba 3 dict of a :func:`patch_board` scene: rectangles with the dye spectra as
    diffuse reflectance, a directional emitter of the light's spectrum, the same pinhole camera,
    a CIE XYZ film (:func:`~showroom.render.mitsuba.render.xyz_film_dict`, box filter)."""
    light = scene.lights[0]
    cam = scene.camera
    w, h = scene.render.width, scene.render.height
    d: dict = {
        "type": "scene",
        "integrator": {"type": "direct"},
        "sun": {"type": "directional", "direction": list(light.direction),
                "irradiance": spectrum_dict(light.spectrum.wavelengths,
                                            light.spectrum.values * light.intensity,
                                            what=f"light {light.name!r}")},
        "camera": {
            "type": "perspective", "fov": cam.fov, "fov_axis": cam.fov_axis,
            "to_world": look_at(cam.position, cam.target, cam.up),
            "film": xyz_film_dict(w, h, observer=observer, rfilter="box"),
            "sampler": {"type": "multijitter", "sample_count": int(spp)},
        },
    }
    for obj in scene.objects:
        m = scene.materials[obj.material]
        half = 0.5 * dict(obj.mesh.params)["size"]
        to_world = obj.matrix() @ np.diag([half, half, 1.0, 1.0])
        d[f"patch_{len(d):02d}"] = {"type": "rectangle", "to_world": to_world,
                       "bsdf": {"type": "diffuse", "reflectance": reflectance_dict(
                           m.dye.wavelengths, m.dye.values, what=f"dye {m.dye.name!r}")}}
    return d


def cell_means(image: np.ndarray, n: int, columns: int = PATCH_BOARD_COLUMNS,
               inner: float = 0.5) -> np.ndarray:
    """Mean ``(n, c)`` over the central ``inner`` fraction of each grid cell."""
    cols = min(columns, n)
    rows = -(-n // cols)
    h, w = image.shape[:2]
    ch, cw = h / rows, w / cols
    out = np.empty((n, image.shape[-1]))
    for i in range(n):
        r, c = divmod(i, cols)
        y0, y1 = int(round((r + 0.5 - inner / 2) * ch)), int(round((r + 0.5 + inner / 2) * ch))
        x0, x1 = int(round((c + 0.5 - inner / 2) * cw)), int(round((c + 0.5 + inner / 2) * cw))
        out[i] = image[y0:y1, x0:x1].reshape(-1, image.shape[-1]).mean(axis=0)
    return out


def colorchecker_reflectances():
    """The 24 ColorChecker reflectances (N Ohta, colour-science) as Spectra, with their names."""
    colour = colour_science()
    checker = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]
    names = list(checker)
    return [Spectrum.from_sd(checker[k], name=k, source=f"colorchecker:{k}") for k in names], names


def measure_preview_error(modes=("exact", "gamma", "raw"), illuminant: str = "D65", *,
                          spp: int = 256, cell_px: int = 16, seed: int = 0,
                          variant: str | None = None, reflectances=None, names=None) -> dict:
    """The preview's colour error against Mitsuba 3 on a :func:`patch_board` of the ColorChecker
    (or ``reflectances``) under ``illuminant``: CIEDE2000 of the patch means, both sides in
    CIELAB with the sRGB white (D65, Y = 1; a patch's Y is its reflectance's).

    Returns ``{"mitsuba": {...}, "colour_science": {...}, MODE: {"mean_dE00", "max_dE00",
    "patches": {name: ΔE00}}}``; ``colour_science`` is Mitsuba's own error against
    ``colour.sd_to_XYZ`` on the same patches (how far the reference itself is from the
    analytic answer)."""
    if reflectances is None:
        reflectances, names = colorchecker_reflectances()
    names = list(names) if names is not None else [r.name for r in reflectances]
    scene = patch_board(reflectances, names, illuminant, cell_px=cell_px)
    n = len(reflectances)
    xyz = render_xyz(patch_board_mitsuba(scene, spp), spp, seed=seed, progress=False,
                     variant=variant)
    ref_xyz = cell_means(xyz, n)
    ref_lab = XYZ_to_Lab(ref_xyz)
    light = scene.lights[0]
    analytic = np.array([reflectance_to_XYZ(r.to_sd(), illuminant, PREVIEW_OBSERVER)
                         for r in reflectances]) * light.intensity
    de_cs = delta_E(ref_lab, XYZ_to_Lab(analytic), "CIE 2000")
    # The floor any 8-bit sRGB picture of the render has: Mitsuba's XYZ → sRGB, clipped to the
    # gamut, quantised to 8 bits (what the render command's PNG holds).
    floor_lin = srgb_decode(np.rint(srgb_encode(np.clip(XYZ_to_linear_srgb(ref_xyz), 0, 1))
                                    * 255.0) / 255.0)
    de_floor = delta_E(XYZ_to_Lab(linear_srgb_to_XYZ(floor_lin)), ref_lab, "CIE 2000")
    in_gamut = np.all(XYZ_to_linear_srgb(ref_xyz) >= -1e-4, axis=-1) & \
        np.all(XYZ_to_linear_srgb(ref_xyz) <= 1 + 1e-4, axis=-1)
    result: dict = {
        "scene": f"{n} flat diffuse patches, head-on directional {illuminant}",
        "illuminant": illuminant,
        "colour_science": {"mean_dE00": float(de_cs.mean()), "max_dE00": float(de_cs.max())},
        "srgb8_floor": {"mean_dE00": float(de_floor.mean()), "max_dE00": float(de_floor.max())},
        "outside_srgb": [k for k, g in zip(names, in_gamut) if not g],
    }
    for mode in modes:
        with Preview(scene, colour=mode, shadows=False) as p:
            img = p.render()
        enc = img.astype(np.float64) / 255.0
        lin = srgb_decode(enc)  # the raw mode's 2.2-gamma values taken as sRGB, as a viewer does
        lab = XYZ_to_Lab(linear_srgb_to_XYZ(cell_means(lin, n)))
        de = delta_E(lab, ref_lab, "CIE 2000")
        result[mode] = {"mean_dE00": float(de.mean()), "max_dE00": float(de.max()),
                        "max_dE00_in_gamut": float(de[in_gamut].max()) if in_gamut.any() else None,
                        "patches": {k: round(float(v), 3) for k, v in zip(names, de)}}
    result["reference"] = f"Mitsuba 3 {current_variant()}, specfilm CIE 1931 2°, {spp} spp"
    return result
