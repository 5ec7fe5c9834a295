"""The web showroom's API (``showroom serve``): catalogue, previews, render jobs, uploads and
validation, through FastAPI's TestClient; and the colour measures behind the page, against
colour-science.

One application serves the module (two render workers, one queue place), on the project's own
scenes only; the renders are tiny.  The job tests start worker processes and are marked slow.
"""

from __future__ import annotations

import json
import os
import signal
import struct
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

import fastapi  # noqa: F401 - a hard dependency: a broken install fails here
import httpx  # noqa: F401 - a hard dependency: a broken install fails here

from fastapi.testclient import TestClient  # noqa: E402

from showroom.app.server import create_app  # noqa: E402
from showroom.app.server.options import ServerOptions  # noqa: E402
from showroom.errors import InputError  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "showroom" / "scenes"


def _preview_ok() -> tuple[bool, str]:
    from showroom.render.preview import preview_available

    return preview_available()


needs_preview = pytest.mark.skipif(not _preview_ok()[0], reason=f"no pyrender/OpenGL here: "
                                   f"{_preview_ok()[1]}")


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("showroom-data")


@pytest.fixture(scope="module")
def client(data_dir):
    app = create_app(data_dir, ServerOptions(
        scenes_dir=SCENES, gltf_dirs=(), max_running=2, max_queued=1, warm_workers=True,
        cancel_grace_s=2.0, recovery_workers=1))
    with TestClient(app) as c:
        yield c


def decode_png(data: bytes, tmp_path: Path, name: str = "x.png") -> np.ndarray:
    from showroom.io.images import read_image

    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    path = tmp_path / name
    path.write_bytes(data)
    return read_image(path).rgb


def wait_job(client, job_id: str, until=("done", "failed", "cancelled"), timeout: float = 90.0):
    seen = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        job = client.get(f"/api/jobs/{job_id}").json()
        seen.append(job)
        if job["state"] in until:
            return job, seen
        time.sleep(0.1)
    raise AssertionError(f"job {job_id} still {seen[-1]['state']} after {timeout} s")


# --- the measures, against colour-science --------------------------------------------------------


def test_png_encoder_round_trips_through_openimageio(tmp_path, rng):
    from showroom.app.server.preview_service import encode_png

    img = rng.integers(0, 256, (7, 11, 3), dtype=np.uint8)
    np.testing.assert_array_equal(decode_png(encode_png(img, {"Comment": "x"}), tmp_path), img)


def test_inconstancy_of_a_neutral_is_zero_and_of_a_dye_matches_colour_science():
    import colour

    from showroom.app.server.choices import parse_colour, resolve_illuminant
    from showroom.app.server.metamerism import colour_inconstancy_map, dye_inconstancy

    d65, a = resolve_illuminant("D65").spectrum, resolve_illuminant("A").spectrum
    # Von Kries maps one white onto the other, so any neutral is exactly constant.
    assert dye_inconstancy(parse_colour("constant:0.4").dye, d65, a) == pytest.approx(0, abs=1e-9)
    # ColorChecker red (Ohta) under D65 and A, CAT02-adapted, CIEDE2000: all colour-science.
    sd = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]["red"]
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    xyz = {n: colour.sd_to_XYZ(sd, cmfs, colour.SDS_ILLUMINANTS[n]) / 100 for n in ("D65", "A")}
    w = {n: colour.sd_to_XYZ(colour.sd_ones(), cmfs, colour.SDS_ILLUMINANTS[n]) / 100
         for n in ("D65", "A")}
    adapted = colour.chromatic_adaptation(xyz["A"], w["A"], w["D65"], method="Von Kries",
                                          transform="CAT02")
    xy = colour.XYZ_to_xy(w["D65"])
    expected = colour.delta_E(colour.XYZ_to_Lab(xyz["D65"], xy), colour.XYZ_to_Lab(adapted, xy),
                              method="CIE 2000")
    got = dye_inconstancy(parse_colour("colorchecker:red").dye, d65, a)
    assert got == pytest.approx(expected, abs=0.1)  # 1 nm sums vs ASTM E308 tables
    assert got > 1.0  # a warning case
    # The map of an image is the measure of each pixel.
    m = colour_inconstancy_map(np.tile(xyz["D65"], (2, 2, 1)), w["D65"],
                               np.tile(xyz["A"], (2, 2, 1)), w["A"])
    np.testing.assert_allclose(m, expected, atol=1e-9)


def test_preview_adaptation_turns_a_grey_under_a_neutral():
    from showroom.app.server.choices import resolve_illuminant
    from showroom.app.server.preview_service import adapt_to_d65
    from showroom.colour.encoding import srgb_encode
    from showroom.render.preview.colour import illuminant_rgb

    a = resolve_illuminant("A").spectrum
    lit = 0.2 * illuminant_rgb(a)  # a 20 % grey lit by A, as the preview draws it (orange)
    px = np.rint(srgb_encode(lit) * 255).astype(np.uint8).reshape(1, 1, 3)
    assert int(px.max()) - int(px.min()) > 40
    out = adapt_to_d65(px, a)[0, 0].astype(int)
    # sRGB of Y = 0.2 grey, IEC 61966-2-1: 1.055·0.2^(1/2.4) − 0.055 = 0.4845 → 124.
    assert np.abs(out - 124).max() <= 1


