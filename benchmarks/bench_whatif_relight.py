"""The what-if relight of images (docs/whatif.md §Images): the image-adapted 3×3 against the
chapter's 3×3 on held-out spectra, pixel by pixel.

Each held-out reflectance (the sets of ``bench_whatif.py``: the 29 CIE 13.3 + NIST CQS samples
colour-science ships, and with luxpy's data files the IES TM-30 library less the spectra near a
training one, every 8th with ``--quick``) is made into images under D65 (CIE XYZ, 1964 10°,
white Y = 1) and re-lit to A, FL11 and LED-B3 per pixel; the truth is colour-science's ASTM E308
integration of the reflectance under the target times the same shading.  Images:

* ``one colour``: one fabric per image, 32 pixels shaded 0.35–1 (a cylinder's fall-off) plus
  Gaussian noise of 0.002 (of the white), as a photographed swatch or a render's region;
* ``chart``: every spectrum of the set in one image, each as above (one 3×3 for them all).

Routes: ``3x3`` the chapter's ``T_L`` on the 24 ColorChecker patches; ``whatif`` the image's own
transform (:func:`showroom.synthesis.illuminant.image_transform`); ``whatif, no image`` the same
fitted to the ColorChecker colours instead of the image's (``transform_for(method="whatif")``);
``prior per pixel`` :func:`showroom.colour.whatif.predict_colour` on every pixel as it is (shading
read as a darker fabric: why the prior is not used per pixel).  Mean ΔE00 over the pixels.

And the cross-validation what-if experiment's physical renders (``showroom crossval``'s own code,
:func:`showroom.validate.crossval_whatif.whatif_experiment`, at tiny settings: ``--cups-size``
pixels, ``--cups-spp`` samples): the red and yellow cups rendered under D65 and re-lit to A and
FL11 by every route, mean ΔE00 against the target render over the cup and over its body pixels,
beside the noise floor (two seeds of the D65 render).

And the product flow's relight route (``--product``): ``showroom product cushion`` in two
colourways (navy ``lab:25,2,-25``, sage ``lab:62,-12,10``) under D65, A and FL11 at
``--product-size`` and ``--product-spp``; each D65 render re-lit by
:func:`~showroom.validate.crossval_product.relight_render` with ``3x3`` and with ``whatif`` (the
render's white from its scene), mean ΔE00 per pixel over the measured region against the
physical render, as the run's own relight route measures it.  Those renders' reflectances are
smooth spectra the renderer recovers from the colourways' colours, not measured dyes.

Run: .venv/bin/python benchmarks/bench_whatif_relight.py [--quick] [--no-spectra] [--no-cups]
[--product] [--json FILE]
"""

from __future__ import annotations

import time

import numpy as np
from bench_whatif import _lab, heldout_sets, truth_xyz
from common import bench_parser, write_results

from showroom.colour.difference import delta_E
from showroom.colour.whatif import predict_colour
from showroom.synthesis.illuminant import image_transform, transform_for

LIGHTS = ("A", "FL11", "LED-B3")
SHADING = np.linspace(0.35, 1.0, 32)
NOISE = 0.002
SEED = 20261224


def _images(x1: np.ndarray, rng) -> np.ndarray:
    """``(N, P, 3)``: each colour at every shading, with noise."""
    img = x1[:, None, :] * SHADING[None, :, None]
    return np.clip(img + rng.normal(0.0, NOISE, img.shape), 0.0, None)


def _error(pred: np.ndarray, truth: np.ndarray, light: str) -> np.ndarray:
    return delta_E(_lab(pred.reshape(-1, 3), light), _lab(truth.reshape(-1, 3), light),
                   "CIE 2000").reshape(truth.shape[:-1])


def measure(wl, R, light: str, rng) -> dict:
    x1, x2 = truth_xyz(wl, R, "D65"), truth_xyz(wl, R, light)
    img = _images(x1, rng)
    truth = x2[:, None, :] * SHADING[None, :, None]
    t3 = transform_for("D65", light, "xyz", "3x3", "colorchecker")
    tw0 = transform_for("D65", light, "xyz", "whatif", "colorchecker")
    out: dict[str, dict] = {"one colour": {}, "chart": {}}
    one = np.stack([image_transform(im, "D65", light, "xyz").apply(im) for im in img])
    per_pixel = predict_colour(img.reshape(-1, 3), "D65", light, "10",
                               radius=False).xyz.reshape(img.shape)
    chart = image_transform(img, "D65", light, "xyz").apply(img)
    for key, pred in (("3x3", t3.apply(img)), ("whatif, no image", tw0.apply(img)),
                      ("prior per pixel", per_pixel)):
        e = float(_error(pred, truth, light).mean())
        out["one colour"][key] = out["chart"][key] = e
    out["one colour"]["whatif"] = float(_error(one, truth, light).mean())
    out["chart"]["whatif"] = float(_error(chart, truth, light).mean())
    return out


def cups(size: int, spp: int) -> dict:
    """The crossval what-if experiment (its own code) at ``size``² and ``spp``."""
    from showroom.io.scene_toml import load_scene
    from showroom.validate.crossval import Renderer, settings_for
    from showroom.validate.crossval_cups import cups_experiment
    from showroom.validate.crossval_whatif import whatif_experiment
    from showroom.io.bundled import scenes_dir

    st = settings_for(quick=True, size=(size, size), spp=spp, colourways=("red", "yellow"),
                      whatif_colourways=("red", "yellow"), binning=2)
    scene = load_scene(scenes_dir() / "cups.toml")
    renderer = Renderer(st, 10, progress=False)
    try:
        _, _, cache = cups_experiment(scene, st, renderer)
        summary, _ = whatif_experiment(scene, st, renderer, cache)
    finally:
        renderer.close()
    out = {"size": size, "spp": spp, "binning": 2, "colourways": {}}
    for c, entry in summary["colourways"].items():
        out["colourways"][c] = {tgt: {m: {"cup": r["cup"], "body": r["body"]}
                                      for m, r in res["methods"].items()}
                                for tgt, res in entry.items()}
    return out


