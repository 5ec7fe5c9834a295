"""UV charts rasterised to texels (showroom.region.charts): synthetic layouts with known
coverage, and the real shoe, whose colourways change whole charts."""

from __future__ import annotations

import numpy as np

from conftest import shared_file
from showroom.region.charts import (chart_majority, extend_to_padding, rasterise_charts,
                                    uv_islands)


def _quad(x0, y0, x1, y1):
    """Two triangles covering a UV rectangle (bottom-left origin), their own four vertices."""
    uv = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)
    return uv, np.array([[0, 1, 2], [0, 2, 3]])


def _mesh(*quads):
    uvs, faces, n = [], [], 0
    for uv, f in quads:
        uvs.append(uv)
        faces.append(f + n)
        n += len(uv)
    return np.concatenate(uvs), np.concatenate(faces)


def test_islands_are_the_connected_pieces_of_the_layout():
    uv, faces = _mesh(_quad(0, 0, 0.5, 1), _quad(0.5, 0, 1, 1))
    n, labels = uv_islands(uv, faces)
    # the two quads share the edge u = 0.5 in texture space: welded into one island
    assert n == 1
    uv, faces = _mesh(_quad(0, 0, 0.4, 1), _quad(0.6, 0, 1, 1))
    n, labels = uv_islands(uv, faces)
    assert n == 2 and list(labels) == [0, 0, 1, 1]


def test_rasterised_coverage_is_the_rectangle_exactly():
    uv, faces = _mesh(_quad(0, 0, 0.5, 1), _quad(0.75, 0.5, 1, 1))
    charts = rasterise_charts(uv, faces, (8, 8))
    # texel centres (c + 0.5)/8: the left half is columns 0-3; the second quad is the top
    # right quarter-width, upper half (rows 0-3 because row 0 is the top, v = 1)
    expected = np.zeros((8, 8), int)
    expected[:, :4] = 1
    expected[:4, 6:] = 2
    np.testing.assert_array_equal(charts, expected)


def test_a_tiled_face_is_wrapped_into_the_texture():
    uv, faces = _mesh(_quad(1.0, 0, 1.5, 1))  # the next repeat of a tiling texture
    charts = rasterise_charts(uv, faces, (4, 4))
    assert (charts[:, :2] == 1).all() and (charts[:, 2:] == 0).all()


def test_padding_takes_the_nearest_chart():
    charts = np.zeros((1, 10), int)
    charts[0, :3] = 1
    charts[0, 7:] = 2
    mask = charts == 2
    out = extend_to_padding(mask, charts)
    np.testing.assert_array_equal(out[0], [0, 0, 0, 0, 0, 1, 1, 1, 1, 1])


def test_chart_majority_snaps_to_whole_charts():
    charts = np.array([[1, 1, 1, 1, 2, 2, 2, 2]])
    mask = np.array([[1, 1, 1, 0, 0, 0, 0, 1]], bool)
    np.testing.assert_array_equal(chart_majority(mask, charts)[0], [1, 1, 1, 1, 0, 0, 0, 0])


def test_the_shoe_colourways_change_whole_charts():
    """The truth from the data: where the shoe's variants differ.  Nearly every chart of its
    layout is wholly changed or wholly kept, so a region made of charts can match it."""
    from showroom.io.gltf.read import load_gltf
    from showroom.io.images import read_image

    folder = shared_file("materials-variants-shoe", "glTF")
    part = load_gltf(folder / "MaterialsVariantsShoe.gltf").parts[0]
    ims = [read_image(folder / f"diffuse{v}.jpg").encoded_rgb()[::4, ::4] * 255
           for v in ("Beach", "Midnight", "Street")]
    differ = (np.abs(ims[0] - ims[1]).max(-1) > 20) | (np.abs(ims[0] - ims[2]).max(-1) > 20)
    charts = rasterise_charts(part.uv, part.faces, differ.shape)
    used = charts > 0
    assert 0.55 < used.mean() < 0.7  # the layout covers about 62 % of the atlas
    n = charts.max() + 1
    total = np.bincount(charts[used], minlength=n)
    inside = np.bincount(charts[used], weights=differ[used], minlength=n)
    frac = inside[1:] / np.maximum(total[1:], 1)
    mixed = total[1:][(frac > 0.1) & (frac < 0.9)].sum() / used.sum()
    assert mixed < 0.03
