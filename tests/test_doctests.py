"""The examples in the public API's docstrings run, and print what they say (numpydoc
``Examples`` sections, executed with :mod:`doctest`)."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = [
    "showroom",
    "showroom.colour.cie",
    "showroom.colour.difference",
    "showroom.colour.encoding",
    "showroom.colour.science",
    "showroom.colour.spaces",
    "showroom.colour.spectral",
    "showroom.colour.targets",
    "showroom.colour.whatif",
    "showroom.io.bundled",
    "showroom.io.targets",
    "showroom.pipeline.options",
]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name, tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache")) if name == "showroom" else None
    module = importlib.import_module(name)
    finder = doctest.DocTestFinder()
    tests = [t for t in finder.find(module, name) if t.examples]
    result = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for t in tests:
        result.run(t)
    summary = result.summarize(verbose=False)
    assert summary.failed == 0, f"{summary.failed} of {summary.attempted} examples of {name} failed"
    if name == "showroom":
        assert summary.attempted >= 5  # product, relight, predict_colour and more
