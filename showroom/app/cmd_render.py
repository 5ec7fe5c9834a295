"""``showroom render SCENE``: a spectral, physical render (Mitsuba 3) → OUT.exr (linear CIE XYZ)
and OUT.png (sRGB)."""

from __future__ import annotations

import contextlib
import logging
import os
import re
import sys
import time
from pathlib import Path
from typing import Any

from ..colour.cie import OBSERVER_2
from ..errors import InputError
from ..io.images import write_mask
from ..io.spectrum_syntax import scene_under
from ..pipeline.load import load_render_source
from ..pipeline.studio import STAGE_FLOOR
from ..pipeline.studio import short_name as short
from ..render.backends import render_scene
from ..render.mitsuba.masks import coverage, primary_hits
from ..render.mitsuba.render import xyz_to_outputs
from ..render.mitsuba.session import MitsubaSession
from .common import (
    add_json_argument,
    add_mitsuba_variant_argument,
    check_output,
    parse_size,
    print_json,
)

log = logging.getLogger("showroom")

_SUFFIXES = (".exr", ".png")


DESCRIPTION = """
Render a scene file (showroom/scenes/README.md) with Mitsuba 3 in a spectral variant
(cuda_ad_spectral, llvm_ad_spectral, else scalar_spectral with a warning): dyes as reflectance
spectra, lights as CIE illuminants. Writes OUT.exr (linear CIE XYZ, CIE 1931 2 degree observer,
a white diffuser under unit irradiance at Y = 1) and OUT.png (sRGB, clipped), both or neither.
"""


def add_arguments(p) -> None:
    p.add_argument("scene", metavar="SCENE", help="a scene file (TOML), or a GLB/glTF product "
                   "(put on the studio stage, the camera framed on it)")
    p.add_argument("-o", "--output", metavar="OUT",
                   help="output path without suffix (default out/<scene name>); writes OUT.exr "
                   "and OUT.png")
    p.add_argument("--illuminant", action="append", metavar="LIST",
                   help="replace every light's spectrum: a CIE name (A, D50, D65, FL1-FL12, "
                   "LED-B1, ...) or an SPD file; a comma-separated list (or the option "
                   "repeated) renders each, to OUT_NAME.exr and OUT_NAME.png")
    p.add_argument("--spp", type=int, help="samples per pixel (default: the scene's)")
    p.add_argument("--size", metavar="WxH", help="image size, e.g. 640x480 (default: the scene's)")
    add_mitsuba_variant_argument(p)
    p.add_argument("--colourway", help="a colourway of the scene file (for a GLB/glTF product: "
                   "one of its KHR_materials_variants variants)")
    p.add_argument("--part-mask", metavar="PART", help="also write OUT_mask.png: the pixels "
                   "where PART (an object or material name, or 'product' for everything but the "
                   "studio stage) is visible, from the renderer's own primary rays")
    p.add_argument("--seed", type=int, help="sampler seed (default: the scene's)")
    p.add_argument("--exposure", type=float, default=1.0,
                   help="PNG only: XYZ multiplied by this before encoding (default 1)")
    p.add_argument("--adapt", action="store_true",
                   help="PNG only: CAT02-adapt from the lights' white to D65 (as an observer "
                   "adapted to the scene's light sees it); needs one illuminant for all lights")
    add_json_argument(p)


def output_stem(out: str | None, scene) -> Path:
    """``OUT`` without a known image suffix (``-o x.png`` means x.exr and x.png)."""
    if out is None:
        name = re.sub(r"[^A-Za-z0-9._-]+", "-", scene.name or "render").strip("-") or "render"
        return Path("out") / name
    p = Path(out)
    if p.suffix.lower() in _SUFFIXES:
        p = p.with_suffix("")
    if not p.name or p.name in (".", ".."):
        raise InputError("-o needs a file name (without suffix), not a folder", out)
    if p.is_dir():
        raise InputError("is a folder; give a file name such as out/render", out)
    return p


def _inputs(scene) -> list[Path]:
    files = [scene.path] if scene.path is not None else []
    for m in scene.materials.values():
        files.extend(t.path for t in m.textures().values())
    return files


def _white_xy(scene):
    """The chromaticity of the lights' one spectrum (CIE 1931 2°), or None when they differ."""
    spectra = [l.spectrum for l in scene.lights if l.intensity > 0]
    if not spectra or any(
        s.wavelengths.shape != spectra[0].wavelengths.shape
        or (s.values != spectra[0].values).any()
        or (s.wavelengths != spectra[0].wavelengths).any() for s in spectra
    ):
        return None
    import colour


    sd = spectra[0].to_sd()
    xyz = colour.sd_to_XYZ(sd, colour.MSDS_CMFS[OBSERVER_2])
    return colour.XYZ_to_xy(xyz)


def write_outputs(xyz, stem: Path, *, exposure: float = 1.0, illuminant_xy=None) -> dict:
    """Write ``stem.exr`` and ``stem.png``, both or neither: each is written to a temporary file
    beside its destination and the two are renamed only when both are complete."""
    exr, png = stem.with_suffix(".exr"), stem.with_suffix(".png")
    exr.parent.mkdir(parents=True, exist_ok=True)
    with contextlib.ExitStack() as stack:
        tmp = {}
        for key, dst in (("exr", exr), ("png", png)):
            t = dst.with_name(f".{dst.stem}.{os.getpid()}.partial{dst.suffix}")
            stack.callback(t.unlink, missing_ok=True)
            tmp[key] = t
        report = xyz_to_outputs(xyz, tmp["exr"], tmp["png"], exposure=exposure,
                                illuminant_xy=illuminant_xy)
        os.replace(tmp["exr"], exr)
        os.replace(tmp["png"], png)
    return {"exr": str(exr), "png": str(png), "png_clipped": report["png_clipped"]}


