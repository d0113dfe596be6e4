"""Categorical colors of the automaton's states, kept as data.

The four bits of a cell (docs/method.md, 'Cell state') are ``hum`` (water vapor),
``act`` (about to turn into cloud), ``cld`` (cloud) and ``ext`` (about to
vanish). Slice views color each bit on its own (the bit's color where it is
1, :data:`NONE` where it is 0) or all four combined, where a cell with several
bits set shows the one latest in a cloud's life cycle
``hum -> act -> cld -> ext`` (:func:`combined_codes`).

Colors are 8-bit sRGB triples from the Okabe-Ito palette, which stays
distinguishable under the common color-vision deficiencies.
"""

from __future__ import annotations

import numpy as np

#: the state variables in life-cycle order; codes 1..4 of :func:`combined_codes`
STATES = ("hum", "act", "cld", "ext")

#: color of a cell whose bit (or every bit, combined) is 0
NONE = (224, 224, 224)

#: window background of every view (differs from :data:`NONE`, so empty cells show)
BACKGROUND = (255, 255, 255)

#: state name -> 8-bit sRGB color
COLORS = {
    "hum": (86, 180, 233),  # sky blue
    "act": (230, 159, 0),  # orange
    "cld": (0, 114, 178),  # blue
    "ext": (213, 94, 0),  # vermillion
}


def code_colors():
    """The color table of :func:`combined_codes`: uint8 (5, 3), row 0 :data:`NONE`, row ``c`` ``STATES[c - 1]``'s."""
    return np.array([NONE, *(COLORS[s] for s in STATES)], dtype=np.uint8)


def combined_codes(state):
    """Collapse the four bits of each cell (``state``: boolean arrays ``hum, act, cld, ext``) into one code.

    The codes are uint8 shaped like the bits: 0 where no bit is set, otherwise
    ``1 + index in STATES`` of the latest set bit in the life cycle
    (``ext`` over ``cld`` over ``act`` over ``hum``).
    """
    codes = np.zeros(np.shape(state["hum"]), dtype=np.uint8)
    for code, name in enumerate(STATES, start=1):
        codes[np.asarray(state[name], dtype=bool)] = code
    return codes


def bit_colors(bits, name):
    """Color the ``bits`` of state variable ``name``: its color where set, :data:`NONE` elsewhere (uint8, RGB last)."""
    table = np.array([NONE, COLORS[name]], dtype=np.uint8)
    return table[np.asarray(bits, dtype=bool).astype(np.intp)]


#: matplotlib color map of the cloud age (steps in a row with cld = 1: 0 for a new cloud cell, held at T_ext)
AGE_CMAP = "cividis"


def age_table(t_ext):
    """The color table of the cloud age, uint8 shaped (t_ext + 1, 3): one row per age 0..``t_ext``.

    ``t_ext`` is the cloud lifetime T_ext, where the age is held. The ages run
    through :data:`AGE_CMAP` (dark for a new cloud cell, light at T_ext), so
    every age of a run keeps its color at every step.
    """
    from matplotlib import colormaps

    t_ext = max(int(t_ext), 0)
    ramp = colormaps[AGE_CMAP](np.linspace(0.0, 1.0, t_ext + 1))[:, :3]
    return np.round(ramp * 255).astype(np.uint8)


def age_colors(age, cld, t_ext):
    """Color the cloud cells by their age (:func:`age_table`), the others :data:`NONE` (uint8, RGB last).

    Only cloud cells (``cld``) have an age (a cell without cloud has age 0
    too); ages beyond ``t_ext``, the top of the colors, take its color.
    """
    table = age_table(t_ext)
    colors = table[np.clip(np.asarray(age, dtype=np.int64), 0, len(table) - 1)]
    colors[~np.asarray(cld, dtype=bool)] = NONE
    return colors
