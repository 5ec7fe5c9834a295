"""What a product run checks against what the user meant (docs/regions.md §Checks), per
colourway: how the recoloured texture changed against the region it was meant for
(:func:`~showroom.region.measure.region_change`: texels changed outside it, the goal none; the
share of the atlas it covers; whether it spans more than one colour cluster), and the colour the
region *shows* in each physical render against the colour asked for.

The visible colour is the mean XYZ of the render over the pixels wholly inside the region,
in CIELAB relative to the scene's white under that light (CIE 1931 2° observer, the renders'
own).  Under D65 it is compared with the target's CIELAB (D65, 2°; a ``lab:`` target is given
for D65 and the 10° observer, ISO 105-J01, and is compared through its XYZ for 2°, as the
recoloured texture carries it): the two share an observer and a white, and their difference is
what a viewer of the picture sees, shading included (a fabric in a render is darker than its
albedo).  Under another light the target has no CIELAB
of its own (its colour there depends on its spectrum): the region mean is reported as it is,
with the what-if of the relight route (docs/whatif.md) where the run made one.
"""

from __future__ import annotations

import hashlib
import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from ..colour.cie import whitepoint_xy
from ..colour.difference import delta_E
from ..colour.spaces import XYZ_to_Lab, linear_srgb_to_XYZ
from ..io.images import read_image, write_mask
from ..io.spectrum_syntax import scene_under
from ..region.measure import region_change
from ..validate.crossval_product import lab_of
from ..validate.scene_white import scene_light
from .disk_cache import cached
from .load import ProductSetup, shown_texture

__all__ = ["intent_checks", "region_checks", "region_png", "intent_lines", "OBSERVER",
           "TEXTURE_REGION_FILE"]

OBSERVER = "CIE 1931 2°"
TEXTURE_REGION_FILE = "texture_region.png"  # the region in texture space, white = recoloured


def _lch(lab) -> tuple[float, float, float]:
    L, a, b = (float(v) for v in lab)
    return L, math.hypot(a, b), math.degrees(math.atan2(b, a)) % 360.0


def _visible(xyz: np.ndarray, mask: np.ndarray, light: Any, target_lab) -> dict:
    """The region's mean colour in one render, and against ``target_lab`` where given."""
    mean = np.asarray(xyz, np.float64)[mask].mean(axis=0)
    lab = np.asarray(lab_of(mean, light.white_Y, light.white_xy), np.float64)
    out: dict[str, Any] = {"render_Lab": [round(float(v), 3) for v in lab],
                           "observer": OBSERVER, "pixels": int(mask.sum()),
                           "white_Y": float(light.white_Y),
                           "white_xy": [float(v) for v in light.white_xy]}
    if target_lab is not None:
        L1, C1, h1 = _lch(target_lab)
        L2, C2, h2 = _lch(lab)
        out.update({"target_Lab": [round(float(v), 3) for v in target_lab],
                    "dE00_vs_target": float(np.asarray(delta_E(lab, target_lab, "CIE 2000"))),
                    "dL": L2 - L1, "dC": C2 - C1,
                    "dh_deg": (h2 - h1 + 180.0) % 360.0 - 180.0})
    return out


def region_checks(setup: ProductSetup, textures: dict) -> dict[str, Any]:
    """Each recoloured colourway's texture against its region
    (:class:`~showroom.region.measure.RegionChange`; None for a product's own variant): the
    part of :func:`intent_checks` that needs no render, so a run can measure it while it
    renders.  A part whose colour is its material's factor has no texture: None each."""
    if setup.factor_only:
        return dict.fromkeys(textures)
    shown = shown_texture(setup)
    region = _texture_region(setup, shown.shape[:2])
    out: dict[str, Any] = {}
    for cw, info in textures.items():
        out[cw] = None
        if info.get("_path") is not None:
            # the image the texture file holds, where the run kept it (else read back)
            image = info.get("_image") or read_image(info["_path"], grey=True)
            original, new = _encoded(shown, image)
            out[cw] = region_change(original, new, region)
    return out


def region_png(region: np.ndarray) -> bytes:
    """The PNG bytes :func:`~showroom.io.images.write_mask` writes of a texture-space region,
    made once per region (its bits' digest) and kept on disk (:mod:`.disk_cache`): a 2048²
    mask is a second of encoding that every run on the product would otherwise pay again."""
    bits = np.packbits(np.asarray(region, bool))
    params = {"shape": list(np.shape(region)),
              "bits": hashlib.sha256(bits.tobytes()).hexdigest()}

    def encode() -> bytes:
        with tempfile.TemporaryDirectory(prefix="showroom-region-") as tmp:
            return write_mask(Path(tmp) / TEXTURE_REGION_FILE, region).read_bytes()

    return cached("texture-region-png", "showroom.io.images", [], params, encode)