def run(args) -> int:

    size = parse_size(args.size)
    if args.spp is not None and args.spp < 1:
        raise InputError(f"--spp {args.spp}: must be at least 1")
    if args.seed is not None and args.seed < 0:
        raise InputError(f"--seed {args.seed}: must not be negative")
    if not (args.exposure > 0 and args.exposure < float("inf")):
        raise InputError(f"--exposure {args.exposure}: must be a positive number")
    t_scene = time.perf_counter()

    scene, product_objects = load_render_source(args.scene, colourway=args.colourway, size=size)
    illuminants: list[str | None] = [None]
    if args.illuminant is not None:
        given = ",".join(args.illuminant)
        named = [x.strip() for x in given.split(",") if x.strip()]
        if not named:
            raise InputError(f"--illuminant {given!r}: no illuminant named")
        if len(set(named)) != len(named):
            raise InputError(f"--illuminant {given!r}: an illuminant is given twice")
        for name in named:  # options are checked before any render starts
            scene_under(scene, name)
        illuminants = list(named)
    t_scene = time.perf_counter() - t_scene
    stem = output_stem(args.output, scene)
    stems = {ill: stem if len(illuminants) == 1 else stem.with_name(
        f"{stem.name}_{re.sub(r'[^A-Za-z0-9._-]+', '-', ill or '')}") for ill in illuminants}
    mask_objects = None
    if args.part_mask is not None:
        mask_objects = _mask_objects(scene, product_objects, args.part_mask)
        check_output(stem.with_name(stem.name + "_mask.png"), _inputs(scene))
    for s in stems.values():
        for dst in (s.with_suffix(".exr"), s.with_suffix(".png")):
            check_output(dst, _inputs(scene))
    if args.adapt and len(illuminants) == 1 and illuminants[0] is None \
            and _white_xy(scene) is None:
        raise InputError("--adapt needs one illuminant for all lights; give --illuminant NAME")
    reports = []

    session = MitsubaSession()  # one load for the list: each light's spectrum written into it
    for ill in illuminants:
        sc = scene if ill is None else scene_under(scene, ill)
        white = _white_xy(sc) if args.adapt else None
        result = render_scene(sc, spp=args.spp, size=size, variant=args.mitsuba_variant,
                                seed=args.seed, progress=sys.stderr.isatty() or args.verbose,
                                session=session)
        t = time.perf_counter()
        files = write_outputs(result.xyz, stems[ill], exposure=args.exposure,
                              illuminant_xy=white)
        result = result.with_timing("write", time.perf_counter() - t).with_timing(
            "scene", t_scene)
        for note in result.notes:
            log.warning("%s", note)
        if files["png_clipped"]:
            log.info("%d pixel(s) clipped to the sRGB gamut in %s (the EXR keeps them)",
                     files["png_clipped"], files["png"])
        reports.append((ill, result, files, white))
    mask_file = None
    if mask_objects is not None:
        mask_file = _write_mask(scene, mask_objects, size, stem, args.mitsuba_variant)
    if args.json:
        out = [{**r.to_dict(), "illuminant": ill, "outputs": f, "adapted": w is not None}
               for ill, r, f, w in reports]
        body: dict[str, Any] = out[0] if len(out) == 1 else {"renders": out}
        if mask_file is not None:
            body["part_mask"] = mask_file
        print_json(body)
        return 0
    for ill, result, files, _ in reports:
        _print_render(result, files)
    if mask_file is not None:
        print(f"{mask_file['file']}: {mask_file['objects']} visible in "
              f"{100 * mask_file['share']:.1f} % of the frame")
    return 0


def _mask_objects(scene, product_objects, part: str) -> list[str]:
    """The objects a ``--part-mask`` name means."""
    if part == "product":
        return [o for o in product_objects if not o.endswith(STAGE_FLOOR)]
    objs = [o.name for o in scene.objects if part in (o.name, short(o.name), o.material,
                                                      short(o.material))]
    if not objs:
        choices = sorted({short(o.name) for o in scene.objects}
                         | {short(o.material) for o in scene.objects})
        raise InputError(f"--part-mask {part!r}: no such object or material; choose product or "
                         f"one of: {', '.join(choices)}")
    return objs


def _write_mask(scene, objects, size, stem: Path, variant) -> dict:

    cov = coverage(primary_hits(scene, size, k=3, variant=variant), objects)
    path = write_mask(stem.with_name(stem.name + "_mask.png"), cov)
    return {"file": str(path), "objects": objects, "share": float((cov >= 0.5).mean())}


def _print_render(result, files) -> None:
    t = result.timings
    print(f"{files['exr']}, {files['png']}: {result.width}x{result.height}, {result.spp} spp, "
          f"Mitsuba {result.variant}")
    if result.fallback:
        print(f"warning: slow fallback variant ({result.fallback})")
    print("time: " + ", ".join(f"{k} {t[k]:.2f} s" for k in
                               ("scene", "setup", "build", "load", "render", "compile", "convert",
                                "write",
                                "total")
                               if k in t)
          + f"; around the render {100 * result.overhead_share:.1f} %")
