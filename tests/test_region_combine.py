"""The combined regions and the automatic choice (showroom.region.combine): synthetic atlases,
and the real shoe with its variants and with them stripped.

The shoe's truth is built from its files alone: the texels where any two of its three
colourways' base-colour textures differ by more than 20 8-bit codes in some channel (the knit
and the trims dyed with it; the white sole and the black trims are kept by every colourway).
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import benchmark_module, shared_file
from showroom.region.combine import choose_in_texture, find_regions, texture_candidates

# the shoe's truth and its variants-stripped copy, as benchmarks/bench_regions.py measures them
shoe_cases = benchmark_module("shoe_cases")


def _atlas(rng):
    """Four charts on a 64×64 atlas: a pink knit (two charts), a white smooth sole, a black
    knit; the bottom rows unused (padding)."""
    h = w = 64
    charts = np.zeros((h, w), np.int32)
    charts[:40, :16], charts[:40, 16:32] = 1, 2
    charts[:40, 32:48], charts[:40, 48:] = 3, 4
    rib = 0.8 + 0.2 * np.cos(np.pi * np.arange(w))[None, :] * (1 + 0.2 * rng.standard_normal((h, w)))
    tex = np.empty((h, w, 3))
    tex[:] = 0.5
    tex[charts == 1] = tex[charts == 2] = [0.85, 0.62, 0.6]
    tex *= rib[..., None]
    tex[charts == 3] = 0.92 + 0.002 * rng.standard_normal(((charts == 3).sum(), 3))
    tex[charts == 4] = (0.09 * rib[..., None] * np.ones(3))[charts == 4]
    return np.clip(tex, 0, 1), charts


def test_texture_candidates_follow_charts_and_colours(rng):
    tex, charts = _atlas(rng)
    subs = texture_candidates(tex, charts)
    assert len(subs) == 3
    pink = next(s for s in subs if s["lab"][1] > 8)
    np.testing.assert_array_equal(pink["mask"], (charts == 1) | (charts == 2))
    for s in subs:  # each region is a union of whole charts
        ids = np.unique(charts[s["mask"]])
        assert all(s["mask"][charts == i].all() for i in ids)


def test_material_maps_split_one_colour(rng):
    tex, charts = _atlas(rng)
    mats = np.zeros(charts.shape + (2,))
    mats[charts == 2, 1] = 0.6  # chart 2 is another material (metalness) of the same pink
    subs = texture_candidates(tex, charts, mats)
    assert len(subs) == 4


def test_the_chromatic_fabric_and_not_the_sole(rng):
    from showroom.region.texture_cues import fabric_evidence

    tex, charts = _atlas(rng)
    subs = texture_candidates(tex, charts)
    for s in subs:
        s["fabric"] = fabric_evidence(tex, s["mask"]).fabric
    chosen, why = choose_in_texture(subs, int((charts > 0).sum()))
    assert len(chosen) == 1 and subs[chosen[0]]["lab"][1] > 8, why
    white = next(s for s in subs if s["lab"][0] > 85)
    assert not white["fabric"]


# --- the real shoe ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def shoe_truth():
    return shoe_cases.truth_mask(shared_file("materials-variants-shoe", "glTF"))


def stripped_shoe(folder, image: str):
    """The shoe with KHR_materials_variants removed: one material, one texture."""
    return shoe_cases.stripped_shoe(shared_file("materials-variants-shoe", "glTF"), folder, image)


def _check(regions, truth):
    mask = regions.auto_mask(next(iter(regions.atlases)))
    assert mask is not None and mask.shape == truth.shape
    iou = (mask & truth).sum() / (mask | truth).sum()
    other = (mask & ~truth).sum() / (~truth).sum()
    assert iou >= 0.85, iou
    assert other <= 0.01, other
    return iou, other


def test_shoe_with_its_variants(shoe_truth):
    regions = find_regions(shared_file("materials-variants-shoe", "glTF",
                                       "MaterialsVariantsShoe.gltf"), size=512)
    chosen = [c for c in regions.candidates if c.number in regions.auto]
    assert [c.kind for c in chosen] == ["variants"] and chosen[0].fabric
    assert "colourways change" in regions.reason
    _check(regions, shoe_truth)


@pytest.mark.parametrize("colourway", ["Midnight", "Beach"])
def test_shoe_with_its_variants_stripped(shoe_truth, tmp_path, colourway):
    """One texture, no variants: the texture cues alone must find what the colourways dye."""
    path = stripped_shoe(tmp_path, f"diffuse{colourway}.jpg")
    regions = find_regions(path, size=512)
    assert regions.variants == ()
    assert all(c.kind != "variants" for c in regions.candidates)
    _check(regions, shoe_truth)
    sole = [c for c in regions.candidates if c.kind == "texture" and c.lab[0] > 85]
    assert sole and not any(c.fabric or c.number in regions.auto for c in sole)
