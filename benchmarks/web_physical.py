"""The web showroom's physical picture on demand (docs/server.md §Progressive physical picture):
the time from a job's submission to its first physical picture and to its final one, and the
final picture's noise floor, for a glTF product, through the page's own job.

:func:`measure_physical` starts the showroom's application (``create_app``, its job queue and
worker processes warmed as ``showroom serve`` warms them), uploads a fabric photograph and
submits the photo-dress job (``POST /api/dress/jobs``, what the dress page sends) or the room
job (``POST /api/room/jobs``: the product in the fitted interior), then polls the job's status
(``GET /api/jobs/{id}``) every 0.1 s as the page does: ``physical_first_s`` is when its status
first names a picture, ``physical_final_s`` when that picture is final, ``physical_floor_dE00``
the final picture's noise floor (the largest ΔE00 of a region's mean colour, estimated from its
passes: ``showroom/validate/pass_floor.py``); ``job_done_s`` when the whole job ended (the dress
job goes on to the product flow's contact sheet and measured routes).  The baseline in the same
run is the job's own first picture: ``final_over_first`` is the refinement's cost in first
pictures.

``python benchmarks/web_physical.py`` measures the Materials Variants Shoe and the Glam Velvet
Sofa of ../shared/data (each skipped when absent) at the dress page's 96 × 72 and prints the
figures; ``benchmarks/bench_web.py`` imports :func:`measure_physical` for
``benchmarks/results/web.json``.  Times depend on the machine and on what else it runs.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import bench_parser, shared  # noqa: E402

__all__ = ["measure_physical", "fabric_photo"]

PRODUCTS = {"shoe": "materials-variants-shoe", "sofa": "glam-velvet-sofa"}


def fabric_photo(path: Path, size: int = 128) -> Path:
    """A warm brown twill-like fabric photograph (diagonal stripes), 8-bit sRGB PNG."""
    from showroom.io.images import write_image

    yy, xx = np.mgrid[0:size, 0:size]
    stripes = 0.5 + 0.2 * np.sin((xx + yy) * 0.8)
    photo = np.clip(stripes[..., None] * np.array([0.75, 0.5, 0.35]), 0, 1)
    write_image(path, photo, bit_depth="uint8", encoding="srgb")
    return path


def _product(client, product: str | Path) -> tuple[str, str]:
    """The catalogue id and the dress part of ``product`` (an id, or a glTF file or folder)."""
    items = client.get("/api/products").json()["products"]
    if Path(str(product)).exists():  # the server serves that folder's glTF files alone
        found = [i for i in items if i["kind"] == "gltf"]
    else:
        found = [i for i in items if i["id"] == str(product)]
    if not found:
        raise SystemExit(f"{product}: not a product of the catalogue")
    pid = found[0]["id"]
    parts = client.get(f"/api/products/{pid}").json()["parts"]
    return pid, parts[0]["id"].split("/")[-1] if parts else ""


def measure_physical(product_dir_or_id, size=(96, 72), *, job: str = "dress", spp: int = 8,
                     colourways=None, illuminants=("D65",), settle_s: float = 20.0,
                     timeout_s: float = 400.0, keep: str | Path | None = None) -> dict:
    """Time the page's physical picture for one product (module docstring).

    ``product_dir_or_id``: a folder or file holding the glTF product (served as ``serve
    --gltf`` serves it) or a catalogue id; ``size`` the picture (the dress page's default
    96 × 72); ``job`` ``"dress"`` or ``"room"``; ``spp`` the samples the visitor asks for;
    ``settle_s`` seconds the server runs before the request (its workers warm up, as a server
    that has been up a while); ``keep`` a folder to copy the first and final pictures into.
    Returns ``{"product", "job", "size", "physical_first_s", "physical_final_s",
    "physical_floor_dE00", "physical_pixel_floor_dE00", "physical_spp", "physical_passes",
    "stop", "final_over_first", "job_done_s", "worker_first_s", "stages_s", "pictures"}``
    (``worker_first_s`` and ``stages_s`` the worker's own: seconds from its start to the first
    picture, and the work before it; ``pictures`` each picture the page was shown, when)."""
    from fastapi.testclient import TestClient

    from showroom.app.server import create_app
    from showroom.app.server.options import ServerOptions

    w, h = (int(v) for v in size)
    src = Path(str(product_dir_or_id))
    gltf_dirs = (src if src.is_dir() else src.parent,) if src.exists() else \
        tuple(d for d in [shared()] if d is not None)
    with tempfile.TemporaryDirectory(prefix="showroom-physical-") as tmp:
        app = create_app(Path(tmp) / "data", ServerOptions(gltf_dirs=gltf_dirs, max_running=1,
                                                           warm_workers=True))
        with TestClient(app) as client:
            pid, part = _product(client, product_dir_or_id)
            time.sleep(settle_s)
            if job == "dress":
                photo = fabric_photo(Path(tmp) / "fabric.png")
                with photo.open("rb") as f:
                    up = client.post("/api/uploads/photo", files={"file": ("fabric.png", f)})
                up.raise_for_status()
                body = {"product": pid, "photo": up.json()["id"], "part": part or None,
                        "colourways": colourways or {"sage": "#6f8f72"},
                        "illuminants": list(illuminants), "width": w, "height": h, "spp": spp}
                url = "/api/dress/jobs"
            elif job == "room":
                body = {"room": "scene-room", "items": [{"product": pid}],
                        "illuminants": list(illuminants), "width": w, "height": h, "spp": spp}
                url = "/api/room/jobs"
            else:
                raise ValueError("job is 'dress' or 'room'!")
            t0 = time.perf_counter()
            r = client.post(url, json=body)
            if r.status_code != 202:
                raise SystemExit(f"{url}: {r.status_code} {r.text[:300]}")
            job_id = r.json()["id"]
            first = final = done = None
            info: dict = {}
            seen: list = []
            pictures: list = []
            while time.perf_counter() - t0 < timeout_s:
                st = client.get(f"/api/jobs/{job_id}").json()
                now = time.perf_counter() - t0
                phys = st.get("physical")
                if phys:
                    if first is None:
                        first = now
                    if phys["image"] not in seen:
                        seen.append(phys["image"])
                        pictures.append({"image": phys["image"], "seen_s": round(now, 2),
                                         "passes": phys["passes"], "spp": phys["spp"],
                                         "floor_dE00": phys["floor_dE00"]})
                    if phys["final"] and final is None:
                        final, info = now, phys
                if st["state"] in ("done", "failed", "cancelled"):
                    done = now
                    if st["state"] != "done":
                        raise SystemExit(f"the {job} job {st['state']}: {st.get('error')}")
                    break
                time.sleep(0.1)
            if keep is not None and seen:
                out = Path(keep)
                out.mkdir(parents=True, exist_ok=True)
                for name in seen:
                    img = client.get(f"/api/jobs/{job_id}/{name}")
                    img.raise_for_status()
                    (out / Path(name).name).write_bytes(img.content)
    return {"product": pid, "job": job, "size": [w, h],
            "physical_first_s": None if first is None else round(first, 2),
            "physical_final_s": None if final is None else round(final, 2),
            "physical_floor_dE00": info.get("floor_dE00"),
            "physical_pixel_floor_dE00": info.get("pixel_floor_dE00"),
            "physical_spp": info.get("spp"), "physical_passes": info.get("passes"),
            "stop": info.get("stop"), "worker_first_s": info.get("first_s"),
            "stages_s": info.get("stages_s"), "pictures": pictures,
            "final_over_first": None if not (first and final) else round(final / first, 2),
            "job_done_s": None if done is None else round(done, 2)}


def main(argv=None) -> int:
    ap = bench_parser(__doc__, json=False)
    ap.add_argument("--size", default="96x72", help="the picture, WxH (default 96x72)")
    ap.add_argument("--job", choices=("dress", "room"), default="dress")
    ap.add_argument("--spp", type=int, default=8)
    ap.add_argument("--keep", help="a folder for the pictures the page was shown")
    ap.add_argument("--product", choices=(*PRODUCTS, "all"), default="all")
    args = ap.parse_args(argv)
    w, h = (int(v) for v in args.size.lower().split("x"))
    for name, folder in PRODUCTS.items():
        if args.product not in ("all", name):
            continue
        src = shared(folder)
        if src is None:
            print(f"{name}: skipped (../shared/data/{folder} is absent)")
            continue
        keep = None if args.keep is None else Path(args.keep) / name
        f = measure_physical(src, (w, h), job=args.job, spp=args.spp, keep=keep)
        if keep is not None:
            (keep / "figures.json").write_text(json.dumps(f, indent=1))
        print(f"{name} ({f['job']}, {w} × {h}): first picture {f['physical_first_s']} s, final "
              f"{f['physical_final_s']} s ({f['physical_passes']} passes, {f['physical_spp']} "
              f"spp, {f['stop']}; {f['final_over_first']}× the first), floor "
              f"{f['physical_floor_dE00']} ΔE00 of region means (per pixel "
              f"{f['physical_pixel_floor_dE00']}); job done {f['job_done_s']} s; in the worker: "
              f"first picture {f['worker_first_s']} s after its start, {f['stages_s']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
