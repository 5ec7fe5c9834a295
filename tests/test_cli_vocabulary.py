"""One vocabulary across the commands: an option name means one thing wherever it appears
(``--size``, ``--spp``, ``--illuminant``, ``-o``, ``--variant``), and the old spellings of the
renamed options still work for one release with a note on stderr."""

from __future__ import annotations

import argparse

import pytest

from showroom.app.cli import build_parser
from showroom.app.common import parse_size, square_size
from showroom.errors import InputError


@pytest.fixture(scope="module")
def commands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def _options(p: argparse.ArgumentParser):
    """Every option of a command and of its own sub-commands: ``(path, action)``."""
    for a in p._actions:
        if isinstance(a, argparse._SubParsersAction):
            for name, q in a.choices.items():
                for path, b in _options(q):
                    yield f"{name} {path}".strip(), b
        elif a.option_strings:
            yield "", a


def _every(commands, flag):
    return [(f"{c} {path}".strip(), a) for c, p in commands.items() for path, a in _options(p)
            if flag in a.option_strings]


def test_size_is_widthxheight_or_one_number_everywhere(commands):
    found = _every(commands, "--size")
    assert len(found) >= 7
    for where, a in found:
        if a.type is square_size:  # swatches and patches: a square, in the same syntax
            assert a.metavar == "N" and square_size("64") == square_size("64x64") == 64, where
        else:
            assert a.type is None and a.metavar == "WxH", where
    assert parse_size("640x480") == (640, 480) and parse_size("256") == (256, 256)
    with pytest.raises(InputError, match="expected WIDTHxHEIGHT"):
        parse_size("12by3")
    with pytest.raises(argparse.ArgumentTypeError, match="square"):
        square_size("64x48")


def test_spp_is_samples_per_pixel_everywhere(commands):
    found = _every(commands, "--spp")
    assert len(found) >= 3
    for where, a in found:
        assert a.type is int and "samples per pixel" in a.help, where


def test_illuminant_names_a_light_everywhere(commands):
    found = _every(commands, "--illuminant")
    assert {w.split()[0] for w, _ in found} >= {"product", "render", "crossval", "preview"}
    for where, a in found:
        if a.help == argparse.SUPPRESS:  # transfer's old spelling of --illuminant-transform
            assert where.startswith("transfer"), where
            continue
        assert "CIE" in a.help and a.metavar != "T.json", where
    assert _every(commands, "--illuminant-transform")[0][0] == "transfer"


def test_output_is_always_dash_o(commands):
    for where, a in _every(commands, "--output"):
        assert "-o" in a.option_strings and a.dest == "output", where
    for where, a in _every(commands, "-o"):
        assert "--output" in a.option_strings, where


def test_variant_is_a_gltf_colourway_and_mitsuba_has_its_own_name(commands):
    for where, a in _every(commands, "--variant"):
        if where.split()[0] in ("render", "crossval"):
            assert a.help == argparse.SUPPRESS and a.dest == "mitsuba_variant", where
        else:
            assert "KHR_materials_variants" in a.help, where
    assert {w for w, _ in _every(commands, "--mitsuba-variant")} == {"render", "crossval"}


@pytest.mark.parametrize("argv,dest,value", [
    (["render", "s.toml", "--variant", "llvm_ad_spectral"], "mitsuba_variant", "llvm_ad_spectral"),
    (["crossval", "--variant", "scalar_spectral"], "mitsuba_variant", "scalar_spectral"),
    (["transfer", "a.png", "-o", "b.png", "--body", "lab:50,0,0", "--illuminant", "T.json"],
     "illuminant", "T.json"),
])
def test_old_spellings_work_with_a_deprecation_note(argv, dest, value, capsys):
    args = build_parser([argv[0]]).parse_args(argv)
    assert getattr(args, dest) == value
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "deprecated" in err[0] and argv[-2] in err[0], err


def test_new_spellings_say_nothing(capsys):
    args = build_parser(["render"]).parse_args(["render", "s.toml", "--mitsuba-variant", "x",
                                                "--illuminant", "D65", "--illuminant", "A"])
    assert args.mitsuba_variant == "x" and args.illuminant == ["D65", "A"]
    assert capsys.readouterr().err == ""
    args = build_parser(["product"]).parse_args(["product", "cushion", "-o", "o",
                                                 "--variant", "Midnight"])
    assert args.variant == "Midnight"  # product's --variant: the glTF colourway
