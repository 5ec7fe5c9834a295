"""Parts and their readable names (showroom.region.parts); the sofa's and the chair's fabric
found among their parts (showroom.region.combine)."""

from __future__ import annotations

import pytest

from conftest import shared_file
from showroom.region.parts import (PartInfo, common_name_prefix, internal_id, material_says,
                                   part_label)


@pytest.mark.parametrize("info, prefix, expected", [
    (PartInfo("Shoe", "shoe", "phong1SG", "diffuseBeach.jpg"), "", "Shoe · diffuseBeach.jpg"),
    (PartInfo("upper", "knit", "phong1SG", "diffuseBeach.jpg"), "",
     "upper · knit · diffuseBeach.jpg"),
    (PartInfo("SheenChair_fabric", "SheenChair_fabric", "fabric Mystere Mango Velvet",
              "image2.png"), "SheenChair_", "fabric · Mystere Mango Velvet · image2.png"),
    (PartInfo("GlamVelvetSofa_legs", None, "GlamVelvetSofa_legs", None), "GlamVelvetSofa_",
     "legs"),
    (PartInfo(None, None, "phong1SG", None), "", "phong1SG"),  # nothing better to say
])
def test_part_labels(info, prefix, expected):
    assert part_label(info, prefix) == expected


def test_exporter_ids_are_recognised():
    for name in ("phong1SG", "lambert2SG", "Material.001", "material_3", "Material #12", ""):
        assert internal_id(name), name
    for name in ("knit", "upper", "fabric Mystere Mango Velvet", "GlamVelvetSofa_legs"):
        assert not internal_id(name), name


def test_common_prefix():
    assert common_name_prefix(["SheenChair_fabric", "SheenChair_wood"]) == "SheenChair_"
    assert common_name_prefix(["Shoe"]) == ""


def test_what_a_material_says():
    assert material_says(["GlamVelvetSofa_legs"], sheen=False, metallic=0, textured=False,
                         common_prefix="GlamVelvetSofa_")[0] is False  # 'Velvet' is the product
    assert material_says(["x"], sheen=True, metallic=1, textured=True)[0] is True
    assert material_says(["wood Brown"], sheen=False, metallic=1, textured=True)[0] is False
    assert material_says(["thing"], sheen=False, metallic=1, textured=False)[0] is False
    assert material_says(["Shoe", "phong1SG"], sheen=False, metallic=1, textured=True)[0] is None


@pytest.mark.parametrize("folder, name, fabric", [
    ("glam-velvet-sofa", "GlamVelvetSofa.glb", {"GlamVelvetSofa_fabric"}),
    ("sheen-chair", "SheenChair.glb", {"SheenChair_fabric"}),
])
def test_sofa_and_chair_auto_takes_the_fabric_parts_only(folder, name, fabric):
    """The legs and feet of the sofa, the wood frame, metal and label of the chair are left
    alone; the truth is the files' own part names."""
    from showroom.region.combine import find_regions

    regions = find_regions(shared_file(folder, name), size=64)
    chosen = {p for c in regions.candidates if c.number in regions.auto for p in c.parts}
    assert chosen == fabric
    for c in regions.candidates:
        assert "#" not in c.label and c.label