def test_colour_text_never_names_a_file():
    from showroom.app.server.choices import parse_colour

    for text in ("spectrum:/etc/passwd", "/etc/passwd", "../x.csv", "dyes/red.csv"):
        with pytest.raises(InputError):
            parse_colour(text)
    assert parse_colour("#8A3324").key == "#8a3324"
    with pytest.raises(InputError, match="variants: a, b"):
        parse_colour("variant:c", ("a", "b"))


def test_clean_name_keeps_only_the_last_component():
    from showroom.app.server.uploads import clean_name

    assert clean_name("../../etc/evil.csv", "x") == "evil.csv"
    assert clean_name("..\\..\\win\\evil.csv", "x") == "evil.csv"
    assert clean_name("\x00\n", "fallback") == "fallback"
    assert clean_name("...", "fallback") == "fallback"


# --- catalogue -----------------------------------------------------------------------------------


def test_catalogue_lists_the_project_scenes(client):
    r = client.get("/api/products")
    assert r.status_code == 200
    got = {p["id"]: p for p in r.json()["products"]}
    for path in SCENES.glob("*.toml"):
        doc = tomllib.loads(path.read_text())
        p = got[f"scene-{path.stem}"]
        assert p["title"] == doc["scene"]["name"]
        assert p["variants"] == list(doc.get("colourways", {}))
        assert "path" not in p and str(SCENES) not in json.dumps(p)
    cups = client.get("/api/products/scene-cups").json()
    assert [p["id"] for p in cups["parts"]] == ["cup"] and cups["default_part"] == "cup"
    assert client.get("/api/products/scene-nothing").status_code == 404
    assert client.get("/api/products/..%2F..%2Fetc").status_code in (404, 422)


def test_dye_library_is_the_colorchecker_with_spectra(client):
    import colour

    dyes = client.get("/api/dyes").json()["dyes"]
    table = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]
    assert [d["name"] for d in dyes] == list(table)
    red = next(d for d in dyes if d["name"] == "red")
    np.testing.assert_allclose(red["values"], table["red"].values, atol=1e-5)
    obs = "CIE 1964 10 Degree Standard Observer"
    with colour.utilities.suppress_warnings(colour_runtime_warnings=True):
        xyz = colour.sd_to_XYZ(table["red"], colour.MSDS_CMFS[obs], colour.SDS_ILLUMINANTS["D65"])
    lab = colour.XYZ_to_Lab(xyz / 100, colour.CCS_ILLUMINANTS[obs]["D65"])
    np.testing.assert_allclose(red["Lab"], lab, atol=0.1)
    keys = [i["key"] for i in client.get("/api/illuminants").json()["illuminants"]]
    assert {"D65", "A", "FL11", "LED-B3"} <= set(keys)


# --- previews ------------------------------------------------------------------------------------


def _lab_hue(rgb8: np.ndarray) -> float:
    import colour

    lab = colour.XYZ_to_Lab(colour.sRGB_to_XYZ(rgb8.reshape(-1, 3) / 255.0))
    return float(np.degrees(np.arctan2(lab[:, 2].mean(), lab[:, 1].mean())) % 360)


@needs_preview
def test_preview_png_shows_the_picked_colour(client, tmp_path):
    params = {"product": "scene-cups", "width": 96, "height": 72, "adapt": "false"}
    picks = {"lab:50,45,30": 33.7, "lab:50,-10,-45": 257.5}  # hue angles atan2(b, a), degrees
    images, etags = {}, set()
    for colour_text in picks:
        r = client.get("/api/preview.png", params={**params, "colour": colour_text})
        assert r.status_code == 200, r.text
        assert r.headers["content-type"] == "image/png"
        assert "not colorimetric" in r.headers["x-showroom-note"]
        images[colour_text] = decode_png(r.content, tmp_path, f"{len(images)}.png")
        etags.add(r.headers["etag"])
    assert len(etags) == 2
    a, b = images.values()
    assert a.shape == (72, 96, 3)
    changed = np.abs(a.astype(int) - b.astype(int)).sum(-1) > 30
    assert changed.sum() > 200  # the cup
    for (text, hue), img in zip(picks.items(), (a, b)):
        # The cup's pixels carry the picked hue (the coat's white highlights leave it alone).
        assert abs((_lab_hue(img[changed]) - hue + 180) % 360 - 180) < 15
    # The same request again: the cached PNG, and 304 when the browser has it.
    r = client.get("/api/preview.png", params={**params, "colour": "lab:50,45,30"})
    r2 = client.get("/api/preview.png", params={**params, "colour": "lab:50,45,30"},
                    headers={"If-None-Match": r.headers["etag"]})
    assert r2.status_code == 304


