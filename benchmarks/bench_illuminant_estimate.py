"""Which illuminant-colour estimate to use when no white is given: transfer with each estimate
against the same transfer with the known white, on physically rendered glossy objects and on a
photograph.

1. **Cups** (``showroom/scenes/cups.toml``: the ColorChecker red, green, blue and yellow as plastic, a
   dielectric coat over a spectral diffuse body), rendered by Mitsuba (the cross-validation's
   renderer, :mod:`showroom.validate.crossval`) at 64×64 px under the scene's D65 and, relit, under
   CIE A.  ``V_S`` is estimated from the cup's pixels alone (the object mask a user gives); the
   known white is the scene lights' own ``V_S``.  Every cup colour is transferred to every other
   (the cross-validation's protocol: the target's body colour from the target render's separation,
   each render separated with its own ``V_S``) and scored by mean ΔE94 (graphic-arts weights)
   against the rendered target over the cup's outer wall.  Figures per estimate: the angle between
   estimated and true ``V_S``; the transfer's ΔE94 above the known white's (mean and worst pair);
   and the ΔE94 between the two transfers' pictures themselves.
2. **coffee.png** (scikit-image): the glazed red cup of ``bench_coffee.py`` (its region and its
   white box on the porcelain), transferred to ``lab:45,5,-45``; the picture with each estimate
   against the picture with the white box, mean ΔE94 over the region.

The goal: the default estimate within 0.3 ΔE94 of the known-white transfer.

Run: .venv/bin/python benchmarks/bench_illuminant_estimate.py [--size 64] [--spp 64]
(a few minutes: 8 small renders on the CPU)
"""

from __future__ import annotations

import json
import time

import numpy as np
from common import bench_parser, write_results
from showroom.io.spectrum_syntax import scene_under

ESTIMATES = ("dichromatic-locus", "max-rgb", "grey-world", "dichromatic-planes")
ILLUMINANTS = ("D65", "A")
GOAL = 0.3


def _angle(a, b) -> float:
    c = float(np.dot(a, b) / np.linalg.norm(a) / np.linalg.norm(b))
    return float(np.degrees(np.arccos(min(c, 1.0))))


def _estimate(image, mask, name, clip_level=np.inf):
    from showroom.errors import InputError
    from showroom.synthesis.illuminant_colour import estimate_illuminant_colour

    try:
        return estimate_illuminant_colour(image, name, mask, clip_level=clip_level), None
    except InputError as exc:
        return None, str(exc)


def cups(size: int, spp: int) -> dict:
    from showroom.colour.difference import delta_E
    from showroom.errors import InputError
    from showroom.io.scene_toml import load_scene
    from showroom.synthesis.transfer import (
        body_from_separation,
        separate_image,
        synthesise_transfer,
    )
    from showroom.validate.crossval import CrossvalSettings, Renderer
    from showroom.validate.scene_white import device_Lab, scene_light, to_device
    from showroom.io.bundled import scenes_dir
    from showroom.validate.crossval_cups import CUP_OBJECT, cup_regions

    base = load_scene(scenes_dir() / "cups.toml")
    names = list(base.colourways)
    settings = CrossvalSettings(size=(size, size), spp=spp, binning=1)
    renderer = Renderer(settings, total=1 + len(names) * len(ILLUMINANTS), progress=False)
    masks = cup_regions(renderer.coverage(base, CUP_OBJECT, (size, size)), base)
    out = {"size": size, "spp": spp, "colourways": names, "per_illuminant": {}}
    t0 = time.perf_counter()
    for ill in ILLUMINANTS:
        scene = base if ill == "D65" else scene_under(base, ill)
        light = scene_light(scene)
        images = {c: to_device(renderer.xyz(scene, f"cup {c} {ill}", colourway=c, seed=0,
                                            spp=spp, size=(size, size)), light)
                  for c in names}
        ev = masks["outer"]

        def transfer(vs_of, cols):
            seps = {c: separate_image(images[c], vs_of[c], masks=[masks["whole"]],
                                      clip_level=np.inf) for c in cols}
            errs, pics = {}, {}
            for s in cols:
                for t in cols:
                    if s == t:
                        continue
                    target = body_from_separation(seps[t].regions[0], vs_of[t])
                    pic, _ = synthesise_transfer(images[s], seps[s], [target])
                    pics[(s, t)] = pic
                    errs[(s, t)] = float(delta_E(device_Lab(images[t][ev], light),
                                                 device_Lab(pic[ev], light), "CIE 1994").mean())
            return errs, pics

        known_errs, known_pics = transfer({c: light.V_S for c in names}, names)
        entry = {"known_white_transfer_dE94_mean": float(np.mean(list(known_errs.values()))),
                 "V_S_true": light.V_S.tolist(), "estimates": {}}
        for name in ESTIMATES:
            est, failed = {}, {}
            for c in names:
                e, err = _estimate(images[c], masks["whole"], name)
                if e is None:
                    failed[c] = err
                else:
                    est[c] = e
            # Pairs among the colours the estimate could give a V_S for.
            for c in list(est):
                try:
                    separate_image(images[c], est[c].rgb, masks=[masks["whole"]],
                                   clip_level=np.inf)
                except InputError as exc:
                    failed[c] = f"separation with this V_S failed: {exc}"
                    del est[c]
            ok = [c for c in names if c in est]
            rec = {"failed": failed, "colours_estimated": ok,
                   "V_S_angle_deg": {c: _angle(est[c].rgb, light.V_S) for c in ok}}
            if len(ok) >= 2:
                errs, pics = transfer({c: est[c].rgb for c in ok}, ok)
                above = [errs[k] - known_errs[k] for k in errs]
                between = [float(delta_E(device_Lab(known_pics[k][ev], light),
                                         device_Lab(pics[k][ev], light), "CIE 1994").mean())
                           for k in errs]
                rec.update({
                    "pairs": len(errs),
                    "transfer_dE94_mean": float(np.mean(list(errs.values()))),
                    "above_known_white_mean": float(np.mean(above)),
                    "above_known_white_max": float(np.max(above)),
                    "picture_vs_known_white_dE94_mean": float(np.mean(between)),
                    "picture_vs_known_white_dE94_max": float(np.max(between)),
                    "per_pair_picture_vs_known_white": {f"{k[0]}->{k[1]}": v
                                                        for k, v in zip(errs, between)},
                })
            entry["estimates"][name] = rec
        out["per_illuminant"][ill] = entry
    out["render_seconds"] = renderer.seconds
    out["seconds"] = time.perf_counter() - t0
    renderer.close()
    return out


