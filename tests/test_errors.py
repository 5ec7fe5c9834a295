"""The one choice-validation helper every registry uses (showroom.errors.validate_choice)."""

from __future__ import annotations

import pytest

from showroom.errors import InputError, fold_name, validate_choice


def test_exact_folded_and_aliased_names():
    choices = ("3x3", "root-polynomial")
    assert validate_choice("3x3", choices, "model") == "3x3"
    assert validate_choice(" Root_Polynomial ", choices, "model") == "root-polynomial"
    assert validate_choice("3×3", choices, "model") == "3x3"
    assert validate_choice("rp", choices, "model", aliases={"rp": "root-polynomial"}) == (
        "root-polynomial")
    assert fold_name(" Von Kries_CAT ") == "vonkries-cat"


def test_unknown_name_lists_the_choices():
    with pytest.raises(InputError, match=r"^unknown widget 'cog'; choose one of: a, b$"):
        validate_choice("cog", ("a", "b"), "widget")
    with pytest.raises(InputError, match="choose one of: full, partial"):
        validate_choice("Full", ("full", "partial"), "neighbourhood", fold=str)  # exact only


@pytest.mark.parametrize("call, message", [
    (lambda: __import__("showroom.texture.mapping", fromlist=["x"]).validate_method("nope"),
     "unknown mapping method 'nope'; choose one of: additive"),
    (lambda: __import__("showroom.colour.difference", fromlist=["x"]).delta_E([50, 0, 0], [50, 0, 0],
                                                                       "CIE 3000"),
     "unknown colour-difference method 'CIE 3000'; choose one of: CIE 1976"),
    (lambda: __import__("showroom.characterisation.camera", fromlist=["x"]).validate_method("lut"),
     "unknown camera model 'lut'; choose one of: 3x3, root-polynomial"),
    (lambda: __import__("showroom.synthesis.illuminant", fromlist=["x"]).validate_method("nope"),
     "unknown illuminant transform 'nope'; choose one of: 3x3, root-polynomial, cat"),
    (lambda: __import__("showroom.synthesis.illuminant", fromlist=["x"]).cat_name("nope"),
     "unknown chromatic adaptation transform 'nope'; choose one of:"),
])
def test_registries_report_through_the_helper(call, message):
    with pytest.raises(InputError) as info:
        call()
    assert str(info.value).startswith(message)


def _call(module: str, name: str, *args):
    return lambda: getattr(__import__(module, fromlist=["x"]), name)(*args)


@pytest.mark.parametrize("call, message", [
    (_call("showroom.characterisation.display", "validate_model", "crt"),
     "unknown display model 'crt'; choose one of: gog, lut"),
    (_call("showroom.synthesis.transfer", "validate_synthesis", "nope"),
     "unknown synthesis method 'nope'; choose one of: dichromatic, residual"),
    (_call("showroom.perception.texture_difference", "kw_relation", "purple"),
     "unknown colour centre 'purple'; choose one of:"),
    (_call("showroom.colour.cie", "whitepoint_xy", "D66"), "unknown illuminant 'D66'; choose one"),
    (_call("showroom.colour.spectra", "named_reflectance", "pantone", "red"),
     "unknown reflectance set 'pantone'; choose one of: colorchecker"),
    (_call("showroom.synthesis.reflectance", "recover_reflectance", (0.2, 0.2, 0.2), "D66"),
     "unknown illuminant 'D66'; choose one of: "),
])
def test_more_registries_report_through_the_helper(call, message):
    with pytest.raises(InputError) as info:
        call()
    assert str(info.value).startswith(message)


def test_registries_take_names_as_users_vary_them():
    from showroom.characterisation.display_profile import validate_model
    from showroom.colour.cie import whitepoint_xy
    from showroom.synthesis.transfer import validate_synthesis

    assert validate_model(" GOG ") == "gog" and validate_synthesis("Residual") == "residual"
    # CIE 15:2004 Table T.3: D65 for the 2° observer is x, y = 0.31272, 0.32903 (colour-science
    # tabulates them to four places).
    assert whitepoint_xy("d65") == pytest.approx([0.31272, 0.32903], abs=5e-5)
