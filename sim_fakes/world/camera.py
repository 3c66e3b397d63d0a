"""A fake RGB-D camera that ray-casts the simulated world.

Depth model, Azure Kinect-like (NFOV unbinned):
- valid range [depth_min_m, depth_max_m]; outside it reads 0 (no depth);
- Gaussian noise sigma(z) = sigma_0 + k z^2 along the ray, quantised to 1 mm;
- grazing surfaces (incidence beyond max_incidence_rad) read 0, as the ToF
  return is too weak there;
- transparent objects read 0 where they are the first surface hit, while the
  colour shows what lies behind them, tinted;
- specular objects lose a near-normal highlight (saturation) and a few random
  patches (multipath), reseeded every capture.
Ground-truth instance and semantic masks are given for every pixel, whatever
the material, so perception can be scored where depth is missing.
"""

from dataclasses import dataclass
from typing import Callable

import numpy as np

from config.schema import CameraConfig, DepthNoise, Intrinsics
from core.transforms import rotate
from drivers.interfaces import Health, RGBDCamera, RGBDFrame
from sim_fakes.world.clock import SimClock
from sim_fakes.world.shapes import CATEGORIES, CLUTTER_KINDS
from sim_fakes.world.world import World

SEMANTIC_CLASSES = ("background", "table") + CATEGORIES + CLUTTER_KINDS
HIGHLIGHT_RAD = np.radians(8.0)  # specular saturation cone around the mirror direction
TRANSPARENT_TINT = 0.35  # share of the object's own colour in what the camera sees through it
BACKGROUND_RGB = np.array([0.2, 0.22, 0.25])


@dataclass(frozen=True)
class CameraTruth:
    """Per-pixel ground truth: instance ids (0 = nothing, i+1 = world.objects[i]) and classes."""

    instance: np.ndarray  # (H,W) int32
    semantic: np.ndarray  # (H,W) int32 index into SEMANTIC_CLASSES
    object_names: tuple[str, ...]  # instance id i+1 -> name


def pixel_rays(intr: Intrinsics) -> np.ndarray:
    """(H,W,3) unit ray directions in the camera frame."""
    v, u = np.mgrid[0:intr.height, 0:intr.width].astype(np.float64)
    d = np.stack([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, np.ones_like(u)], axis=-1)
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