@needs_preview
def test_preview_follows_the_light_and_the_products_variants(client, tmp_path):
    base = {"product": "scene-cups", "width": 64, "height": 48, "adapt": "false"}
    d65 = decode_png(client.get("/api/preview.png", params={**base, "colour": "variant:green"})
                     .content, tmp_path, "d65.png")
    a = decode_png(client.get("/api/preview.png", params={**base, "colour": "variant:green",
                                                          "illuminant": "A"}).content,
                   tmp_path, "a.png")
    red = decode_png(client.get("/api/preview.png", params={**base, "colour": "original"})
                     .content, tmp_path, "red.png")
    # Incandescent light is redder than daylight: the whole frame's red/blue ratio grows.
    ratio = lambda img: img[..., 0].astype(float).mean() / img[..., 2].astype(float).mean()
    assert ratio(a) > 1.2 * ratio(d65)
    # The 'green' colourway against the file's red cup: green channel up, red down.
    cup = np.abs(d65.astype(int) - red.astype(int)).sum(-1) > 30
    assert d65[cup][:, 1].mean() > red[cup][:, 1].mean() + 20
    assert d65[cup][:, 0].mean() < red[cup][:, 0].mean() - 20


def test_invalid_preview_parameters_are_named(client):
    cases = {
        (("colour", "plaid"),): ["query", "colour"],
        (("colour", "spectrum:/etc/passwd"),): ["query", "colour"],
        (("illuminant", "D66"),): ["query", "illuminant"],
        (("illuminant", "upload:" + "0" * 32),): ["query", "illuminant"],
        (("product", "scene-nothing"),): ["query", "product"],
        (("part", "handle"),): ["query", "part"],
        (("width", "5000"),): ["query", "width"],
        (("colour", "variant:purple"),): ["query", "colour"],
    }
    for change, loc in cases.items():
        params = {"product": "scene-cups", "width": "64", "height": "48", **dict(change)}
        r = client.get("/api/preview.png", params=params)
        assert r.status_code == 422, (change, r.text)
        assert [d["loc"] for d in r.json()["detail"]] == [loc], change
    assert client.get("/api/preview.png").json()["detail"][0]["loc"] == ["query", "product"]


# --- render jobs ---------------------------------------------------------------------------------


@pytest.mark.slow
def test_job_lifecycle_from_submit_to_downloads(client, tmp_path):
    r = client.post("/api/jobs", json={"product": "scene-cups", "colour": "constant:0.5",
                                       "illuminants": ["D65", "A"], "width": 48, "height": 36,
                                       "spp": 4})
    assert r.status_code == 202, r.text
    job_id = r.json()["id"]
    assert r.headers["location"] == f"/api/jobs/{job_id}"
    job, seen = wait_job(client, job_id)
    assert job["state"] == "done", job["error"]
    progress = [j["progress"] for j in seen if j["state"] == "running"]
    assert progress == sorted(progress)
    res = job["result"]
    names = {f["name"]: f["url"] for f in res["files"]}
    assert {"render-1.png", "render-2.png", "render-1.exr", "delta-e.png", "report.json"} \
        <= set(names)
    img = decode_png(client.get(names["render-1.png"]).content, tmp_path)
    assert img.shape == (36, 48, 3)
    report = client.get(names["report.json"]).json()
    assert report["render"]["width"] == 48 and report["illuminants"][1]["key"] == "A"
    s = report["inconstancy"]
    # A neutral dye on the cup: adaptation explains the whole change (0 up to render noise and
    # the grey table's light), so no warning.
    assert s["dye_alone_dE00"] == pytest.approx(0, abs=1e-9)
    assert s["mean_colour_dE00"] < 0.5 and s["warning"] is False
    assert s["region"] == "the recoloured part"
    # The result survives a page reload: the same answer on a new request.
    assert client.get(f"/api/jobs/{job_id}").json()["result"]["inconstancy"] == s
    # Only the files the job wrote can be fetched.
    assert client.get(f"/api/jobs/{job_id}/files/state.json").status_code == 404
    assert client.get(f"/api/jobs/{job_id}/files/..%2Fstate.json").status_code in (404, 422)
    assert client.get(f"/api/jobs/{job_id}/files/progress.json").status_code == 404


@pytest.mark.slow
def test_queue_full_cancel_and_a_killed_worker(client):
    long = {"product": "scene-cups", "colour": "colorchecker:red", "width": 160, "height": 120,
            "spp": 2048, "illuminants": ["D65"]}
    a = client.post("/api/jobs", json=long).json()["id"]
    b = client.post("/api/jobs", json=long).json()["id"]
    c = client.post("/api/jobs", json=long)
    assert c.status_code == 202 and c.json()["state"] == "queued"
    assert c.json()["position"] == 1
    full = client.post("/api/jobs", json=long)
    assert full.status_code == 429 and "waiting" in full.json()["detail"]
    assert full.headers["retry-after"]
    # A queued job is cancelled at once.
    gone = client.delete(f"/api/jobs/{c.json()['id']}").json()
    assert gone["state"] == "cancelled"
    # Kill the worker running A: A fails with a message, B goes on.
    jobs = client.app.state.jobs
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        job = client.get(f"/api/jobs/{a}").json()
        if jobs.get(a).worker_pid and "render" in job["stage"]:
            break
        time.sleep(0.1)
    os.kill(jobs.get(a).worker_pid, signal.SIGKILL)
    failed, _ = wait_job(client, a, timeout=30)
    assert failed["state"] == "failed"
    assert "worker" in failed["error"] and "stopped unexpectedly" in failed["error"]
    assert client.get(f"/api/jobs/{b}").json()["state"] in ("running", "queued")
    # Cancel B while it runs (its worker stops at a pass, or is ended after the grace time).
    assert client.delete(f"/api/jobs/{b}").json()["cancel_requested"] is True
    cancelled, _ = wait_job(client, b, timeout=30)
    assert cancelled["state"] == "cancelled"
    # The broken slot is rebuilt: a new job runs to the end.
    small = {**long, "width": 32, "height": 24, "spp": 2}
    done, _ = wait_job(client, client.post("/api/jobs", json=small).json()["id"], timeout=60)
    assert done["state"] == "done", done["error"]


