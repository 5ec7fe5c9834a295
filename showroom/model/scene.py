"""A whole scene and its colourways: what a scene file or a glTF product loads into and every
back-end renders (the units and conventions of every value: :mod:`showroom.model`).

``Scene`` checks its cross-references (object names, materials, colourways) on construction and
makes its variations (``with_*``, ``only``, ``without``) as new values; it reads no file (the
loaders are in :mod:`showroom.io`, the illuminant by name in :mod:`showroom.colour.spectra`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Mapping

from ..errors import InputError
from .checks import frozen, set_fields
from .geometry import Object
from .lights import Camera, Light, Render
from .materials import Material
from .spectrum import Spectrum

__all__ = ["Colourway", "Scene"]


@dataclass(frozen=True)
class Colourway:
    """A named set of material assignments: ``materials`` maps object names (or a glTF group's
    name, meaning all its parts) to material names, ``variants`` maps glTF groups to a
    KHR_materials_variants variant."""

    name: str
    materials: Mapping[str, str] = field(default_factory=dict)
    variants: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self):
        set_fields(self, materials=frozen(self.materials), variants=frozen(self.variants))


# --- the scene ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Scene:
    """A whole scene: what :func:`showroom.io.scene_toml.load_scene` returns and back-ends render.

    ``objects`` the drawables (glTF files already expanded into one object per primitive);
    ``materials`` by name; ``colourways`` named material assignments (the cups' four colours);
    ``colourway`` the one applied, if any; ``path`` the scene file; ``assets`` the folder of
    generated assets it used.
    """

    objects: tuple[Object, ...]
    materials: Mapping[str, Material]
    lights: tuple[Light, ...]
    camera: Camera
    render: Render = field(default_factory=Render)
    colourways: Mapping[str, Colourway] = field(default_factory=dict)
    colourway: str | None = None
    name: str = ""
    description: str = ""
    path: Path | None = None
    assets: Path | None = None

    def __post_init__(self):
        objects = tuple(self.objects)
        lights = tuple(self.lights)
        materials = frozen(self.materials)
        names = [o.name for o in objects]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise InputError(f"object name {dup[0]!r} is used twice")
        lnames = [l.name for l in lights]
        dup = sorted({n for n in lnames if lnames.count(n) > 1})
        if dup:
            raise InputError(f"light name {dup[0]!r} is used twice")
        for key, m in materials.items():
            if not isinstance(m, Material) or m.name != key:
                raise InputError(f"material {key!r} is not a Material of that name")
        for o in objects:
            if o.material not in materials:
                raise InputError(
                    f"object {o.name!r}: unknown material {o.material!r}; defined: "
                    f"{', '.join(materials) or '(none)'}"
                )
        if self.colourway is not None and self.colourway not in self.colourways:
            raise InputError(f"unknown colourway {self.colourway!r}")
        set_fields(self, objects=objects, lights=lights, materials=materials,
                   colourways=frozen(self.colourways),
                   path=None if self.path is None else Path(self.path),
                   assets=None if self.assets is None else Path(self.assets))

    # look-ups
    def object(self, name: str) -> Object:
        for o in self.objects:
            if o.name == name:
                return o
        raise InputError(f"no object {name!r}; objects: {', '.join(self.object_names())}")

    def object_names(self) -> list[str]:
        return [o.name for o in self.objects]

    def groups(self) -> dict[str, list[str]]:
        """glTF groups → the names of their parts."""
        out: dict[str, list[str]] = {}
        for o in self.objects:
            if o.group is not None:
                out.setdefault(o.group, []).append(o.name)
        return out

    def material_of(self, obj: Object | str) -> Material:
        o = self.object(obj) if isinstance(obj, str) else obj
        return self.materials[o.material]

    def _targets(self, name: str) -> list[int]:
        """Indices of the objects a name means: an object, or every part of a glTF group."""
        idx = [i for i, o in enumerate(self.objects) if o.name == name or o.group == name]
        if not idx:
            choices = self.object_names() + list(self.groups())
            raise InputError(f"no object or glTF group {name!r}; choose one of: "
                             f"{', '.join(dict.fromkeys(choices))}")
        return idx

    # variations (each returns a new Scene)
    def with_illuminant(self, spectrum: Spectrum, label: str | None = None) -> "Scene":
        """Every light's spectrum replaced by ``spectrum`` (normalised as a light's is:
        :func:`showroom.colour.spectra.normalise_emitter`), intensities kept: the illuminant
        what-if.  ``label`` names the illuminant (default: the spectrum's name); by name or
        file: :func:`showroom.colour.spectra.scene_under`."""
        if not isinstance(spectrum, Spectrum):
            raise TypeError(f"with_illuminant takes a Spectrum, not {type(spectrum).__name__}; "
                            "for a name or a file use showroom.colour.spectra.scene_under")
        label = spectrum.name if label is None else label
        return replace(self, lights=tuple(l.with_spectrum(spectrum, label) for l in self.lights))

    def with_render(self, **settings) -> "Scene":
        return replace(self, render=replace(self.render, **settings))

    def with_size(self, width: int, height: int) -> "Scene":
        return self.with_render(width=width, height=height)

    def with_spp(self, spp: int) -> "Scene":
        return self.with_render(spp=spp)

    def with_seed(self, seed: int) -> "Scene":
        return self.with_render(seed=seed)

    def with_variant(self, variant: str | None) -> "Scene":
        """The back-end variant (Mitsuba), not a glTF variant: see :meth:`with_gltf_variant`."""
        return self.with_render(variant=variant)

    def with_camera(self, **settings) -> "Scene":
        return replace(self, camera=replace(self.camera, **settings))

    def with_material(self, name: str, material: str) -> "Scene":
        """Object ``name`` (or every part of the glTF group ``name``) drawn in ``material``."""
        if material not in self.materials:
            raise InputError(f"unknown material {material!r}; defined: "
                             f"{', '.join(self.materials)}")
        objects = list(self.objects)
        for i in self._targets(name):
            objects[i] = replace(objects[i], material=material)
        return replace(self, objects=tuple(objects))

    def with_materials(self, *materials: Material) -> "Scene":
        """Materials added or replaced (by name)."""
        merged = dict(self.materials)
        merged.update({m.name: m for m in materials})
        return replace(self, materials=merged)

    def with_dye(self, material: str, dye: Spectrum) -> "Scene":
        """``material``'s dye replaced (the 2-D cross-validation: one weave, two dyes)."""
        if material not in self.materials:
            raise InputError(f"unknown material {material!r}; defined: "
                             f"{', '.join(self.materials)}")
        return self.with_materials(self.materials[material].with_dye(dye))

    def with_gltf_variant(self, group: str, variant: str | None) -> "Scene":
        """The parts of glTF ``group`` switched to a KHR_materials_variants ``variant``
        (None: the file's default materials, kept in each part's ``variants['']``)."""
        idx = [i for i, o in enumerate(self.objects) if o.group == group]
        if not idx:
            raise InputError(f"no glTF group {group!r}; groups: {', '.join(self.groups())}")
        names = sorted({v for i in idx for v in self.objects[i].variants if v})
        if variant is not None and variant not in names:
            raise InputError(f"glTF group {group!r} has no variant {variant!r}; variants: "
                             f"{', '.join(names) or '(none)'}")
        objects = list(self.objects)
        for i in idx:
            o = objects[i]
            key = "" if variant is None else variant
            material = o.variants.get(key, o.variants.get("", o.material))
            objects[i] = replace(o, material=material, variant=variant)
        return replace(self, objects=tuple(objects))

    def with_colourway(self, name: str) -> "Scene":
        """The named colourway's materials and glTF variants applied."""
        if name not in self.colourways:
            raise InputError(f"unknown colourway {name!r}; colourways: "
                             f"{', '.join(self.colourways) or '(none)'}")
        cw = self.colourways[name]
        scene = self
        for group, variant in cw.variants.items():
            scene = scene.with_gltf_variant(group, variant)
        for obj, material in cw.materials.items():
            scene = scene.with_material(obj, material)
        return replace(scene, colourway=name)

    def without(self, *names: str) -> "Scene":
        """The scene without the named objects (or glTF groups)."""
        drop = {i for n in names for i in self._targets(n)}
        return replace(self, objects=tuple(o for i, o in enumerate(self.objects)
                                           if i not in drop))

    def only(self, *names: str) -> "Scene":
        """The scene with just the named objects (or glTF groups)."""
        keep = {i for n in names for i in self._targets(n)}
        return replace(self, objects=tuple(o for i, o in enumerate(self.objects) if i in keep))

    def used_materials(self) -> dict[str, Material]:
        """The materials some object uses."""
        used = {o.material for o in self.objects}
        return {k: m for k, m in self.materials.items() if k in used}
