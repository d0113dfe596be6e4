"""``render.renderer = "auto"``: billboards where the clouds are thin, the ray marcher where not.

Two cheap numbers per frame (:func:`estimate`), the metaballs' optical thickness and the phase
function's peak over the image, choose the billboards (``"vtk"``) or the light-volume marcher
(``"vtk-march"``), cross-faded within :data:`BLEND` of either threshold; the choice depends on the
frame's own metaballs and the scene only (docs/method.md, 'Choosing the renderer: "auto"', has
the definitions and the measurements behind the thresholds and the band).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import make_renderer
from ._base import Renderer
from .camera import EyeCamera
from .optics import FOUR_PI, scene_phase
from .sun import light_direction

#: Metaball optical thickness above which "auto" marches.
THICKNESS = 0.5

#: Phase peak over the image (relative to isotropic) above which "auto" marches.
PHASE_PEAK = 1.25

#: Half-width of the cross-fade band around each threshold, relative to it
#: (measured: ``docs/method.md``, "Choosing a method without a jump")
BLEND = 0.05

def _ramp(value, threshold):
    """0 below the band ``threshold * (1 -+ BLEND)``, 1 above it, smoothstep across it."""
    if not math.isfinite(value):
        return 1.0 if value > 0 else 0.0
    u = (value - threshold * (1.0 - BLEND)) / (2.0 * BLEND * threshold)
    u = min(max(u, 0.0), 1.0)
    return u * u * (3.0 - 2.0 * u)


@dataclasses.dataclass(frozen=True)
class Estimate:
    """The two numbers "auto" decides by (docs/method.md, 'Choosing the renderer: "auto"')."""

    thickness: float
    phase_peak: float

    @property
    def march_weight(self):
        """The march's share of the frame, 0 (billboards) to 1 (the march); between them within the band."""
        return max(_ramp(self.thickness, THICKNESS), _ramp(self.phase_peak, PHASE_PEAK))

    @property
    def renderer(self):
        """The renderer of the larger share: ``"vtk-march"`` above either threshold, else ``"vtk"``."""
        return "vtk-march" if self.thickness > THICKNESS or self.phase_peak > PHASE_PEAK else "vtk"

    @property
    def method(self):
        """``"vtk"``, ``"vtk-march"``, or ``"blend"`` (both, cross-faded) inside the band."""
        w = self.march_weight
        return "vtk" if w <= 0.0 else "vtk-march" if w >= 1.0 else "blend"


def phase_peak(scene, camera=None):
    """Largest ``4 pi phase(theta)`` over the pixel directions of the scene's camera."""
    camera = EyeCamera.from_scene(scene.camera) if camera is None else camera
    _, directions = camera.rays()
    cos_theta = -(directions.reshape(-1, 3) @ light_direction(scene.sun))
    return float(FOUR_PI * scene_phase(scene.optics, cos_theta).max())


def thickness(metaballs, kappa):
    """``kappa * D * sum q^2 / sum q`` (0 for an empty set)."""
    q = np.asarray(metaballs.q, dtype=np.float64)
    total = float(q.sum())
    if total <= 0.0 or not math.isfinite(total):
        return 0.0
    # np.sum, not np.dot: a BLAS call here leaves OpenBLAS threads spinning through the frame's GL
    # render, which llvmpipe needs the cores for (measured: 25-35 % slower frames on 2 cores)
    return float(kappa) * float(metaballs.radius) * float(np.sum(q * q)) / total


def estimate(scene, metaballs, camera=None):
    """The :class:`~cavis.render.auto.Estimate` of one frame (``camera``: an EyeCamera, default the scene's)."""
    return Estimate(thickness(metaballs, scene.optics.kappa), phase_peak(scene, camera))


#: the renderers that march the light volume
MARCHERS = ("vtk-march", "numpy-march")


def march_weight(scene, metaballs, camera=None):
    """The march's share of this frame for ``scene.render.renderer``: 1 for the marchers, 0 for the others.

    For ``"auto"`` the :attr:`Estimate.march_weight` of :func:`estimate`
    (``camera``: an EyeCamera, default the scene's), what ``add_clouds`` draws by.
    """
    name = scene.render.renderer
    if name == "auto":
        return estimate(scene, metaballs, camera).march_weight
    return 1.0 if name in MARCHERS else 0.0


class AutoRenderer(Renderer):
    """Draws each frame with the renderer its :class:`~cavis.render.auto.Estimate` names.

    Parameters
    ----------
    scene : cavis.scene.Scene

    Attributes
    ----------
    last : Estimate or None
        The estimate of the last frame rendered.
    """

    def __init__(self, scene):
        self.scene = scene
        self.camera = EyeCamera.from_scene(scene.camera)
        self._peak = phase_peak(scene, self.camera)
        self._renderers = {}
        self.last = None

    def choose(self, metaballs):
        """The :class:`~cavis.render.auto.Estimate` of ``metaballs`` in this scene."""
        return Estimate(thickness(metaballs, self.scene.optics.kappa), self._peak)

    def _renderer(self, name):
        if name not in self._renderers:
            self._renderers[name] = make_renderer(dataclasses.replace(
                self.scene, render=dataclasses.replace(self.scene.render, renderer=name)))
        return self._renderers[name]

    def render(self, metaballs):
        """Render with the chosen method: (H, W, 3) float32 linear RGB."""
        self.last = self.choose(metaballs)
        w = self.last.march_weight
        if w <= 0.0 or w >= 1.0:
            return self._renderer(self.last.method).render(metaballs)
        billboards = self._renderer("vtk").render(metaballs)
        march = self._renderer("vtk-march").render(metaballs)
        return ((1.0 - w) * billboards.astype(np.float64) + w * march).astype(np.float32)

    def close(self):
        """Close the renderers made so far."""
        for r in self._renderers.values():
            r.close()
        self._renderers = {}