def test_invalid_job_requests_are_named(client):
    base = {"product": "scene-cups", "colour": "#8a3324"}
    cases = [
        ({"width": 5000}, ["body", "width"]),
        ({"spp": 0}, ["body", "spp"]),
        ({"illuminants": []}, ["body", "illuminants"]),
        ({"illuminants": ["D65", "nope"]}, ["body", "illuminants", 1]),
        ({"illuminants": ["A", "a"]}, ["body", "illuminants", 1]),
        ({"colour": "lab:500,0,0"}, ["body", "colour"]),
        ({"product": "../../etc"}, ["body", "product"]),
        ({"width": 640, "height": 480, "spp": 4096}, ["body", "spp"]),
        ({"where": "/tmp"}, ["body", "where"]),
    ]
    for change, loc in cases:
        r = client.post("/api/jobs", json={**base, **change})
        assert r.status_code == 422, (change, r.text)
        assert r.json()["detail"][0]["loc"] == loc, change
    assert client.get("/api/jobs/" + "0" * 32).status_code == 404
    assert client.get("/api/jobs/not-a-job").status_code == 422
    assert client.delete("/api/jobs/" + "f" * 32).status_code == 404


def test_finished_jobs_are_read_back_after_a_restart(tmp_path):
    from showroom.app.server.jobs import JobQueue

    done = tmp_path / ("a" * 32)
    done.mkdir()
    (done / "state.json").write_text(json.dumps({"state": "done", "params": {"spp": 4}}))
    (done / "report.json").write_text(json.dumps({"files": {"report.json": "this"}}))
    cut = tmp_path / ("b" * 32)
    cut.mkdir()
    (cut / "state.json").write_text(json.dumps({"state": "running", "params": {}}))
    (tmp_path / "not-a-job").mkdir()
    q = JobQueue(tmp_path, warm=False)
    assert q.get("a" * 32).state == "done" and q.get("a" * 32).report["files"]
    assert q.get("b" * 32).state == "failed" and "stopped" in q.get("b" * 32).error
    assert q.get("not-a-job") is None
    q.close()


def test_503_while_shutting_down(tmp_path):
    app = create_app(tmp_path, ServerOptions(scenes_dir=SCENES, warm_workers=False))
    with TestClient(app) as c:
        c.app.state.jobs.close()
        r = c.post("/api/jobs", json={"product": "scene-cups", "spp": 1})
        assert r.status_code == 503 and "shutting down" in r.json()["detail"]


# --- uploads -------------------------------------------------------------------------------------


def _spd_csv(name="A") -> bytes:
    import colour

    sd = colour.SDS_ILLUMINANTS[name]
    return ("wavelength,power\n" + "".join(f"{w:g},{v:.6f}\n" for w, v in
                                           zip(sd.wavelengths, sd.values))).encode()


@needs_preview
def test_uploaded_spd_lights_like_the_named_illuminant(client, data_dir, tmp_path):
    r = client.post("/api/uploads/spd",
                    files={"file": ("../../lamp A.csv", _spd_csv("A"), "text/csv")})
    assert r.status_code == 201, r.text
    spd = r.json()
    hexid = spd["id"].removeprefix("upload:")
    assert len(hexid) == 32 and spd["name"] == "lamp A.csv"
    stored = data_dir / "uploads" / "spd"
    assert sorted(p.name for p in stored.iterdir()) == [f"{hexid}.csv", f"{hexid}.json"]
    assert not (data_dir.parent / "lamp A.csv").exists()
    keys = [i["key"] for i in client.get("/api/illuminants").json()["illuminants"]]
    assert spd["id"] in keys
    base = {"product": "scene-cups", "colour": "colorchecker:blue", "width": 64, "height": 48}
    mine = decode_png(client.get("/api/preview.png", params={**base, "illuminant": spd["id"]})
                      .content, tmp_path, "mine.png")
    named = decode_png(client.get("/api/preview.png", params={**base, "illuminant": "A"})
                       .content, tmp_path, "named.png")
    # colour-science's A uploaded as a file is CIE A (both normalised the same way).
    assert np.abs(mine.astype(int) - named.astype(int)).max() <= 2