PRODUCT_COLOURWAYS = {"navy": "lab:25,2,-25", "sage": "lab:62,-12,10"}


def product(size: str, spp: int) -> dict:
    """The product flow's relight route, 3×3 and ``whatif``, on a tiny cushion run."""
    import io
    import json
    import tempfile
    from contextlib import redirect_stdout
    from pathlib import Path

    from showroom.app.cli import main as cli
    from showroom.io.images import read_image, read_mask
    from showroom.io.spectrum_syntax import scene_under
    from showroom.pipeline.load import cache_root, load_product
    from showroom.validate.crossval_product import region_delta_e, relight_render
    from showroom.validate.scene_white import scene_light

    w, h = (int(v) for v in size.split("x"))
    out_dir = Path(tempfile.mkdtemp(prefix="whatif-relight-")) / "cushion"
    args = ["product", "cushion", "-o", str(out_dir), "--illuminant", "D65,A,FL11",
            "--size", size, "--spp", str(spp)]
    for name, text in PRODUCT_COLOURWAYS.items():
        args += ["-c", f"{name}={text}"]
    with redirect_stdout(io.StringIO()):
        if cli(args) != 0:
            raise SystemExit("the product run failed")
    res = json.loads((out_dir / "results.json").read_text())
    mask = read_mask(out_dir / res["frame"]["measured_mask"])
    scene = load_product("cushion", cache_root(), aspect=w / h).scene
    l65 = scene_light(scene_under(scene, "D65"))
    out: dict = {"size": size, "spp": spp, "pixels": int(mask.sum()), "colourways": {}}
    for cw in PRODUCT_COLOURWAYS:
        src = np.asarray(read_image(out_dir / f"{cw}_D65.exr").rgb, np.float64)
        out["colourways"][cw] = {}
        for ill in ("A", "FL11"):
            light = scene_light(scene_under(scene, ill))
            ref = np.asarray(read_image(out_dir / f"{cw}_{ill}.exr").rgb, np.float64)
            row = {}
            for method in ("3x3", "whatif"):
                pred, _ = relight_render(src, ill, method, white_Y=l65.white_Y)
                stats, _ = region_delta_e(ref, pred, mask, light.white_Y, light.white_xy)
                row[method] = {"dE00_mean": stats["dE00_mean"],
                               "dE00_of_means": stats["dE00_of_means"]}
            floor = [r for r in res["crossval"] if r["route"] == "relight"
                     and r["colourway"] == cw and r["illuminant"] == ill]
            row["noise_floor"] = floor[0].get("noise_floor") if floor else None
            out["colourways"][cw][ill] = row
    return out


def main(argv=None) -> int:
    ap = bench_parser(__doc__)
    ap.add_argument("--quick", action="store_true", help="every 8th spectrum of the large sets")
    ap.add_argument("--no-spectra", action="store_true", help="skip the held-out spectra")
    ap.add_argument("--no-cups", action="store_true", help="skip the crossval cups")
    ap.add_argument("--cups-size", type=int, default=48)
    ap.add_argument("--cups-spp", type=int, default=64)
    ap.add_argument("--product", action="store_true", help="also the product relight route")
    ap.add_argument("--product-size", default="64x48")
    ap.add_argument("--product-spp", type=int, default=32)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    results: dict = {"shading": [float(SHADING[0]), float(SHADING[-1]), len(SHADING)],
                     "noise": NOISE, "observer": "10", "metric": "mean ΔE00 over the pixels",
                     "sets": {}}
    if not args.no_cups:
        results["cups"] = cups(args.cups_size, args.cups_spp)
        print(f"crossval what-if cups ({args.cups_size}², {args.cups_spp} spp, 2×2 binned), "
              "mean ΔE00 over the cup / its body against the target render")
        for c, entry in results["cups"]["colourways"].items():
            for tgt, methods in entry.items():
                print(f"  {c:6s} {tgt:5s} " + "  ".join(
                    f"{m} {r['cup']:.2f}/{r['body']:.2f}" for m, r in methods.items()))
    if args.product:
        results["product"] = product(args.product_size, args.product_spp)
        print(f"product relight route (cushion {args.product_size}, {args.product_spp} spp, "
              f"{results['product']['pixels']} region pixels), mean ΔE00 per pixel / of the means")
        for cw, entry in results["product"]["colourways"].items():
            for ill, row in entry.items():
                print(f"  {cw:5s} {ill:5s} " + "  ".join(
                    f"{m} {row[m]['dE00_mean']:.2f}/{row[m]['dE00_of_means']:.2f}"
                    for m in ("3x3", "whatif")) + f"  noise floor {row['noise_floor']}")
    for name, (wl, R) in ({} if args.no_spectra else heldout_sets(args.quick)).items():
        rng = np.random.default_rng(SEED)
        rows = {light: measure(wl, R, light, rng) for light in LIGHTS}
        results["sets"][name] = {"n": int(len(R)), **rows}
        print(f"\n{name} ({len(R)} held-out spectra), mean ΔE00 per pixel, D65 -> light")
        for image in ("one colour", "chart"):
            for light in LIGHTS:
                r = rows[light][image]
                print(f"  {image:10s} {light:7s} " + "  ".join(f"{k} {v:.2f}"
                                                              for k, v in r.items()))
    results["seconds"] = time.perf_counter() - t0
    path = write_results("whatif_relight", results, args.json)
    print(f"\n{results['seconds']:.0f} s; wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
