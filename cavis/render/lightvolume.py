"""The light volume: density and sunlight on a grid, what the ray marchers sample.

For a set of metaballs and a sun direction the volume holds, on a regular grid covering the
metaballs' spheres, the density and the sun's optical depth per unit kappa, both exact at the grid
points and interpolated trilinearly between them, and the occupancy of its bricks
(docs/method.md, 'The light-volume marcher', says how and why). The grid's outer points have
density 0: clamped to the edge, a sample outside the grid reads 0, as it does in a skipped brick.
The volume does not depend on the camera (:func:`light_volume_key`); the light scattered more than
once is three more fields on the same grid (``multiple``) and the direction of the diffused light
on the diffusion's coarser grid (``direction``).
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
from scipy.ndimage import map_coordinates

from .grid import density_grid, depth_grid, lattice_grid_shape, resample
from .setcache import per_set
from .multiple import (diffuse_fields, fluence_field, flux_field, meet_again, multiple_weight, sky_first_order,
                       sky_lights, sky_weight, weight_factors)
from .sun import light_direction

# the grid's primitives (cavis.render.grid) are part of this module's API
__all__ = ["LightVolume", "Field", "light_volume", "scene_light_volume", "light_volume_key", "density_grid", "depth_grid", "lattice_grid_shape",
           "BRICK"]

#: Voxels per brick side of the occupancy grid.
BRICK = 8


def _trilinear(values, origin, spacing, points):
    """Each of ``values``' fields interpolated trilinearly at world points (M, 3), clamped to the grid's edge (float64)."""
    u = ((np.asarray(points, dtype=np.float64) - origin) / spacing).reshape(-1, 3).T
    return [map_coordinates(np.asarray(field, dtype=np.float64), u, order=1, mode="nearest") for field in values]


@dataclasses.dataclass(frozen=True, eq=False)
class Field:
    """A vector field on a regular grid of its own, read trilinearly (clamped to its edge).

    Attributes
    ----------
    values : numpy.ndarray
        (Qx, Qy, Qz, C) float32.
    origin : numpy.ndarray
        (3,) world position of grid point [0, 0, 0].
    spacing : float
    """

    values: np.ndarray
    origin: np.ndarray
    spacing: float

    def sample(self, points):
        """The field at world points (M, 3): (M, C) float64."""
        return np.stack(_trilinear(np.moveaxis(self.values, -1, 0), self.origin, self.spacing, points), axis=-1)

@dataclasses.dataclass(frozen=True, eq=False)
class LightVolume:
    """Density and sun optical depth on one grid.

    Attributes
    ----------
    density : numpy.ndarray
        (Px, Py, Pz) float32, rho at the grid points.
    sun_depth : numpy.ndarray
        (Px, Py, Pz) float32, optical depth per unit kappa to the sun.
    origin : numpy.ndarray
        (3,) world position of grid point [0, 0, 0].
    spacing : float
        Grid spacing (world units).
    occupancy : numpy.ndarray
        (Bx, By, Bz) bool: brick [b] covers voxels ``BRICK * b`` to
        ``BRICK * (b + 1)`` (inclusive, so that every sample whose trilinear
        stencil starts in the brick is inside it) and is True where any of
        them has density > 0.
    multiple : numpy.ndarray or None
        (Px, Py, Pz, 3) float32 where the scene's ``optics.scattering`` is
        ``"multiple"``: the sun factor of multiple scattering W
        (:func:`cavis.render.multiple.multiple_weight`), the sky's light F
        (:func:`cavis.render.multiple.sky_weight`) and the isotropic
        diffused light W_d (:func:`cavis.render.multiple.weight_factors`);
        with ``optics.sky_light`` in single scattering W and W_d are 0 and F
        is the sky's first order (:func:`cavis.render.multiple.sky_first_order`);
        None for single scattering without it.
    sky_only : bool
        Whether ``multiple`` holds the sky's light scattered once alone (W
        and W_d 0): the marchers then skip the diffused light's sum.
    direction : Field or None
        With ``multiple`` (not ``sky_only``): F_J of :func:`cavis.render.multiple.flux_field`,
        the direction of the diffused light, on the diffusion's grid (about one point per D);
        a sample sends ``max(W_d + F_J . omega_e, 0)`` toward the eye
        (:func:`cavis.render.multiple.diffused_toward`).
    """

    density: np.ndarray
    sun_depth: np.ndarray
    origin: np.ndarray
    spacing: float
    occupancy: np.ndarray
    multiple: np.ndarray | None = None
    sky_only: bool = False
    direction: Field | None = None

    @property
    def shape(self):
        """Grid points per axis."""
        return self.density.shape

    @functools.cached_property
    def texture_fields(self):
        """The fields in the layout of OpenGL's 3D textures (x fastest), float32, made once per volume.

        NumPy only, so a reading thread can make them ahead of a draw (the
        explorer's read-ahead does); the VTK marcher uploads them, then
        lets them go (:meth:`release_texture_fields`).

        Returns
        -------
        tuple of numpy.ndarray
            ``(fields, bricks, diffuse, direction)``: (Pz, Py, Px, 4) density, sun
            depth and the first two of ``multiple`` (0 without it);
            (Bz, By, Bx, 1) the occupancy, 0 or 1; (Pz, Py, Px, 1) the
            diffused light W_d, or a 2 x 2 x 2 zero where there is none;
            (Qz, Qy, Qx, 3) its direction F_J on the grid of ``direction``, or a
            2 x 2 x 2 zero.
        """
        def gl(array):  # (Px, Py, Pz, ...) -> (Pz, Py, Px, ...)
            return np.swapaxes(array, 0, 2)

        fields = np.empty(gl(self.density).shape + (4,), np.float32)
        fields[..., 0], fields[..., 1] = gl(self.density), gl(self.sun_depth)
        if self.multiple is None:
            fields[..., 2:] = 0.0
        else:
            fields[..., 2:] = gl(self.multiple[..., :2])
        bricks = np.ascontiguousarray(gl(self.occupancy)[..., None], np.float32)
        if self.multiple is None or self.sky_only:  # no diffused light
            diffuse = np.zeros((2, 2, 2, 1), np.float32)
        else:
            diffuse = np.ascontiguousarray(gl(self.multiple[..., 2:3]), np.float32)
        if self.direction is None:
            direction = np.zeros((2, 2, 2, 3), np.float32)
        else:
            direction = np.ascontiguousarray(gl(self.direction.values), np.float32)
        return fields, bricks, diffuse, direction

    def release_texture_fields(self):
        """Drop the arrays of :attr:`texture_fields` (made again if asked for)."""
        self.__dict__.pop("texture_fields", None)

    def voxel_coordinates(self, points):
        """Continuous grid coordinates ``(p - origin) / spacing`` of world points (..., 3)."""
        return (np.asarray(points, dtype=np.float64) - self.origin) / self.spacing

    def sample(self, points):
        """Trilinear (density, sun_depth) at world points (M, 3), clamped to the grid's edge.

        Returns
        -------
        rho, tau : numpy.ndarray
            (M,) float64 each.
        """
        return tuple(self._trilinear(points, (self.density, self.sun_depth)))

    def _trilinear(self, points, fields):
        """Each field interpolated trilinearly at world points, clamped to the grid's edge (float64)."""
        return _trilinear(fields, self.origin, self.spacing, points)

    def occupied(self, points):
        """Whether each world point (M, 3) lies in an occupied brick (False outside the grid)."""
        u = self.voxel_coordinates(points).reshape(-1, 3)
        inside = np.all((u >= 0.0) & (u <= np.asarray(self.shape) - 1), axis=1)
        b = np.clip(np.floor(u / BRICK).astype(np.int64), 0, np.asarray(self.occupancy.shape) - 1)
        return inside & self.occupancy[b[:, 0], b[:, 1], b[:, 2]]


def occupancy(density):
    """The occupancy bricks of a density grid (see :class:`LightVolume`)."""
    shape = np.asarray(density.shape)
    bricks = (shape - 1) // BRICK + 1
    positive = density > 0
    # a brick covers voxels [B b, B (b + 1)]: OR over the blocks and their next plane
    pad = [(0, int(n * BRICK + 1 - m)) for n, m in zip(bricks, shape)]
    grown = np.pad(positive, pad)
    for axis in range(3):
        nxt = np.zeros_like(grown)
        sl = [slice(None)] * 3
        sl[axis] = slice(0, -1)
        src = [slice(None)] * 3
        src[axis] = slice(1, None)
        nxt[tuple(sl)] = grown[tuple(src)]
        grown = grown | nxt
    core = grown[: bricks[0] * BRICK, : bricks[1] * BRICK, : bricks[2] * BRICK]
    return core.reshape(bricks[0], BRICK, bricks[1], BRICK, bricks[2], BRICK).any(axis=(1, 3, 5))


def light_volume(metaballs, direction, samples_per_radius=4):
    """The :class:`LightVolume` of ``metaballs`` lit along ``direction``.

    Parameters
    ----------
    metaballs : cavis.metaball.MetaballSet
    direction : array_like
        The sunlight's direction of travel (need not be unit).
    samples_per_radius : int
        Grid points per metaball radius D, at least (the grid of
        :mod:`cavis.render.grid`: 2 per cell for D = 2 cells and the default 4).

    Returns
    -------
    LightVolume
    """
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    radius = float(metaballs.radius)
    n = samples_per_radius  # render.volume_samples, >= 1: checked when its scene was made
    if len(metaballs) == 0:
        zero = np.zeros((2, 2, 2), np.float32)
        return LightVolume(zero, zero, np.zeros(3), radius, np.zeros((1, 1, 1), bool))
    density, origin, spacing = density_grid(metaballs, int(n))
    tau = depth_grid(metaballs, d, int(n), density, origin, spacing)
    density = density.astype(np.float32)
    return LightVolume(density, tau.astype(np.float32), np.asarray(origin, dtype=np.float64), float(spacing),
                       occupancy(density))


def light_volume_key(scene):
    """What :func:`scene_light_volume` depends on besides the metaballs: equal keys, equal volumes.

    The sun's direction and the grid's ``render.volume_samples`` (the depths
    are per unit kappa, so kappa is not in it), and where the sky lights the
    clouds (:func:`cavis.render.multiple.sky_lights`) the optics and the sky,
    which its fields W, F and W_d hold.
    """
    key = (scene.sun.elevation, scene.sun.azimuth, scene.render.volume_samples, scene.optics.scattering,
           sky_lights(scene.optics))
    if sky_lights(scene.optics):
        key += (scene.optics, scene.background)
    return key


def scene_light_volume(metaballs, scene):
    """The light volume of ``metaballs`` under the sun of ``scene``, at its ``render.volume_samples``.

    With its field ``multiple`` where the scene needs it (:class:`LightVolume`). Cached with the set
    (:func:`cavis.render.setcache.per_set`, keyed by :func:`light_volume_key`):
    a camera move, another renderer of the set or the explorer's read-ahead
    share one volume. Read it, never write it.
    """
    return per_set(metaballs, "light volume", light_volume_key(scene), lambda: _scene_light_volume(metaballs, scene))


def _scene_light_volume(metaballs, scene):
    """:func:`scene_light_volume`, computed."""
    volume = light_volume(metaballs, light_direction(scene.sun), scene.render.volume_samples)
    if not sky_lights(scene.optics) or len(metaballs) == 0:
        return volume
    if scene.optics.scattering != "multiple":  # the sky's first order on the column depths, no diffusion
        _, up, down, corner, step = diffuse_fields(metaballs)
        onto = (volume.origin, volume.spacing, volume.shape)
        up, down = (resample(f, corner, step, *onto) for f in (up, down))
        sky = sky_first_order(up, down, scene.optics.kappa, scene.background, sun=scene.sun)
        fields = np.zeros(volume.shape + (3,), np.float32)
        fields[..., 1] = sky
        return dataclasses.replace(volume, multiple=fields, sky_only=True)
    # the diffuse light's fields on the volume's grid: depths, not transmittances (docs/method.md), and the slowly
    # varying factors of W (cavis.render.multiple.weight_factors)
    kappa = scene.optics.kappa
    size, up, down, corner, step = diffuse_fields(metaballs)
    fluence, fluence_corner, fluence_step = fluence_field(metaballs, scene)
    onto = (volume.origin, volume.spacing, volume.shape)
    up, down, size = (resample(f, corner, step, *onto) for f in (up, down, size))
    octave, forward, isotropic = weight_factors(size, resample(fluence, fluence_corner, fluence_step, *onto),
                                                scene.optics, volume.sun_depth)
    fields = np.stack([multiple_weight(volume.sun_depth, octave, forward, kappa),
                       sky_weight(up, down, meet_again(size, kappa), kappa, scene.background, sun=scene.sun), isotropic], axis=-1)
    direction = Field(*flux_field(metaballs, scene))
    return dataclasses.replace(volume, multiple=fields.astype(np.float32), direction=direction)