def test_bad_spd_uploads_are_refused(client, data_dir):
    stored = data_dir / "uploads" / "spd"
    before = set(stored.iterdir()) if stored.exists() else set()
    bad = {
        "binary": b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe",
        "words": b"wavelength,power\nblue,green\n",
        "not nanometres": b"100,1\n400,1\n2000,1\n",
        "ultraviolet only": b"250,1\n300,1\n350,1\n",
        "decreasing": b"500,1\n450,1\n400,1\n",
        "negative": b"400,1\n500,-1\n600,1\n",
        "empty": b"",
    }
    for what, data in bad.items():
        r = client.post("/api/uploads/spd", files={"file": (f"{what}.csv", data, "text/csv")})
        assert r.status_code == 422, (what, r.text)
        assert r.json()["detail"][0]["loc"] == ["body", "file"], what
    big = b"400,1\n" * (1 + (1 << 20) // 6)
    r = client.post("/api/uploads/spd", files={"file": ("big.csv", big, "text/csv")})
    assert r.status_code == 413 and r.json()["detail"][0]["loc"] == ["body", "file"]
    # Without a Content-Length (chunked), the body is counted as it arrives and cut off.
    def chunks():
        yield b"--b\r\nContent-Disposition: form-data; name=\"file\"; filename=\"s.csv\"\r\n\r\n"
        for _ in range(40):
            yield b"400,1\n" * 10_000
    r = client.post("/api/uploads/spd", content=chunks(),
                    headers={"content-type": "multipart/form-data; boundary=b"})
    assert r.status_code == 413 and r.json()["detail"][0]["loc"] == ["body", "file"]
    r = client.post("/api/uploads/spd", data={"other": "x"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "file"]
    after = set(stored.iterdir()) if stored.exists() else set()
    assert after == before  # nothing stored, not even a partial file


def tiny_glb(buffer_uri: str | None = None, magic: bytes = b"glTF") -> bytes:
    """A one-triangle GLB written by hand (glTF 2.0 §4.4: header, JSON chunk, BIN chunk)."""
    positions = np.array([[-0.5, 0, 0], [0.5, 0, 0], [0, 1, 0]], "<f4").tobytes()
    indices = np.array([0, 1, 2], "<u2").tobytes() + b"\0\0"
    blob = positions + indices
    buffer = {"byteLength": len(blob)}
    if buffer_uri is not None:
        buffer["uri"] = buffer_uri
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
           "nodes": [{"mesh": 0, "name": "tri"}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1,
                                       "material": 0}]}],
           "materials": [{"name": "grey", "doubleSided": True, "pbrMetallicRoughness": {
               "baseColorFactor": [0.5, 0.5, 0.5, 1.0], "metallicFactor": 0.0}}],
           "buffers": [buffer],
           "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36},
                           {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                          "min": [-0.5, 0, 0], "max": [0.5, 1, 0]},
                         {"bufferView": 1, "componentType": 5123, "count": 3,
                          "type": "SCALAR"}]}
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    chunks = struct.pack("<II", len(text), 0x4E4F534A) + text
    if buffer_uri is None:
        chunks += struct.pack("<II", len(blob), 0x004E4942) + blob
    return struct.pack("<4sII", magic, 2, 12 + len(chunks)) + chunks


@needs_preview
def test_uploaded_glb_becomes_a_product(client, data_dir, tmp_path):
    r = client.post("/api/uploads/glb", files={"file": ("../my chair.glb", tiny_glb(),
                                                        "model/gltf-binary")})
    assert r.status_code == 201, r.text
    product = r.json()["product"]
    assert product["id"].startswith("upload-") and product["title"] == "my chair.glb"
    hexid = product["id"].removeprefix("upload-")
    assert (data_dir / "products" / f"{hexid}.glb").read_bytes() == tiny_glb()
    assert product["id"] in [p["id"] for p in client.get("/api/products").json()["products"]]
    png = client.get("/api/preview.png", params={"product": product["id"], "colour": "#c03020",
                                                 "width": 48, "height": 36})
    assert png.status_code == 200, png.text
    assert decode_png(png.content, tmp_path).shape == (36, 48, 3)


def test_bad_glb_uploads_are_refused(client, data_dir):
    products = data_dir / "products"
    before = set(products.iterdir()) if products.exists() else set()
    cases = {
        "magic": tiny_glb(magic=b"glTf"),
        "outside file": tiny_glb(buffer_uri="../../../../etc/passwd"),
        "truncated": tiny_glb()[:-8],
        "not a glb": b"solid cube\nendsolid\n" * 4,
    }
    for what, data in cases.items():
        r = client.post("/api/uploads/glb", files={"file": (f"{what}.glb", data)})
        assert r.status_code == 422, (what, r.text)
        assert r.json()["detail"][0]["loc"] == ["body", "file"], what
    assert "outside file" in client.post(
        "/api/uploads/glb", files={"file": ("x.glb", cases["outside file"])}).text
    r = client.post("/api/uploads/glb", files={"file": ("big.glb", b"\0" * ((20 << 20) + 1))})
    assert r.status_code == 413
    after = set(products.iterdir()) if products.exists() else set()
    assert after == before


