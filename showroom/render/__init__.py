"""Rendering: two back-ends behind one protocol (docs/architecture.md §Rendering).

:mod:`.protocol` says what a back-end is (:class:`~.protocol.Renderer`, the common options, the
:class:`~.protocol.RenderResult`); :mod:`.backends` is their registry and dispatcher
(``render_scene(scene, backend="mitsuba")``, an unknown name refused with the choices).
:mod:`.mitsuba` is the spectral, physical back-end (Mitsuba 3, CIE XYZ); :mod:`.preview` the
real-time one (pyrender, not colorimetric).

Nothing here imports Mitsuba, drjit or pyrender at import time; the functions do, when called.
"""