def _encoded(*images: Any) -> list[np.ndarray]:
    """The sRGB-encoded colours of ``images`` as :func:`~showroom.region.measure.region_change`
    takes them: their 8-bit codes as they are where all are 8-bit sRGB, else floats."""
    if all(i.encoding == "srgb" and i.rgb.dtype == np.uint8 for i in images):
        return [i.rgb for i in images]
    return [np.asarray(i.encoded_rgb(), np.float64) for i in images]


def _texture_region(setup: ProductSetup, shape) -> np.ndarray:
    return np.ones(shape, bool) if setup.region is None else np.asarray(setup.region, bool)


def intent_checks(setup: ProductSetup, textures: dict, grid: Any, routes: list[dict],
                  ills: list[str], folder: Path, regions: dict[str, Any] | None = None) -> None:
    """Add ``intent`` to each colourway of ``textures`` (so to results.json): ``region`` (the
    texture against its region, :class:`~showroom.region.measure.RegionChange`; ``regions``:
    :func:`region_checks`' where the run has made them already), ``visible`` (per
    illuminant, the physical render's region mean; under D65 against the target) and
    ``warnings``; the texture-space region is written to ``folder/texture_region.png``."""
    if regions is None:
        regions = region_checks(setup, textures)
    region_file = None if setup.factor_only else TEXTURE_REGION_FILE  # no texture: whole part
    if region_file is not None:
        (folder / region_file).write_bytes(
            region_png(_texture_region(setup, shown_texture(setup).shape[:2])))
    whatifs = {(r["colourway"], r["illuminant"]): r.get("whatif") for r in routes
               if r.get("route") == "relight"}
    lights = {ill: scene_light(scene_under(setup.scene, ill)) for ill in ills}
    for cw, info in textures.items():
        check: dict[str, Any] = {"texture_region": region_file}
        warnings: list[str] = []
        rc = regions.get(cw)
        # None: the product's own variant, or a factor part's colourway (the whole part)
        check["region"] = None if rc is None else rc.to_dict()
        if rc is not None:
            warnings.extend(rc.warnings)
        target = info.get("_target")
        target_lab = None
        if target is not None:  # the colour asked for, not its sRGB-clipped stand-in
            target_lab = XYZ_to_Lab(linear_srgb_to_XYZ(np.asarray(target.linear_srgb(),
                                                                  np.float64)),
                                    whitepoint_xy("D65", 2))
        visible: dict[str, Any] = {}
        for ill in ills:
            xyz = grid.physical.get((cw, ill))
            if xyz is None or not grid.mask.any():
                continue
            d65 = ill.strip().upper() == "D65"
            v = _visible(xyz, grid.mask, lights[ill], target_lab if d65 else None)
            wi = whatifs.get((cw, ill))
            if not d65 and wi:
                v["whatif_Lab"] = wi["predicted_Lab"]
                v["whatif_radius_dE00"] = wi["radius_dE00"]
            visible[ill] = v
        check["visible"] = visible
        if not visible:
            check["visible_note"] = ("no physical render measured (preview only, or the region "
                                     "covers no whole pixel)")
        check["warnings"] = warnings
        info["intent"] = check


def intent_lines(check: dict | None) -> list[str]:
    """The intent checks of one colourway as short plain-text lines (the report's)."""
    if not check:
        return []
    lines = []
    rc = check.get("region")
    if rc:
        lines.append(f"region: {100 * rc['share_of_atlas']:.1f} % of the atlas, "
                     f"{rc['colour_clusters']} colour cluster(s); texels changed outside it: "
                     f"{rc['changed_outside']} ({100 * rc['changed_outside_share']:.2f} %, "
                     f"goal 0; p99 {rc['outside_p99_de00']:.2f} ΔE00)")
    for ill, v in (check.get("visible") or {}).items():
        L, a, b = v["render_Lab"]
        text = f"seen under {ill}: L*a*b* {L:.1f}, {a:.1f}, {b:.1f}"
        if v.get("dE00_vs_target") is not None:
            text += (f" vs target {', '.join(f'{x:.1f}' for x in v['target_Lab'])} (D65, 2°): "
                     f"{v['dE00_vs_target']:.1f} ΔE00 (ΔL* {v['dL']:+.1f}, ΔC* {v['dC']:+.1f}, "
                     f"Δh {v['dh_deg']:+.0f}°)")
        elif v.get("whatif_Lab") is not None:
            text += (f"; the what-if predicts {', '.join(f'{x:.1f}' for x in v['whatif_Lab'])}"
                     f" ±{v['whatif_radius_dE00']:.1f} (shading divided out)")
        lines.append(text + f" ({v['observer']}, the scene's white)")
    if check.get("visible_note"):
        lines.append(check["visible_note"])
    lines.extend(f"warning: {w}" for w in check.get("warnings", []))
    return lines