def test_glb_export_of_the_picked_colour(client):
    r = client.get("/api/export.glb", params={"product": "scene-cups",
                                              "colour": "colorchecker:blue"})
    assert r.status_code == 200, r.text
    data = r.content
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    assert (magic, version, length) == (b"glTF", 2, len(data))
    n, kind = struct.unpack_from("<II", data, 12)
    doc = json.loads(data[20:20 + n])
    variants = [v["name"] for v in doc["extensions"]["KHR_materials_variants"]["variants"]]
    assert variants == ["showroom pick"]
    assert client.get("/api/export.glb", params={"product": "scene-cups",
                                                 "colour": "original"}).status_code == 422


# --- faults found by probing: numbers that are not numbers, nested JSON -------------------------


def _glb_with_json(text: bytes) -> bytes:
    text += b" " * (-len(text) % 4)
    chunk = struct.pack("<II", len(text), 0x4E4F534A) + text
    return struct.pack("<4sII", b"glTF", 2, 12 + len(chunk)) + chunk


def test_non_finite_and_non_integer_numbers_are_422(client):
    base = '{"product": "scene-cups", "colour": "#8a3324", '
    cases = {  # raw JSON bodies: Python's reader takes NaN, Infinity and 1e400 (→ inf)
        '"tolerance": NaN}': ["body", "tolerance"],
        '"tolerance": Infinity}': ["body", "tolerance"],
        '"tolerance": -Infinity}': ["body", "tolerance"],
        '"tolerance": 1e400}': ["body", "tolerance"],
        '"spp": 1e400}': ["body", "spp"],
        '"width": NaN}': ["body", "width"],
        '"spp": true}': ["body", "spp"],
        '"spp": "16"}': ["body", "spp"],
        '"seed": 1.5}': ["body", "seed"],
        '"height": false}': ["body", "height"],
    }
    for tail, loc in cases.items():
        r = client.post("/api/jobs", content=base + tail,
                        headers={"content-type": "application/json"})
        assert r.status_code == 422, (tail, r.status_code, r.text)
        detail = r.json()["detail"]
        assert detail[0]["loc"] == loc, (tail, detail)
    # Non-finite numbers echoed back are text (JSON has no NaN).
    r = client.post("/api/jobs", content=base + '"tolerance": NaN}',
                    headers={"content-type": "application/json"})
    assert r.json()["detail"][0]["input"] == "nan"


def test_json_depth_counts_nesting_outside_strings():
    from showroom.app.server.uploads import json_depth

    assert json_depth('{"a": [1, {"b": "[[[[{{{"}]}') == 3
    assert json_depth("[]") == 1 and json_depth('"x"') == 0
    deep = "[" * 5000 + "]" * 5000
    assert json_depth(deep) == 5000
    assert json_depth(json.dumps({"asset": {"version": "2.0"}})) == 2


def test_glb_with_deeply_nested_json_is_422(client, data_dir):
    products = data_dir / "products"
    before = set(products.iterdir()) if products.exists() else set()
    for depth in (100, 100_000):  # deeper than glTF needs; past Python's recursion limit
        doc = b'{"asset": {"version": "2.0"}, "extras": ' + b"[" * depth + b"]" * depth + b"}"
        r = client.post("/api/uploads/glb", files={"file": ("deep.glb", _glb_with_json(doc))})
        assert r.status_code == 422, (depth, r.status_code, r.text[:200])
        assert "nested" in r.json()["detail"][0]["msg"]
    after = set(products.iterdir()) if products.exists() else set()
    assert after == before


def test_up_to_six_lights_and_no_repeats(client):
    base = {"product": "scene-cups", "colour": "#8a3324", "width": 16, "height": 16, "spp": 1}
    seven = ["D65", "A", "FL11", "D50", "F2", "LED-B3", "FL2"]
    r = client.post("/api/jobs", json={**base, "illuminants": seven})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "illuminants"]
    r = client.post("/api/jobs", json={**base, "illuminants": ["D65", "A", "FL11", "a"]})
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["body", "illuminants", 3]
    assert "light 2 again" in r.json()["detail"][0]["msg"]
    # More lights, fewer samples each: the total is bounded.
    big = {**base, "width": 640, "height": 480, "spp": 130}
    r = client.post("/api/jobs", json={**big, "illuminants": seven[:6]})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "spp"]


@pytest.mark.slow
def test_a_job_under_three_lights_compares_every_pair(client):
    from showroom.app.server.metamerism import dye_inconstancy
    from showroom.io.spectrum_syntax import illuminant_spectrum, reflectance_spectrum

    lights = ["D65", "A", "FL11"]
    r = client.post("/api/jobs", json={"product": "scene-cups", "colour": "colorchecker:cyan",
                                       "illuminants": lights, "width": 32, "height": 24,
                                       "spp": 2})
    assert r.status_code == 202, r.text
    job, _ = wait_job(client, r.json()["id"])
    assert job["state"] == "done", job["error"]
    res = job["result"]
    names = {f["name"] for f in res["files"]}
    assert {"render-1.png", "render-2.png", "render-3.png", "delta-e.png", "delta-e-1-3.png",
            "delta-e-2-3.png"} <= names
    pairs = res["pairs"]
    assert [p["keys"] for p in pairs["pairs"]] == [["D65", "A"], ["D65", "FL11"], ["A", "FL11"]]
    m = np.array(pairs["matrix_dE00"])
    assert m.shape == (3, 3) and np.allclose(m, m.T) and np.allclose(np.diag(m), 0)
    # The dye alone, per pair, is the measure of the ColorChecker's cyan between those lights.
    cyan = reflectance_spectrum("colorchecker:cyan")
    for p in pairs["pairs"]:
        a, b = (illuminant_spectrum(k) for k in p["keys"])
        assert p["dye_alone_dE00"] == pytest.approx(dye_inconstancy(cyan, a, b), abs=1e-3)
    assert pairs["worst_dE00"] == max(p["mean_colour_dE00"] for p in pairs["pairs"])
    assert res["inconstancy"]["keys"] == ["D65", "A"]


