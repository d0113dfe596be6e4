"""Test oracles of the VTK renderer: bounds the tests check its output against (not part of the package).

The ``"uint8"`` framebuffer blends in 8-bit buffers: each blend rounds its
inputs and its result to multiples of 1/255, so errors add up with the
number of billboards blended into a pixel (docs/method.md, the 8-bit
buffer). :func:`uint8_bound` states the bound.
"""

from __future__ import annotations

import numpy as np

#: One step of the 8-bit buffer.
UINT8_STEP = 1.0 / 255.0

#: Largest error one 8-bit blend adds, in steps: the transmittance blend
#: ``x * A`` rounds the factor A and the result (1/2 + 1/2 step); the radiance
#: blend ``x * A + R I`` rounds A, R I and the result (3/2 steps).
UINT8_STEPS_PER_BLEND = {"transmittance": 1.0, "radiance": 1.5}


def uint8_bound(blends, channel="transmittance"):
    """Largest difference between the 8-bit and the float32 buffer after ``blends`` blends.

    Each blend adds at most :data:`UINT8_STEPS_PER_BLEND` steps of 1/255, and
    later multiplications by A <= 1 only shrink earlier errors, so the bound
    is additive (values above 1 saturate and are not covered). The image
    ``background * alpha + rgb`` is then off by at most
    ``uint8_bound(k, "radiance") + background * uint8_bound(k, "transmittance")``.

    Parameters
    ----------
    blends : int or numpy.ndarray
        Number of billboards blended into the value.
    channel : {"transmittance", "radiance"}

    Returns
    -------
    numpy.ndarray
    """
    return np.asarray(blends) * (UINT8_STEPS_PER_BLEND[channel] * UINT8_STEP)
