"""``showroom regions PRODUCT -o DIR`` (showroom.app.cmd_regions)."""

from __future__ import annotations

import json

import numpy as np

from conftest import shared_file
from showroom.app.cli import main


def test_regions_of_the_stripped_shoe(tmp_path, capsys):
    from test_region_combine import stripped_shoe

    from showroom.io.images import read_image, read_mask

    folder = tmp_path / "shoe"
    folder.mkdir()
    path = stripped_shoe(folder, "diffuseBeach.jpg")
    out = tmp_path / "out"
    assert main(["regions", str(path), "-o", str(out), "--work-size", "128"]) == 0
    text = capsys.readouterr().out
    doc = json.loads((out / "regions.json").read_text())
    assert doc["auto"] and doc["reason"]
    assert (out / "regions.png").is_file()
    atlas = read_image(folder / "diffuseBeach.jpg")
    for c in doc["candidates"]:
        assert c["mask"] and (out / c["mask"]).is_file()
        m = read_mask(out / c["mask"])
        assert m.shape == atlas.shape  # atlas resolution
        assert abs(m.mean() - c["share"]) < 1e-4
        assert c["label"].startswith("Shoe · diffuseBeach.jpg")
        assert f"{c['number']:>2}" in text
    assert "phong1SG#" not in text and "auto (*)" in text
    assert not list(out.glob(".*"))  # no temporary left behind
    # the sole (white, smooth) is never the automatic choice
    whites = [c for c in doc["candidates"] if c["kind"] == "texture" and c["lab"][0] > 85]
    assert whites and all(c["number"] not in doc["auto"] for c in whites)


def test_a_part_without_texture_has_no_mask(tmp_path, capsys):
    out = tmp_path / "sofa"
    path = shared_file("glam-velvet-sofa", "GlamVelvetSofa.glb")
    assert main(["regions", str(path), "-o", str(out), "--work-size", "32"]) == 0
    doc = json.loads((out / "regions.json").read_text())
    fabric = [c for c in doc["candidates"] if c["number"] in doc["auto"]]
    assert [c["parts"] for c in fabric] == [["GlamVelvetSofa_fabric"]]
    assert all(c["mask"] is None and c["share"] is None for c in doc["candidates"])
    assert "whole" in capsys.readouterr().out


def test_bad_inputs_one_line_status_2(tmp_path, capsys):
    bad = tmp_path / "product.txt"
    bad.write_text("x")
    assert main(["regions", str(bad), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "product.txt" in err and "Traceback" not in err
    assert main(["regions", str(tmp_path / "missing.glb"), "-o", str(tmp_path / "o")]) == 2
    assert "missing.glb" in capsys.readouterr().err
    broken = tmp_path / "broken.glb"
    broken.write_bytes(b"glTF" + bytes(8))
    assert main(["regions", str(broken), "-o", str(tmp_path / "o")]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    afile = tmp_path / "afile"
    afile.write_text("")
    path = shared_file("glam-velvet-sofa", "GlamVelvetSofa.glb")
    assert main(["regions", str(path), "-o", str(afile)]) == 2
    assert not (tmp_path / "o").exists()
    np.testing.assert_equal(afile.read_text(), "")