# --- adapted views: one transform for background, stage and product -----------------------------


def _chroma(rgb01) -> float:
    import colour

    lab = colour.XYZ_to_Lab(colour.sRGB_to_XYZ(np.asarray(rgb01, dtype=np.float64)))
    return float(np.hypot(lab[1], lab[2]))


def test_headroom_keeps_a_bright_white_neutral_when_adapted():
    from showroom.app.server.choices import resolve_illuminant
    from showroom.app.server.preview_service import adapt_to_d65, adaptation_headroom
    from showroom.colour.encoding import srgb_encode
    from showroom.render.preview.colour import illuminant_rgb

    for name in ("A", "FL11"):
        light = resolve_illuminant(name).spectrum
        lit = 0.92 * illuminant_rgb(light)  # a bright white floor under the light: R past 1
        assert lit.max() > 1.0
        k = adaptation_headroom(light)
        assert k >= lit.max() / 0.92 - 1e-9
        px = np.rint(srgb_encode(np.clip(lit / k, 0, 1)) * 255).astype(np.uint8)
        out = adapt_to_d65(px.reshape(1, 1, 3), light, k)[0, 0] / 255.0
        assert _chroma(out) <= 2.0, (name, out)
        # Without the headroom the light's cast clips first, and the adapted white turns cyan.
        clipped = np.rint(srgb_encode(np.clip(lit, 0, 1)) * 255).astype(np.uint8)
        bad = adapt_to_d65(clipped.reshape(1, 1, 3), light)[0, 0] / 255.0
        assert _chroma(bad) > 3.0 and bad[0] < bad[1], (name, bad)
    assert adaptation_headroom(resolve_illuminant("D65").spectrum) == pytest.approx(1, abs=0.02)


@needs_preview
def test_a_neutral_stage_stays_neutral_in_adapted_previews(client, tmp_path):
    """A glTF product on the showroom's grey stage (floor and background): C* ≤ 2 under A and
    FL11 with adaptation on, while the unadapted views show the light's cast."""
    from showroom.render.preview import Preview

    r = client.post("/api/uploads/glb", files={"file": ("stage.glb", tiny_glb())})
    assert r.status_code == 201, r.text
    pid = r.json()["product"]["id"]
    w, h = 96, 72
    scene = client.app.state.catalogue.scene(pid).with_size(w, h)
    with Preview(scene, w, h, samples=0) as p:
        floor = p.object_mask("showroom/floor")
        product = np.any([p.object_mask(o.name) for o in scene.objects
                          if not o.name.startswith("showroom/")], axis=0)
    background = ~floor & ~product
    assert floor.sum() > 100 and background.sum() > 30
    for light in ("A", "FL11"):
        views = {}
        for adapt in (True, False):
            png = client.get("/api/preview.png", params={
                "product": pid, "illuminant": light, "adapt": str(adapt).lower(),
                "width": w, "height": h})
            assert png.status_code == 200, png.text
            views[adapt] = decode_png(png.content, tmp_path, f"{light}-{adapt}.png") / 255.0
        for name, mask in (("floor", floor), ("background", background)):
            # Edge pixels blend in the product: the inner part of each region.
            assert _chroma(views[True][mask].mean(0)) <= 2.0, (light, name)
            assert _chroma(views[False][mask].mean(0)) > 10.0, (light, name)


# --- rooms and the user's own scenes and catalogues ----------------------------------------------


def test_a_placed_product_stands_on_its_slot_and_fits_it(client, tmp_path):
    from showroom.app.server.room import Slot, _bounds, compose_room, room_slots

    r = client.post("/api/uploads/glb", files={"file": ("tri.glb", tiny_glb())})
    pid = r.json()["product"]["id"]
    cat = client.app.state.catalogue
    room = cat.scene("scene-cups")
    product = cat.get(pid)
    scene, names, placements = compose_room(room, [(product, cat.scene(pid))], tmp_path)
    assert len(scene.objects) == len(room.objects) + 1 and len(names) == 1
    slot = room_slots(room, 1)[0]
    assert isinstance(slot, Slot)
    placed = [o for o in scene.objects if o.name in names]
    lo, hi = _bounds(placed)
    # The triangle (1 m wide, 1 m tall, from tiny_glb) stands on the slot's floor point...
    assert lo[1] == pytest.approx(slot.position[1], abs=1e-6)
    centre = 0.5 * (lo + hi)
    assert centre[0] == pytest.approx(slot.position[0], abs=1e-6)
    assert centre[2] == pytest.approx(slot.position[2], abs=1e-6)
    # ...scaled to the slot's footprint where it is larger, uniformly (height over width kept).
    scale = placements[0]["scale"]
    assert scale == pytest.approx(min(1.0, slot.footprint / 1.0), abs=1e-4)
    assert hi[1] - lo[1] == pytest.approx(scale * 1.0, abs=1e-4)