def coffee() -> dict:
    from bench_coffee import OTHER_COLOUR, WHITE_BOX, coffee_linear, coffee_region

    from showroom.colour.difference import delta_E
    from showroom.colour.spaces import linear_srgb_to_Lab
    from showroom.io.targets import parse_target
    from showroom.errors import InputError
    from showroom.synthesis.illuminant_colour import from_white_patch, linear_clip_level
    from showroom.synthesis.transfer import body_from_colour, separate_image, synthesise_transfer

    _, lin = coffee_linear()
    region = coffee_region(lin)
    target = parse_target(OTHER_COLOUR).linear_srgb()
    white = from_white_patch(lin, box=WHITE_BOX)

    def picture(vs):
        sep = separate_image(lin, vs, region)
        pic, _ = synthesise_transfer(lin, sep, body_from_colour(target, vs.rgb))
        return linear_srgb_to_Lab(np.clip(pic, 0, 1)[region])

    known = picture(white)
    out = {"white_box": list(WHITE_BOX), "V_S_white_box": white.rgb.tolist(), "estimates": {}}
    for name in ESTIMATES:
        e, err = _estimate(lin, region, name, clip_level=linear_clip_level("srgb"))
        if e is None:
            out["estimates"][name] = {"failed": err}
            continue
        try:
            d = delta_E(known, picture(e), "CIE 1994")
        except InputError as exc:
            out["estimates"][name] = {"failed": f"separation with this V_S failed: {exc}"}
            continue
        out["estimates"][name] = {"V_S_angle_deg": _angle(e.rgb, white.rgb),
                                  "picture_vs_known_white_dE94_mean": float(d.mean()),
                                  "picture_vs_known_white_dE94_p95": float(np.percentile(d, 95)),
                                  "notes": list(e.notes)}
    return out


def main(argv=None) -> int:
    p = bench_parser(__doc__, json=False)
    p.add_argument("--size", type=int, default=64)
    p.add_argument("--spp", type=int, default=64)
    args = p.parse_args(argv)
    from showroom.synthesis.illuminant_colour import DEFAULT_ESTIMATE

    res = {"default_estimate": DEFAULT_ESTIMATE, "goal_dE94": GOAL,
           "cups": cups(args.size, args.spp), "coffee": coffee()}
    print("estimate            cups D65: V_S angle per cup | pairs, ΔE94 picture vs white / "
          "transfer above white;  cups A: same;  coffee: picture ΔE94, V_S angle")
    for name in ESTIMATES:
        cells = []
        for ill in ILLUMINANTS:
            r = res["cups"]["per_illuminant"][ill]["estimates"][name]
            ang = " ".join(f"{r['V_S_angle_deg'][c]:.1f}" if c in r["V_S_angle_deg"] else "-"
                           for c in res["cups"]["colourways"])
            cells.append(f"{ang} | " + (f"{r['pairs']}, {r['picture_vs_known_white_dE94_mean']:.2f}"
                                       f" / {r['above_known_white_mean']:+.2f}"
                                       if "pairs" in r else "no pairs"))
        c = res["coffee"]["estimates"][name]
        cells.append("failed" if "failed" in c else
                     f"{c['picture_vs_known_white_dE94_mean']:.2f}, {c['V_S_angle_deg']:.1f}°")
        print(f"{name:20s}" + ";  ".join(cells))
    d = DEFAULT_ESTIMATE
    worst = max([res["cups"]["per_illuminant"][i]["estimates"][d].get(
        "picture_vs_known_white_dE94_mean", np.inf) for i in ILLUMINANTS]
        + [res["coffee"]["estimates"][d].get("picture_vs_known_white_dE94_mean", np.inf)])
    res["default_worst_picture_vs_known_white_dE94"] = worst
    res["goal_met"] = bool(worst <= GOAL)
    print(f"default {d}: worst mean ΔE94 against the known-white transfer {worst:.3f} "
          f"(goal ≤ {GOAL}): {'met' if worst <= GOAL else 'NOT met'}")
    write_results("bench_illuminant_estimate", json.loads(json.dumps(res, default=float)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
