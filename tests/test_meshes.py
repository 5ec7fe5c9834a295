"""Mesh generators: closed where they should be, outward, UVs, determinism, analytic sizes,
files."""

from __future__ import annotations

import math

import numpy as np
import pytest

from showroom.assets import meshes as M
from showroom.assets.mesh_cup import CupShape
from showroom.assets.mesh_sheets import DrapeShape
from showroom.errors import InputError

import trimesh

CLOSED = ["cup", "rounded_box", "cushion", "sofa"]
SHEETS = ["curtain", "drape", "floor", "wall", "patch"]


def merged(mesh):
    m = mesh.copy()
    m.merge_vertices(merge_tex=True, merge_norm=True)
    return m


@pytest.fixture(scope="module")
def built():
    return {name: M.generate_mesh(name) for name in M.MESH_GENERATORS}


def test_registry_lists_every_generator():
    assert set(CLOSED + SHEETS) == set(M.MESH_GENERATORS)


@pytest.mark.parametrize("name", CLOSED + SHEETS)
def test_uvs_normals_and_sizes(built, name):
    m = built[name]
    uv = m.visual.uv
    assert uv.shape == (len(m.vertices), 2)
    assert np.all(np.isfinite(uv)) and np.all(np.isfinite(m.vertices))
    # default texture coordinates span [0, 1] over the object's largest dimension
    assert uv.min() >= -1e-12 and uv.max() <= 1 + 1e-12
    # (a sofa's widest part, its back, sits between the arms: 0.81 of the width)
    assert uv.max() == pytest.approx(0.81 if name == "sofa" else 1.0, abs=0.02)
    n = m.vertex_normals
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-9)
    assert len(m.faces) <= 50_000
    assert np.all(m.area_faces > 0)  # no degenerate triangles (e.g. at the lathe's poles)


@pytest.mark.parametrize("name", CLOSED + SHEETS)
def test_deterministic(built, name):
    again = M.generate_mesh(name)
    a = built[name]
    for x, y in ((a.vertices, again.vertices), (a.faces, again.faces),
                 (a.visual.uv, again.visual.uv), (a.vertex_normals, again.vertex_normals)):
        assert np.array_equal(np.asarray(x), np.asarray(y))


@pytest.mark.parametrize("name", CLOSED)
def test_closed_meshes_are_watertight_and_outward(built, name):
    m = merged(built[name])
    assert m.is_watertight and m.is_winding_consistent
    for shell in m.split(only_watertight=False):
        assert shell.is_watertight
        assert shell.volume > 0  # counter-clockwise from outside
    # vertex normals point away from the inside: on average along (vertex − centroid)
    v = built[name].vertices
    assert np.mean(np.einsum("ij,ij->i", built[name].vertex_normals, v - v.mean(0))) > 0


def test_cup_with_handle_is_two_closed_shells():
    m = merged(M.cup(CupShape(handle=True)))
    assert m.is_watertight and m.body_count == 2
    assert all(s.volume > 0 for s in m.split(only_watertight=False))


def test_cup_volume_matches_two_frusta():
    # Hand computation: a hollow frustum, outer radii R0 (bottom) and R1 (top) over height H,
    # the cavity of the same taper from the base thickness b up, the wall t thick measured
    # normal to the wall (horizontal thickness t/cos(taper)).  V_frustum = πh/3 (r0² + r0 r1 + r1²).
    H, R1, R0, t, b = 0.09, 0.04, 0.028, 0.0025, 0.004
    m = M.cup(CupShape(height=H, radius_top=R1, radius_bottom=R0, wall=t, base=b, lip=0.0,
                       fillet=0.0004, segments=256))
    th = t / math.cos(math.atan2(R1 - R0, H))
    frustum = lambda h, r0, r1: math.pi * h / 3 * (r0 * r0 + r0 * r1 + r1 * r1)
    r_base = R0 + (R1 - R0) * b / H - th  # the cavity's radius at the top of the base
    expected = frustum(H, R0, R1) - frustum(H - b, r_base, R1 - th)
    assert m.volume == pytest.approx(expected, rel=0.01)
    lo, hi = m.bounds
    assert lo[1] == pytest.approx(0.0, abs=1e-12) and hi[1] == pytest.approx(H, abs=1e-3)
    assert hi[0] == pytest.approx(R1, rel=0.01)


def test_rounded_box_volume_is_the_minkowski_sum():
    # Steiner's formula for a box (a, b, c) grown by a ball of radius r:
    # V = abc + 2r(ab + bc + ca) + πr²(a + b + c) + 4/3 πr³.
    w, h, d, r = 0.8, 0.5, 0.6, 0.1
    a, b, c = w - 2 * r, h - 2 * r, d - 2 * r
    expected = (a * b * c + 2 * r * (a * b + b * c + c * a) + math.pi * r * r * (a + b + c)
                + 4 / 3 * math.pi * r**3)
    m = M.rounded_box(w, h, d, radius=r, round_steps=8)
    assert m.volume == pytest.approx(expected, rel=0.005)
    np.testing.assert_allclose(m.bounds, [[-w / 2, -h / 2, -d / 2], [w / 2, h / 2, d / 2]],
                               atol=1e-12)


def test_cushion_is_puffy():
    m = M.cushion(width=0.5, height=0.5, thickness=0.2, puff=0.5)
    v = m.vertices
    centre = np.abs(v[:, 2][np.hypot(v[:, 0], v[:, 1]) < 0.02]).max()
    assert centre == pytest.approx(0.1, abs=1e-9)  # full thickness at the centre
    rim = np.abs(v[:, 2][np.abs(v[:, 0]) > 0.2]).max()
    assert rim < 0.075  # thinner towards the edges


