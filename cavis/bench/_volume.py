"""The peer a PyVista user would reach for: ``Plotter.add_volume`` of the sampled density.

The density grid (:meth:`cavis.metaball.MetaballSet.density_grid`, 2 samples
per cell) is volume-rendered by VTK's GPU ray caster with emission and
absorption only (no shading, no shadows), opacity matched to kappa:

- VTK reads the scalar opacity transfer function as the opacity of a sample
  ``u`` world units long (``ScalarOpacityUnitDistance``) and corrects it to
  its sample distance ``dt`` as ``1 - (1 - a)^(dt / u)``. With
  ``a(rho) = 1 - exp(-kappa rho u)`` this is ``1 - exp(-kappa rho dt)``, the
  alpha of the ground truth's step. The transfer function is piecewise
  linear through :data:`OPACITY_POINTS` samples of ``a`` on [0, max rho].
- Every sample emits the constant color ``omega * phase(theta) * E_sun``
  with theta the angle between the sunlight and the direction to the eye at
  the image center, so the image is
  ``background * (1 - alpha) + sum T_k alpha_k c``: the ground truth's single
  scattering with the sun transmittance and the per-pixel phase replaced by
  1 and a constant.
- The 8-bit window holds ``c / max(c)``, rendered over a transparent black
  background and read back as RGBA; the linear image is
  ``max(c) * rgb + background * (1 - alpha)``.
"""

from __future__ import annotations

import copy

import numpy as np

from ..gl import require_gl
from ..render.background import background_radiance
from ..render.camera import EyeCamera
from ..render.optics import scene_phase
from ..render.sun import light_direction, sun_irradiance

OPACITY_POINTS = 256
"""Samples of the opacity transfer function."""

SAMPLES_PER_CELL = 2
"""Density samples per lattice cell along each axis."""


class VolumePeer:
    """``pyvista.Plotter.add_volume`` of the density, offscreen, with the scene's camera.

    Parameters
    ----------
    scene : cavis.scene.Scene
        Reads ``optics``, ``sun``, ``camera`` and ``background``.
    """

    def __init__(self, scene):
        require_gl()
        import pyvista as pv

        self.scene = scene
        cam = EyeCamera.from_scene(scene.camera)
        _, directions = cam.rays()
        self._background = background_radiance(scene.background, directions, scene.sun).reshape(cam.height, cam.width, 3)
        opt = scene.optics
        cos_theta = -float(cam.forward @ light_direction(scene.sun))
        self._color = opt.albedo * float(scene_phase(opt, np.array([cos_theta]))[0]) * sun_irradiance(scene.sun)
        self._pv = pv
        theme = copy.deepcopy(pv.global_theme)
        theme.multi_samples = 0
        theme.anti_aliasing = None
        self.plotter = pv.Plotter(off_screen=True, window_size=(cam.width, cam.height), theme=theme)
        self.plotter.set_background("black")
        self._actor = None

    def render(self, metaballs):
        """Sample the density and volume-render it; (H, W, 3) float32 linear RGB, row 0 at the top."""
        import vtk

        pv, sc = self._pv, self.scene
        values, origin, spacing = metaballs.density_grid(SAMPLES_PER_CELL)
        grid = pv.ImageData(dimensions=values.shape, spacing=(spacing,) * 3, origin=tuple(origin))
        grid.point_data["rho"] = values.ravel(order="F").astype(np.float32)
        if self._actor is not None:
            self.plotter.remove_actor(self._actor, render=False)
        rho_max = max(float(values.max()), 1e-12)
        self._actor = self.plotter.add_volume(grid, scalars="rho", clim=(0.0, rho_max), shade=False,
                                              show_scalar_bar=False, mapper="gpu")
        prop = self._actor.GetProperty()
        rho = np.linspace(0.0, rho_max, OPACITY_POINTS)
        opacity = vtk.vtkPiecewiseFunction()
        for r, a in zip(rho, -np.expm1(-sc.optics.kappa * rho * spacing)):
            opacity.AddPoint(float(r), float(a))
        prop.SetScalarOpacity(opacity)
        prop.SetScalarOpacityUnitDistance(spacing)
        scale = max(float(self._color.max()), 1e-12)
        color = vtk.vtkColorTransferFunction()
        for r in (0.0, rho_max):
            color.AddRGBPoint(r, *(self._color / scale))
        prop.SetColor(color)
        mapper = self._actor.GetMapper()
        mapper.SetAutoAdjustSampleDistances(False)
        mapper.SetSampleDistance(spacing / 2.0)
        cam, pc = sc.camera, self.plotter.camera
        pc.position, pc.focal_point, pc.up = cam.position, cam.focal_point, cam.up
        pc.view_angle = cam.fov
        self.plotter.renderer.ResetCameraClippingRange()
        self.plotter.render()
        rgba = self.plotter.screenshot(transparent_background=True, return_img=True).astype(np.float64) / 255.0
        alpha = rgba[..., 3:4]
        out = scale * rgba[..., :3] + self._background * (1.0 - alpha)
        return out.astype(np.float32)

    def close(self):
        """Release the window."""
        self.plotter.close()
