"""The ΔE map PNG drawn from a kept background: each map's pixels equal matplotlib's own complete
drawing of the same figure (a fresh figure, its constrained layout and 'antialiased' imshow,
written by ``savefig``), and a second map of a layout is made without matplotlib drawing."""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
import pytest

from showroom.validate import compare

matplotlib = pytest.importorskip("matplotlib")


def _read_rgb(path) -> np.ndarray:
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    assert inp is not None, path
    spec = inp.spec()
    pixels = np.asarray(inp.read_image(0, 0, 0, spec.nchannels, "uint8"))
    inp.close()
    if spec.nchannels == 4:  # matplotlib's PNG: RGBA, opaque throughout
        assert np.all(pixels[..., 3] == 255)
    return pixels[..., :3]


def _matplotlib_png(path, values, mask, vmax, extend, title=None):
    """matplotlib's full drawing of the map's figure: a new figure, savefig."""
    shown = np.ma.masked_invalid(np.ma.masked_array(values, mask=False if mask is None else ~mask))
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.5")
    fig, im = compare._map_figure(shown, cmap, vmax, title, extend)
    assert im.get_interpolation() == "antialiased"  # the picture as it always was
    fig.savefig(str(path), format="png")
    return path


def _count_draws(monkeypatch) -> dict:
    """Count matplotlib's drawing of figures and of artists onto them."""
    from matplotlib.figure import Figure

    counts = {"draw": 0, "draw_artist": 0}
    for name in counts:
        original = getattr(Figure, name)

        def counted(self, *args, _name=name, _original=original, **kwargs):
            counts[_name] += 1
            return _original(self, *args, **kwargs)

        monkeypatch.setattr(Figure, name, counted)
    return counts


def _maps(shape, seed):
    rng = np.random.default_rng(seed)
    h, w = shape
    yy, xx = np.mgrid[:h, :w]
    smooth = 1.5 + 1.5 * np.sin(xx / 7.0) * np.cos(yy / 5.0)
    first = np.abs(smooth + rng.normal(0, 0.4, shape))
    second = rng.random(shape) * 5.5
    for m in (first, second):
        m[h // 3, w // 4] = 8.0  # above the range: the colour bar's end and the over colour
    second[h // 2, w // 2] = np.nan  # shown as outside the mask, as is an infinity
    second[h // 2 + 1, w // 3] = np.inf
    return first, second


CASES = [
    # (rows, columns), mask, vmax: the run's 192² maps (a Hanning filter on the colours),
    # 96 rows of 128 (nearest neighbours on the data), just over threefold (150 x 97), a strip
    ((192, 192), "random", 5.0),
    ((96, 128), "ellipse", 5.0),
    ((150, 97), "random", 4.0),
    ((13, 200), None, 6.0),
]


def _mask(kind, shape, seed):
    if kind is None:
        return None
    h, w = shape
    if kind == "random":
        return np.random.default_rng(seed + 100).random(shape) < 0.8
    yy, xx = np.mgrid[:h, :w]
    return ((xx - w / 2) / (0.45 * w)) ** 2 + ((yy - h / 2) / (0.4 * h)) ** 2 < 1


@pytest.mark.parametrize("shape,mask_kind,vmax", CASES)
def test_a_kept_layout_draws_matplotlibs_pixels(tmp_path, monkeypatch, shape, mask_kind, vmax):
    monkeypatch.setattr(compare, "_FIGURES", OrderedDict())
    first, second = _maps(shape, seed=shape[0])
    mask = _mask(mask_kind, shape, shape[1])
    compare.write_delta_e_map(tmp_path / "first.png", first, mask, vmax=vmax)
    counts = _count_draws(monkeypatch)
    compare.write_delta_e_map(tmp_path / "second.png", second, mask, vmax=vmax)
    assert counts == {"draw": 0, "draw_artist": 0}  # from the kept background, no drawing
    monkeypatch.undo()
    for name, values in (("first", first), ("second", second)):
        want = _read_rgb(_matplotlib_png(tmp_path / f"{name}_mpl.png", values, mask, vmax, "max"))
        got = _read_rgb(tmp_path / f"{name}.png")
        assert got.shape == want.shape
        assert np.array_equal(got, want), f"{name}: {np.count_nonzero((got != want).any(-1))} px"


def test_the_picture_shows_the_values(tmp_path, monkeypatch):
    """The pasted image is the map: its grey outside the mask, the over colour above the range,
    viridis' ends at 0 and at the range's top, at the pixels matplotlib puts them."""
    monkeypatch.setattr(compare, "_FIGURES", OrderedDict())
    shape = (96, 128)
    values = np.zeros(shape)
    values[:, 64:] = 5.0
    values[40:56, 20:36] = 9.0
    mask = np.ones(shape, bool)
    mask[:10] = False
    compare.write_delta_e_map(tmp_path / "warm.png", values * 0.5 + 9.0 * (values > 5), mask,
                              vmax=5.0)
    got = _read_rgb(compare.write_delta_e_map(tmp_path / "map.png", values, mask, vmax=5.0))
    viridis = matplotlib.colormaps["viridis"]
    colours = {tuple(c) for c in got.reshape(-1, 3)}
    assert tuple(np.asarray(viridis(0.0, bytes=True))[:3]) in colours
    assert tuple(np.asarray(viridis(viridis.N - 1, bytes=True))[:3]) in colours  # top, over
    assert (127, 127, 127) in colours  # '0.5' grey as bytes (matplotlib truncates 127.5)


def test_the_matplotlib_drawing_on_the_kept_figure_is_the_same(tmp_path, monkeypatch):
    """The path for layouts the paste does not reproduce (matplotlib drawing the image onto the
    kept background) gives matplotlib's full drawing too."""
    monkeypatch.setattr(compare, "_FIGURES", OrderedDict())
    first, second = _maps((192, 192), seed=5)
    mask = _mask("random", (192, 192), 5)
    compare.write_delta_e_map(tmp_path / "first.png", first, mask, vmax=5.0)
    (canvas,) = compare._FIGURES.values()
    assert canvas.fast
    canvas.fast = False
    counts = _count_draws(monkeypatch)
    compare.write_delta_e_map(tmp_path / "second.png", second, mask, vmax=5.0)
    assert counts["draw_artist"] == 1 and counts["draw"] == 0
    monkeypatch.undo()
    want = _read_rgb(_matplotlib_png(tmp_path / "mpl.png", second, mask, 5.0, "max"))
    assert np.array_equal(_read_rgb(tmp_path / "second.png"), want)
