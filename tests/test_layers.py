"""The package's layers point one way (docs/architecture.md §Layers).

Every ``import`` and ``from … import`` in ``showroom/`` (module level or inside a function: a lazy
import is still a dependency) is read with :mod:`ast` and mapped to its top-level unit
(``showroom.texture.mapping`` → ``texture``).  A unit may import its own layer or lower ones, never
a higher one, and the graph of units has no cycle.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "showroom"

# Lowest first.  errors ← colour ← io: colour science is pure (no files); io reads images, scenes,
# spectra and the colour targets users type, and builds colour values from them.
# Two modules of assets sit higher than the package (they render, or stage, what the lower
# generators make): yarns renders fibre geometry through Mitsuba for cross-validation, products
# stages a generated fabric photograph with validate's helpers.  They are their own units here,
# and a seam to split off (docs/architecture.md §Open seams).
# The scene-level file formats of io (the scene TOML, glTF, meshes, the text forms of dyes and
# illuminants) build model values with colour science, generated assets and reflectance recovery,
# so they are one unit above those, below the renderers that read them.
SPLIT_UNITS = {"showroom.assets.yarns": "assets.yarns", "showroom.assets.products": "assets.products",
               "showroom.io.scene_toml": "io.scene", "showroom.io.gltf": "io.scene",
               "showroom.io.meshes": "io.scene", "showroom.io.spectrum_syntax": "io.scene"}
LAYERS: list[tuple[str, ...]] = [
    ("errors", "version", "lru"),
    ("model",),  # values only: imports errors, never io (io builds model values)
    ("colour",),
    ("io",),
    ("shading",),  # the dichromatic model: pure functions on linear arrays
    ("kernels",),  # the fused pixel loops: the model's constants from shading, tables from colour
    ("texture", "characterisation", "assets"),
    ("synthesis", "perception"),
    ("io.scene",),
    ("render", "region"),  # region: candidate regions of a product from its own cues
    ("assets.yarns",),
    ("validate",),
    ("assets.products",),
    ("pipeline",),
    ("app",),
    ("api",),  # the public API's functions, one module a concept (showroom/api/)
    ("__main__", "showroom"),  # the entry point and the public API's names (showroom/__init__.py)
]
RANK = {unit: i for i, layer in enumerate(LAYERS) for unit in layer}
# Upward imports known and not yet moved, each with the move that removes it.  The test fails on
# any other upward import and on an entry here that no longer exists (the list only shrinks).
KNOWN_UPWARD: dict[tuple[str, str], str] = {}


def _module_name(path: Path, package: Path = PACKAGE) -> tuple[str, str]:
    """(module, package it resolves relative imports against) of a file under showroom/."""
    parts = ("showroom",) + path.relative_to(package).with_suffix("").parts
    if parts[-1] == "__init__":
        mod = ".".join(parts[:-1])
        return mod, mod
    mod = ".".join(parts)
    return mod, mod.rsplit(".", 1)[0]


def imports_of(path: Path, root: Path = PACKAGE) -> list[tuple[int, str]]:
    """(line, absolute module) of every showroom import in a file, relative ones resolved."""
    _, package = _module_name(path, root)
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                if node.module:
                    found.append((node.lineno, ".".join(base + [node.module])))
                else:  # from .. import x: x may be a module or a name of the package
                    found += [(node.lineno, ".".join(base + [a.name])) for a in node.names]
            elif node.module:
                found.append((node.lineno, node.module))
    return [(line, m) for line, m in found if m == "showroom" or m.startswith("showroom.")]


def unit_of(module: str) -> str:
    for prefix, unit in SPLIT_UNITS.items():
        if module == prefix or module.startswith(prefix + "."):
            return unit
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "showroom"


def edges(root: Path = PACKAGE) -> dict[tuple[str, str], list[str]]:
    """(importing unit, imported unit) → the import sites, for imports between units."""
    out: dict[tuple[str, str], list[str]] = {}
    for path in sorted(root.rglob("*.py")):
        here = unit_of(_module_name(path, root)[0])
        for line, target in imports_of(path, root):
            there = unit_of(target)
            if there == "__version__" or (there == "showroom" and target.endswith(
                    "__version__")) or there == here:
                continue  # the version string, or a unit's own modules
            rel = path.relative_to(root.parent)
            out.setdefault((here, there), []).append(f"{rel}:{line} imports {target}")
    return out


def test_every_unit_has_a_layer():
    units = {p.name if p.is_dir() else p.stem for p in PACKAGE.iterdir()
             if (p.is_dir() and (p / "__init__.py").exists()) or (p.suffix == ".py"
                                                                  and p.stem != "__init__")}
    assert units - set(RANK) == set(), "add the new unit to LAYERS (and docs/architecture.md)"


def test_no_layer_imports_a_higher_one():
    upward = [site for (a, b), sites in edges().items() if RANK[b] > RANK[a] for site in sites]
    found = {(site.split(":")[0], site.split(" imports ")[1]) for site in upward}
    new = [site for site in upward
           if (site.split(":")[0], site.split(" imports ")[1]) not in KNOWN_UPWARD]
    assert new == [], "upward imports:\n" + "\n".join(new)
    assert set(KNOWN_UPWARD) <= found, f"moved, drop from KNOWN_UPWARD: {set(KNOWN_UPWARD) - found}"


def test_units_form_no_cycle():
    graph: dict[str, set[str]] = {}
    for a, b in edges():
        graph.setdefault(a, set()).add(b)
    state: dict[str, int] = {}

    def visit(u: str, trail: list[str]) -> None:
        state[u] = 1
        for v in sorted(graph.get(u, ())):
            if state.get(v) == 1:
                raise AssertionError("import cycle: " + " → ".join(trail + [u, v]))
            if v not in state:
                visit(v, trail + [u])
        state[u] = 2

    for u in sorted(graph):
        if u not in state:
            visit(u, [])


def test_package_init_imports_nothing_eagerly():
    """``import showroom`` stays light: its public functions' modules (showroom/api/) are imported
    when a name is first asked for (the version string, a constant of :mod:`showroom.version`, is
    the one eager import; the typed imports for type checkers sit under ``TYPE_CHECKING``)."""
    tree = ast.parse((PACKAGE / "__init__.py").read_text(encoding="utf-8"))
    eager = [n.lineno for n in tree.body if isinstance(n, ast.ImportFrom) and n.level
             and n.module != "version"
             or isinstance(n, ast.Import) and any(a.name.startswith("showroom") for a in n.names)]
    assert eager == []


def test_the_check_sees_an_upward_import(tmp_path):
    """The parser resolves relative imports, lazy ones included: a planted upward import is found."""
    fake = tmp_path / "showroom"
    (fake / "texture").mkdir(parents=True)
    (fake / "__init__.py").write_text("")
    (fake / "texture" / "__init__.py").write_text("")
    (fake / "texture" / "bad.py").write_text("def f():\n    from ..app.common import write_json\n")
    assert imports_of(fake / "texture" / "bad.py", fake) == [(2, "showroom.app.common")]
    assert list(edges(fake)) == [("texture", "app")]
    assert RANK["app"] > RANK["texture"]


@pytest.mark.parametrize("name", ["to_jsonable", "write_json"])
def test_json_helpers_are_one_function(name):
    """The JSON helpers have one owner, the I/O layer: no other module defines its own copy."""
    owners = sorted(str(p.relative_to(PACKAGE)) for p in PACKAGE.rglob("*.py")
                    if any(isinstance(n, ast.FunctionDef) and n.name == name
                           for n in ast.walk(ast.parse(p.read_text(encoding="utf-8")))))
    assert owners == ["io/jsonio.py"]
