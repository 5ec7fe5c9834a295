"""Colour science, one owner a concept: the CIE observers and illuminants (:mod:`.cie`), the sRGB
encoding (:mod:`.encoding`), colour spaces (:mod:`.spaces`), colour differences
(:mod:`.difference`), spectral integration (:mod:`.spectral`), colour targets (:mod:`.targets`)
and the deferred import of colour-science, the reference (:mod:`.science`).

Import from the module that owns a name (``from showroom.colour.spaces import XYZ_to_Lab``);
this package's ``__init__`` deliberately re-exports nothing, so importing one concept costs only
that concept.
"""