def test_sheets_face_their_side():
    up = M.floor(width=3, depth=2)
    assert np.allclose(up.face_normals, [0, 1, 0])
    np.testing.assert_allclose(up.bounds, [[-1.5, 0, -1], [1.5, 0, 1]])
    w = M.wall(width=4, height=2.5, uv_length=1.0)
    assert np.allclose(w.face_normals, [0, 0, 1])
    # uv_length 1: texture coordinates in metres (u = x + width/2, v = y)
    np.testing.assert_allclose(w.visual.uv, np.c_[w.vertices[:, 0] + 2.0, w.vertices[:, 1]],
                               atol=1e-12)
    p = M.patch(size=0.2)
    assert np.allclose(p.face_normals, [0, 0, 1]) and p.area == pytest.approx(0.04)
    np.testing.assert_allclose(p.visual.uv, p.vertices[:, :2] / 0.2 + 0.5, atol=1e-12)


def test_curtain_folds_and_keeps_cloth_length():
    width, height, depth, flare, pleats = 1.0, 2.0, 0.1, 0.5, 5
    m = M.curtain(width=width, height=height, pleats=pleats, depth=depth, flare=flare,
                  per_pleat=64, uv_length=1.0)
    lo, hi = m.bounds
    np.testing.assert_allclose([lo[0], hi[0], lo[1], hi[1]], [-0.5, 0.5, 0, 2], atol=1e-12)
    assert hi[2] == pytest.approx(0.5 * depth * (1 + flare), rel=1e-3)  # deepest at the hem
    # at the heading z = (depth/2) sin(2π·pleats·s): its arc length by quadrature, written out
    s = np.linspace(0, 1, 200001)
    x, z = (s - 0.5) * width, 0.5 * depth * np.sin(2 * np.pi * pleats * s)
    arc = np.hypot(np.diff(x), np.diff(z)).sum()
    top = m.vertices[:, 1] > height - 1e-9
    assert m.visual.uv[top, 0].max() == pytest.approx(arc, rel=2e-3)
    assert np.mean(m.vertex_normals[:, 2]) > 0.5  # faces +Z on the whole


@pytest.mark.parametrize("support", ["disc", "sphere"])
def test_drape_rests_on_its_support_and_hangs(support):
    top, radius = 0.7, 0.3
    m = M.drape(DrapeShape(size=1.2, radius=radius, support=support, top=top,
                           floor_height=0.0))
    v = m.vertices
    centre = np.argmin(np.hypot(v[:, 0], v[:, 2]))
    np.testing.assert_allclose(v[centre], [0, top, 0], atol=1e-9)
    assert v[:, 1].min() >= -1e-9  # not through the floor
    assert v[:, 1].min() < top - 0.25  # it hangs
    if support == "disc":
        # inside the table's radius the cloth lies flat on it, lengths kept: r = d (hand)
        flat = np.abs(v[:, 1] - top) < 1e-12
        r = np.hypot(v[flat, 0], v[flat, 2])
        d = np.hypot(*((m.visual.uv[flat] - 0.5) * 1.2).T)
        np.testing.assert_allclose(r, d, atol=1e-12)
    assert m.vertex_normals[centre, 1] > 0.99  # top side up


def test_registry_errors_list_the_choices():
    with pytest.raises(InputError, match="choose one of: cup, rounded_box"):
        M.generate_mesh("teapot")
    with pytest.raises(InputError, match="no parameter 'hieght'.*height="):
        M.generate_mesh("cup", hieght=0.1)
    with pytest.raises(InputError, match="positive"):
        M.generate_mesh("cup", height=-1.0)
    with pytest.raises(InputError, match="true or false"):
        M.generate_mesh("cup", handle=1)
    with pytest.raises(InputError, match="whole number"):
        M.generate_mesh("cup", segments=12.5)


@pytest.mark.parametrize("suffix", [".ply", ".obj"])
def test_write_mesh_round_trip_keeps_uvs(tmp_path, suffix):
    m = M.cushion(per_metre=30)
    path = M.write_mesh(m, tmp_path / f"c{suffix}")
    back = trimesh.load(path, process=False, force="mesh")
    np.testing.assert_allclose(back.vertices, m.vertices, atol=1e-6)
    np.testing.assert_array_equal(back.faces, m.faces)
    np.testing.assert_allclose(back.visual.uv, m.visual.uv, atol=1e-6)
    assert not list(tmp_path.glob(".*"))  # no temporary file left behind


def test_write_mesh_refuses_what_it_cannot_write(tmp_path):
    with pytest.raises(InputError, match="ply or .obj"):
        M.write_mesh(M.patch(), tmp_path / "x.stl")
    bare = trimesh.creation.box()
    with pytest.raises(InputError, match="texture coordinates"):
        M.write_mesh(bare, tmp_path / "x.ply")
    assert not (tmp_path / "x.ply").exists()


def test_mitsuba_reads_the_ply_texture_coordinates(tmp_path):
    import mitsuba as mi
    mi.set_variant("scalar_rgb")
    m = M.patch(size=0.5, divisions=3)
    for origin, expect in (("bottom-left", m.visual.uv),
                           ("top-left", np.c_[m.visual.uv[:, 0], 1 - m.visual.uv[:, 1]])):
        path = M.write_mesh(m, tmp_path / f"{origin}.ply", uv_origin=origin)
        shape = mi.load_dict({"type": "ply", "filename": str(path)})
        assert shape.has_vertex_texcoords()
        params = mi.traverse(shape)
        uv = np.array(params["vertex_texcoords"]).reshape(-1, 2)
        np.testing.assert_allclose(uv, expect, atol=1e-6)
        np.testing.assert_allclose(np.array(params["vertex_positions"]).reshape(-1, 3),
                                   m.vertices, atol=1e-6)
