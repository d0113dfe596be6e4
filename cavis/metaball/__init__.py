"""Metaballs: the continuous cloud density (docs/method.md, 'The continuous density', 'The billboards').

Pure NumPy/SciPy (no VTK). Names from the paper, owned here:

``D`` (``radius``)
    The effective radius of every metaball, world units (D / spacing cells).
``q``
    A metaball's center density (eq. 7): the mean of ``cld`` over the lattice
    points within D, in (0, 1]; metaballs with q = 0 are dropped.
``f``
    Wyvill's field function (:func:`field`), summed over the metaballs for the density (eq. 6).
``R``, ``A``
    A billboard's color texture (the chord integral of q f, eq. 8) and its transmittance
    (eq. 9), with ``kappa`` the extinction coefficient of cloud particles.
"""

from .center import center_density
from .chord import chord_integral, partial_chord_integral
from .wyvill import field, field_integral
from .set import LatticeGeometry, MetaballSet
from .texture import billboard_texture, quantize_q

__all__ = [
    "LatticeGeometry",
    "MetaballSet",
    "billboard_texture",
    "center_density",
    "chord_integral",
    "field",
    "field_integral",
    "partial_chord_integral",
    "quantize_q",
]