def test_room_requests_are_checked(client):
    base = {"room": "scene-cups", "width": 16, "height": 16, "spp": 1}
    cases = [
        ({"room": "nope"}, ["body", "room"]),
        ({"room_colour": "#ff0000"}, ["body", "room_colour"]),
        ({"items": [{"product": "scene-living-room"}]}, ["body", "items", 0, "product"]),
        ({"items": [{"product": "scene-cups", "colour": "lab:500,0,0"}]},
         ["body", "items", 0, "colour"]),
        ({"items": [{}] * 4}, ["body", "items"]),
        ({"illuminants": ["D65"] * 7}, ["body", "illuminants"]),
        ({"spp": True}, ["body", "spp"]),
    ]
    for change, loc in cases:
        r = client.post("/api/room/jobs", json={**base, **change})
        assert r.status_code == 422, (change, r.text)
        assert r.json()["detail"][0]["loc"] == loc, (change, r.json())
    rooms = client.get("/api/rooms").json()
    assert {"scene-cups", "scene-living-room"} <= {r["id"] for r in rooms["rooms"]}
    assert rooms["max_products"] == 3


def test_the_users_scene_and_catalogue_are_listed_first(tmp_path):
    from showroom.app.server.catalogue import catalogue_files

    files = catalogue_files(ROOT / "catalogues" / "season.toml")
    assert [f.name for f in files] == ["cups.toml", "living-room.toml", "swatch-board.toml"]
    mine = tmp_path / "my-room.toml"
    mine.write_text((SCENES / "cups.toml").read_text().replace('name = "cups"',
                                                               'name = "my room"', 1))
    app = create_app(tmp_path / "data", ServerOptions(
        scenes_dir=None, warm_workers=False, recovery_workers=0, files=((mine, "your scene"),)))
    with TestClient(app) as c:
        products = c.get("/api/products").json()["products"]
        assert products[0]["id"] == "scene-my-room" and products[0]["source"] == "your scene"
        assert [r["id"] for r in c.get("/api/rooms").json()["rooms"]] == ["scene-my-room"]
    bad = tmp_path / "bad.toml"
    bad.write_text('[[products]]\nname = "x"\nscene = "missing.toml"\n')
    with pytest.raises(InputError, match="no such file"):
        catalogue_files(bad)


def test_serve_refuses_a_missing_scene_or_catalogue_with_exit_2(tmp_path):
    import subprocess
    import sys

    exe = Path(sys.executable).with_name("showroom")
    for flag, value in (("--scene", tmp_path / "nope.toml"),
                        ("--catalogue", ROOT / "README.md")):
        r = subprocess.run([str(exe), "serve", flag, str(value), "--data", str(tmp_path / "d")],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 2, (flag, r.stderr)
        assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr
    assert not (tmp_path / "d").exists()


# --- photo uploads ----------------------------------------------------------------------------


def test_photo_uploads_are_checked_by_content(client, data_dir, tmp_path):
    from showroom.io.images import write_image

    png = tmp_path / "fabric.png"
    write_image(png, np.full((16, 24, 3), 0.4), bit_depth="uint8", encoding="srgb")
    r = client.post("/api/uploads/photo", files={"file": ("../my fabric.png", png.read_bytes())})
    assert r.status_code == 201, r.text
    assert r.json()["width"] == 24 and r.json()["height"] == 16
    assert r.json()["id"].startswith("photo:") and r.json()["name"] == "my fabric.png"
    photos = data_dir / "uploads" / "photos"
    before = set(photos.iterdir())
    cases = {"text": b"hello, not an image" * 10, "truncated png": png.read_bytes()[:60],
             "gif": b"GIF89a" + b"\0" * 64, "tiny": None}
    tiny = tmp_path / "tiny.png"
    write_image(tiny, np.zeros((4, 4, 3)), bit_depth="uint8", encoding="srgb")
    cases["tiny"] = tiny.read_bytes()
    for what, data in cases.items():
        r = client.post("/api/uploads/photo", files={"file": (f"{what}.png", data)})
        assert r.status_code == 422, (what, r.text)
        assert r.json()["detail"][0]["loc"] == ["body", "file"], what
    # A mask is PNG only.
    jpeg_magic = b"\xff\xd8\xff\xe0" + b"\0" * 64
    assert client.post("/api/uploads/mask", files={"file": ("m.jpg", jpeg_magic)}
                       ).status_code == 422
    assert set(photos.iterdir()) == before
    # A dress job names a stored photo by its id only.
    r = client.post("/api/dress/jobs", json={"product": "scene-cups", "photo": "../../etc/x",
                                             "colourways": {"a": "#808080"}})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "photo"]
    r = client.post("/api/dress/jobs", json={"product": "scene-cups", "photo": "photo:" + "0" * 32,
                                             "colourways": {"a": "#808080"}})
    assert r.status_code == 422 and "upload it again" in r.json()["detail"][0]["msg"]