class SimCamera(RGBDCamera):
    """Ray-casting RGB-D camera; ``T_world_camera`` is asked of ``pose_source`` at capture."""

    def __init__(self, config: CameraConfig, world: World, pose_source: Callable[[], np.ndarray],
                 noise: DepthNoise, clock: SimClock, seed: int = 0, name: str = "sim_camera"):
        super().__init__(name)
        self.config, self.world, self.pose_source, self.noise, self.clock = config, world, pose_source, noise, clock
        self._rng = np.random.default_rng(seed)
        self._rays = pixel_rays(config.intrinsics)
        self.last_truth: CameraTruth | None = None
        self.frames = 0

    def _connect(self) -> None:
        pass

    def _close(self) -> None:
        pass

    def _health(self) -> Health:
        return Health(ok=True, state="streaming", counters={"frames": self.frames})

    def intrinsics(self) -> Intrinsics:
        return self.config.intrinsics

    def capture(self, *, timeout_s: float = 1.0) -> RGBDFrame:
        self.require_connected()
        frame, self.last_truth = self.render(self.pose_source())
        self.frames += 1
        return frame

    def render(self, T_world_camera: np.ndarray) -> tuple[RGBDFrame, CameraTruth]:
        """Ray-cast one frame from a camera pose (world frame)."""
        h, w = self.config.intrinsics.height, self.config.intrinsics.width
        dirs_w = rotate(T_world_camera, self._rays.reshape(-1, 3))
        origin = np.broadcast_to(T_world_camera[:3, 3], dirs_w.shape)
        rays = np.hstack([origin, dirs_w])
        hit = self.world.cast_rays(rays)
        obj_index = hit["object_index"]
        z = hit["t_hit"] * self._rays.reshape(-1, 3)[:, 2]
        cos_inc = np.abs(np.einsum("ij,ij->i", hit["normals"], dirs_w))
        depth = self._depth_model(z, cos_inc, obj_index)
        colour = self._shade(obj_index, cos_inc, rays)
        truth = self._truth(obj_index.reshape(h, w))
        frame = RGBDFrame(self.clock.now_ns(), colour.reshape(h, w, 3), depth.reshape(h, w), self.config.depth_scale)
        return frame, truth

    def _depth_model(self, z, cos_inc, obj_index) -> np.ndarray:
        cfg, nz = self.config, self.noise
        valid = (obj_index >= 0) & np.isfinite(z) & (z >= cfg.depth_min_m) & (z <= cfg.depth_max_m)
        valid &= np.arccos(np.clip(cos_inc, 0, 1)) <= nz.max_incidence_rad
        materials = np.array([o.material for o in self.world.objects] + ["none"])
        mat = materials[obj_index]
        valid &= mat != "transparent"
        specular = mat == "specular"
        valid &= ~(specular & (np.arccos(np.clip(cos_inc, 0, 1)) < HIGHLIGHT_RAD))
        valid &= ~self._specular_patches(specular)
        z = np.where(np.isfinite(z), z, 0.0)
        noisy = z + self._rng.normal(0, 1, z.shape) * (nz.sigma_0_m + nz.k_per_m * z ** 2)
        raw = np.where(valid, np.round(noisy * cfg.depth_scale), 0)
        return np.clip(raw, 0, 65535).astype(np.uint16)

    def _specular_patches(self, specular: np.ndarray) -> np.ndarray:
        """Random discs of lost depth on specular surfaces (multipath / saturation)."""
        h, w = self.config.intrinsics.height, self.config.intrinsics.width
        lost = np.zeros((h, w), bool)
        candidates = np.flatnonzero(specular)
        if len(candidates) == 0:
            return lost.ravel()
        v, u = np.mgrid[0:h, 0:w]
        for centre in self._rng.choice(candidates, size=min(self.noise.specular_dropout_patches, len(candidates))):
            cv, cu = divmod(int(centre), w)
            lost |= (v - cv) ** 2 + (u - cu) ** 2 < self._rng.uniform(3, 12) ** 2
        return lost.ravel() & specular

    def _shade(self, obj_index, cos_inc, rays) -> np.ndarray:
        """Headlight Lambert shading; transparent surfaces show the opaque scene behind, tinted."""
        colours = np.vstack([np.array([o.colour for o in self.world.objects]), BACKGROUND_RGB])
        lit = colours[obj_index] * (0.35 + 0.65 * cos_inc[:, None])
        lit[obj_index < 0] = BACKGROUND_RGB
        materials = np.array([o.material for o in self.world.objects] + ["none"])
        clear = materials[obj_index] == "transparent"
        if clear.any():
            behind = self.world.cast_rays(rays[clear], exclude_materials=("transparent",))
            idx = behind["object_index"]
            cos_b = np.abs(np.einsum("ij,ij->i", behind["normals"], rays[clear, 3:]))
            back = np.where((idx >= 0)[:, None], colours[idx] * (0.35 + 0.65 * cos_b[:, None]), BACKGROUND_RGB)
            lit[clear] = (1 - TRANSPARENT_TINT) * back + TRANSPARENT_TINT * colours[obj_index[clear]]
        return np.clip(lit * 255, 0, 255).astype(np.uint8)

    def _truth(self, instance_index: np.ndarray) -> CameraTruth:
        classes = np.array([SEMANTIC_CLASSES.index("table" if o.role == "table" else o.shape.category)
                            for o in self.world.objects] + [0])
        return CameraTruth((instance_index + 1).astype(np.int32), classes[instance_index].astype(np.int32),
                           tuple(o.name for o in self.world.objects))
