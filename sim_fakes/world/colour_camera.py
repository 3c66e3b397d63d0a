"""The colour stream of the simulated RGB-D camera at its own resolution, with textures.

The grid baseline needs the Azure Kinect's 720p colour camera (a ChArUco marker's bits
are ~2 px in the 512 px depth image). ``SimColourCamera`` ray-casts the world from the
same optical frame as the depth camera (colour registered to depth), ``supersample`` x
``supersample`` rays per pixel averaged where a textured object may appear (its projected
bounds; one ray per pixel elsewhere, to keep a 720p frame cheap), headlight Lambert shading as ``SimCamera``,
textured faces (``texture.PlanarTexture``) in their pattern's grey, and Gaussian grey-level
noise. No lens distortion, blur or exposure model: the simulated board is ideal.
"""

from typing import Callable

import numpy as np

from config.schema import Intrinsics
from core.transforms import apply, invert, rotate
from sim_fakes.world.camera import BACKGROUND_RGB, pixel_rays
from sim_fakes.world.world import World

AMBIENT = 0.35  # share of the shading that does not depend on incidence (as SimCamera)


class SimColourCamera:
    """Colour images (H, W, 3) uint8 RGB of the world from ``pose_source()`` (T_world_camera)."""

    def __init__(self, world: World, pose_source: Callable[[], np.ndarray], intrinsics: Intrinsics, *,
                 supersample: int = 2, pixel_noise: float = 2.0, seed: int = 0):
        self.world, self.pose_source, self.intr = world, pose_source, intrinsics
        self.supersample, self.pixel_noise = supersample, pixel_noise
        self._sub = pixel_rays(intrinsics, supersample).reshape(intrinsics.height * intrinsics.width, -1, 3)
        self._centre = pixel_rays(intrinsics, 1).reshape(-1, 3)
        self._rng = np.random.default_rng(seed)

    def K(self) -> np.ndarray:
        return self.intr.K()

    def capture(self) -> np.ndarray:
        return self.render(self.pose_source())

    def render(self, T_world_camera: np.ndarray) -> np.ndarray:
        fine = self._textured_pixels(T_world_camera)
        s = self._sub.shape[1]
        grey = self._shade(T_world_camera, self._centre[~fine])
        img = np.zeros((len(self._centre), 3))
        img[~fine] = grey
        if fine.any():
            img[fine] = self._shade(T_world_camera, self._sub[fine].reshape(-1, 3)).reshape(-1, s, 3).mean(axis=1)
        img = img.reshape(self.intr.height, self.intr.width, 3) * 255
        img = img + self._rng.normal(0.0, self.pixel_noise, img.shape[:2])[..., None]
        return np.clip(np.round(img), 0, 255).astype(np.uint8)

    def _textured_pixels(self, T_world_camera: np.ndarray) -> np.ndarray:
        """(H*W,) pixels inside the projected bounds of a textured object (grown by 2 px)."""
        h, w = self.intr.height, self.intr.width
        mask = np.zeros((h, w), bool)
        for obj in self.world.objects:
            if getattr(obj, "texture", None) is None:
                continue
            lo, hi = obj.world_bounds()
            corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
            cam = apply(invert(T_world_camera), corners)
            if np.any(cam[:, 2] <= 1e-3):
                return np.ones(h * w, bool)  # partly behind the camera: no safe bounds
            uv = cam[:, :2] / cam[:, 2:] * [self.intr.fx, self.intr.fy] + [self.intr.cx, self.intr.cy]
            u0, v0 = np.clip(np.floor(uv.min(axis=0)).astype(int) - 2, 0, [w, h])
            u1, v1 = np.clip(np.ceil(uv.max(axis=0)).astype(int) + 3, 0, [w, h])
            mask[v0:v1, u0:u1] = True
        return mask.ravel()

    def _shade(self, T_world_camera: np.ndarray, rays_camera: np.ndarray) -> np.ndarray:
        """(N,3) shaded colour in [0, 1] along camera-frame rays."""
        dirs = rotate(T_world_camera, rays_camera)
        origin = np.broadcast_to(T_world_camera[:3, 3], dirs.shape)
        hit = self.world.cast_rays(np.hstack([origin, dirs]))
        index, t, normals = hit["object_index"], hit["t_hit"], hit["normals"]
        cos_inc = np.abs(np.einsum("ij,ij->i", normals, dirs))
        colours = np.vstack([np.array([o.colour for o in self.world.objects]), BACKGROUND_RGB])
        base = colours[index].copy()
        for k, obj in enumerate(self.world.objects):
            texture = getattr(obj, "texture", None)
            sel = np.flatnonzero(index == k)
            if texture is None or not len(sel):
                continue
            grey = texture.sample(obj.T_world_object, origin[sel] + dirs[sel] * t[sel, None], normals[sel])
            printed = np.isfinite(grey)
            base[sel[printed]] = grey[printed, None]
        return np.where((index >= 0)[:, None], base * (AMBIENT + (1 - AMBIENT) * cos_inc[:, None]), BACKGROUND_RGB)
