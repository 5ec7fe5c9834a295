"""The Mitsuba 3 back-end: spectral, physical rendering to CIE XYZ (docs/architecture.md §Rendering).

One concept a module, lowest first: :mod:`.variants` (libLLVM discovery and the variant choice),
:mod:`.spectra` (spectra as Mitsuba dicts), :mod:`.register` (registering a Python plugin once
per variant), the plugins :mod:`.dye` (α(uv)·R(λ)),
:mod:`.sheen` (the Charlie sheen of KHR_materials_sheen) and :mod:`.gltf` (glTF 2.0's PBR BRDF),
:mod:`.render` (the XYZ film, loading a dict, rendering it), :mod:`.patches` (the renderer's own
flat-patch colorimetry check), :mod:`.materials` (a material → a BSDF dict), :mod:`.scene` (a
scene → a Mitsuba scene dict, meshes, lights), :mod:`.session` (one loaded scene re-dressed for a
grid of renders), :mod:`.masks` (object and texture-region masks from the primary rays) and
:mod:`.backend` (the ``"mitsuba"`` back-end of :mod:`showroom.render.backends`).

Nothing here imports Mitsuba or drjit at import time; the functions do, when called.  Import the
modules directly, e.g. ``from showroom.render.mitsuba.render import render_xyz``.
"""
