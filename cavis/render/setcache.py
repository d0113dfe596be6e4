"""The fields a renderer derives from a metaball set, cached with the set: one cache, one rule.

A :class:`~cavis.metaball.MetaballSet` does not change once made, so what is
computed from it (the sun's optical depth on its lattice, the diffuse light's
fields, the diffusion's fluence) holds as long as the set lives and the
light it is computed for stays. Each field has a name and, besides the set,
a key: the frozen parts of the scene it depends on (the sun's direction, the
:class:`~cavis.scene.Optics`). The cache keeps one key per name and set, the
latest (an animation changes the set, not the sun; a sun that moves replaces
the field), and forgets a set's fields when the set is collected.

Every renderer that draws a set (billboards or march, offscreen or in a
scene, any camera) shares its fields: a camera move recomputes none of them.
Cached arrays are made read-only, since they are shared.
"""

from __future__ import annotations

import weakref

__all__ = ["per_set", "clear"]

_FIELDS = weakref.WeakKeyDictionary()  # set -> {name: (key, value)}


def per_set(metaballs, name, key, compute):
    """The field ``name`` of ``metaballs`` for ``key``, computed by ``compute()`` unless cached.

    Parameters
    ----------
    metaballs : cavis.metaball.MetaballSet
    name : str
        The field's name (one entry per name and set).
    key : hashable
        What the field depends on besides the set; a new key replaces the cached field.
    compute : callable
        Of no arguments; its result is cached and returned.
    """
    fields = _FIELDS.setdefault(metaballs, {})
    held = fields.get(name)
    if held is None or held[0] != key:
        held = (key, compute())
        fields[name] = held
    return held[1]


def clear():
    """Forget every cached field (a test that must start from empty caches)."""
    _FIELDS.clear()
