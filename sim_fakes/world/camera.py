"""A fake RGB-D camera that ray-casts the simulated world, with the Azure Kinect's faults.

Depth model (constants in ``DepthNoise`` and ``CameraEffects``; sources in docs/simulation.md):
- rays leave through the lens: pixel centres (and ``sub_rays``^2 sub-rays per pixel) are
  undistorted with the intrinsics' distortion, so ``depth_to_cloud`` with that distortion
  puts points back where they were;
- a pixel's sub-rays are mixed: where their depths spread over ``edge_jump_m`` the ToF
  pixel is a blend (a flying pixel), which the sensor invalidates with probability
  ``edge_invalidation`` and otherwise reports at the mean depth;
- valid range [depth_min_m, depth_max_m]; the WFOV illumination circle; grazing incidence
  beyond ``max_incidence_rad`` reads 0;
- noise sigma(z) = (sigma_0 + k z^2)(1 + albedo_noise_gain (1 - albedo cos(incidence))),
  so dark and oblique surfaces are noisier, and below ``weak_return`` (albedo x cos) they
  read 0; then quantised to 1 mm;
- a per-capture systematic offset N(0, systematic_sigma_m) + U(-1, 1) systematic_per_m z,
  and a warm-up offset that decays with the camera's time on (``warmed_up_s`` before the
  simulation starts, plus simulated time);
- multipath: extra depth ``concave_bias_m`` where the pixel lies behind its neighbourhood
  (inside corners, cup interiors, object-table junctions), and ``specular_bias_m`` in
  ``specular_bias_patches`` discs on specular surfaces (wrong depth, not holes);
- specular surfaces also lose an 8 deg highlight cone and ``specular_dropout_patches`` discs;
- transparent surfaces: per pixel the background behind (``transparent_background``), a
  mix of glass and background (``transparent_mixed``), else no depth.
``CameraEffects.ideal`` turns all of the second list off (one ray per pixel, no bias, no mask).
Ground-truth instance and semantic masks (first sub-ray) are given for every pixel.
"""

from dataclasses import dataclass
from typing import Callable

import cv2
import numpy as np

from config.schema import CameraConfig, Intrinsics
from config.simulation_models import CameraEffects, DepthNoise
from core.errors import DeviceTimeout
from core.transforms import rotate
from drivers.interfaces import Health, RGBDCamera, RGBDFrame
from sim_fakes.world.clock import SimClock
from sim_fakes.world.shapes import CATEGORIES, CLUTTER_KINDS
from sim_fakes.world.world import World

SEMANTIC_CLASSES = ("background", "table") + CATEGORIES + CLUTTER_KINDS
HIGHLIGHT_RAD = np.radians(8.0)  # specular saturation cone around the mirror direction
TRANSPARENT_TINT = 0.35  # share of the object's own colour in what the camera sees through it
BACKGROUND_RGB = np.array([0.2, 0.22, 0.25])
CONCAVE_WINDOW_PX = 7  # neighbourhood for the multipath concavity test
CONCAVE_SCALE_M = 0.01  # depth behind the neighbourhood mean at which the concave bias is full


@dataclass(frozen=True)
class CameraTruth:
    """Per-pixel ground truth: instance ids (0 = nothing, i+1 = world.objects[i]) and classes."""

    instance: np.ndarray  # (H,W) int32
    semantic: np.ndarray  # (H,W) int32 index into SEMANTIC_CLASSES
    object_names: tuple[str, ...]  # instance id i+1 -> name


def pixel_rays(intr: Intrinsics, sub_rays: int = 1) -> np.ndarray:
    """(H,W,S,3) unit ray directions (camera frame) of S = sub_rays^2 points per pixel, through the lens."""
    offsets = (np.arange(sub_rays) + 0.5) / sub_rays - 0.5
    ou, ov = np.meshgrid(offsets, offsets, indexing="xy")
    v, u = np.mgrid[0:intr.height, 0:intr.width].astype(np.float64)
    uu = (u[..., None] + ou.ravel()).reshape(-1)
    vv = (v[..., None] + ov.ravel()).reshape(-1)
    if any(intr.distortion):
        pts = np.column_stack([uu, vv]).reshape(-1, 1, 2)
        xy = cv2.undistortPoints(pts, intr.K(), np.asarray(intr.distortion, float)).reshape(-1, 2)
    else:
        xy = np.column_stack([(uu - intr.cx) / intr.fx, (vv - intr.cy) / intr.fy])
    d = np.column_stack([xy, np.ones(len(xy))])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return d.reshape(intr.height, intr.width, sub_rays * sub_rays, 3)


class SimCamera(RGBDCamera):
    """Ray-casting RGB-D camera; ``T_world_camera`` is asked of ``pose_source`` at capture."""

    def __init__(self, config: CameraConfig, world: World, pose_source: Callable[[], np.ndarray],
                 noise: DepthNoise, clock: SimClock, seed: int = 0, name: str = "sim_camera",
                 effects: CameraEffects | None = None):
        super().__init__(name)
        self.config, self.world, self.pose_source, self.noise, self.clock = config, world, pose_source, noise, clock
        self.effects = effects or CameraEffects()
        self._rng = np.random.default_rng(seed)
        self._rays = pixel_rays(config.intrinsics, 1 if self.effects.ideal else self.effects.sub_rays)
        self.last_truth: CameraTruth | None = None
        self.frames = 0
        self.unplugged = False  # a fault to inject: no frames until plugged back

    def _connect(self) -> None:
        pass

    def _close(self) -> None:
        pass

    def _health(self) -> Health:
        if self.unplugged:
            return Health(ok=False, state="no frames", detail=f"{self.name}: the camera stopped sending frames; "
                          "check its USB link", counters={"frames": self.frames})
        return Health(ok=True, state="streaming", counters={"frames": self.frames})

    def intrinsics(self) -> Intrinsics:
        return self.config.intrinsics

    def capture(self, *, timeout_s: float = 1.0) -> RGBDFrame:
        self.require_connected()
        if self.unplugged:
            raise DeviceTimeout(f"{self.name}: no frame within {timeout_s} s; the camera stopped sending frames")
        frame, self.last_truth = self.render(self.pose_source())
        self.frames += 1
        return frame

    def render(self, T_world_camera: np.ndarray) -> tuple[RGBDFrame, CameraTruth]:
        """Ray-cast one frame from a camera pose (world frame)."""
        h, w, s = self._rays.shape[:3]
        local = self._rays.reshape(-1, 3)
        dirs_w = rotate(T_world_camera, local)
        rays = np.hstack([np.broadcast_to(T_world_camera[:3, 3], dirs_w.shape), dirs_w])
        hit = self.world.cast_rays(rays)
        index, t = hit["object_index"], hit["t_hit"]
        cos_inc = np.abs(np.einsum("ij,ij->i", hit["normals"], dirs_w))
        valid = self._surface_valid(index, t * local[:, 2], cos_inc)
        z = np.where(np.isfinite(t), t * local[:, 2], 0.0)
        z, valid = self._glass(z, valid, index, rays, local[:, 2], s)
        first = slice(None, None, s)  # sub-ray 0 of every pixel: colour and truth
        depth = self._mix(z.reshape(-1, s), valid.reshape(-1, s), index.reshape(-1, s))
        depth = self._depth_model(depth, cos_inc[first], index[first])
        colour = self._shade(index[first], cos_inc[first], rays[first])
        frame = RGBDFrame(self.clock.now_ns(), colour.reshape(h, w, 3), depth.reshape(h, w), self.config.depth_scale)
        return frame, self._truth(index[first].reshape(h, w))

    def _materials(self, index: np.ndarray) -> np.ndarray:
        return np.array([o.material for o in self.world.objects] + ["none"])[index]

    def _surface_valid(self, index, z, cos_inc) -> np.ndarray:
        """Sub-rays that return: a hit, in range, not grazing, not a specular highlight."""
        cfg, nz = self.config, self.noise
        valid = (index >= 0) & np.isfinite(z) & (z >= cfg.depth_min_m) & (z <= cfg.depth_max_m)
        incidence = np.arccos(np.clip(cos_inc, 0, 1))
        valid &= incidence <= nz.max_incidence_rad
        return valid & ~((self._materials(index) == "specular") & (incidence < HIGHLIGHT_RAD))

    def _glass(self, z, valid, index, rays, dir_z, s) -> tuple[np.ndarray, np.ndarray]:
        """Transparent hits: background behind, a glass/background mix, or no depth (per pixel)."""
        glass = self._materials(index) == "transparent"
        if not glass.any():
            return z, valid
        e = self.effects
        pixel_draw = np.repeat(self._rng.uniform(size=len(z) // s), s)
        if e.ideal:
            pixel_draw[:] = 1.0
        background = glass & (pixel_draw < e.transparent_background)
        mixed = glass & (pixel_draw >= e.transparent_background) & (pixel_draw < e.transparent_background + e.transparent_mixed)
        through = background | mixed
        z, valid = z.copy(), valid & ~glass
        if through.any():
            behind = self.world.cast_rays(rays[through], exclude_materials=("transparent",))
            zb = behind["t_hit"] * dir_z[through]
            ok = np.isfinite(zb) & (zb <= self.config.depth_max_m)
            zb = np.where(ok, zb, 0.0)
            z[through] = np.where(mixed[through], 0.5 * (zb + z[through]), zb)
            valid[through] = ok
        return z, valid

    def _mix(self, z, valid, index) -> np.ndarray:
        """(P,) pixel depth from its sub-rays: a blend at depth jumps, often invalidated there (0)."""
        count = valid.sum(axis=1)
        mean = np.where(count > 0, np.where(valid, z, 0).sum(axis=1) / np.maximum(count, 1), 0.0)
        if z.shape[1] == 1:
            return mean
        lo = np.where(valid, z, np.inf).min(axis=1)
        hi = np.where(valid, z, -np.inf).max(axis=1)
        edge = (count > 0) & ((hi - lo > self.effects.edge_jump_m) | (count < z.shape[1]))
        dropped = edge & (self._rng.uniform(size=len(mean)) < self.effects.edge_invalidation)
        return np.where(dropped, 0.0, mean)

    def _depth_model(self, z, cos_inc, obj_index) -> np.ndarray:
        cfg, nz, e = self.config, self.noise, self.effects
        h, w = cfg.intrinsics.height, cfg.intrinsics.width
        valid = z > 0
        specular = self._materials(obj_index) == "specular"
        valid &= ~self._patches(specular, nz.specular_dropout_patches)
        sigma = nz.sigma_0_m + nz.k_per_m * z ** 2
        if not e.ideal:
            valid &= self._illuminated()
            albedo = np.vstack([np.array([o.colour for o in self.world.objects]), np.zeros(3)]).mean(axis=1)[obj_index]
            sigma = sigma * (1 + e.albedo_noise_gain * (1 - albedo * cos_inc))
            valid &= albedo * cos_inc >= e.weak_return  # too little IR comes back from dark, oblique surfaces
            z = z + self._bias(z, valid, specular)
        noisy = z + self._rng.normal(0, 1, z.shape) * sigma
        raw = np.where(valid, np.round(noisy * cfg.depth_scale), 0)
        return np.clip(raw, 0, 65535).astype(np.uint16)

    def _bias(self, z, valid, specular) -> np.ndarray:
        """Systematic, warm-up and multipath depth offsets (m) of one capture."""
        e = self.effects
        h, w = self.config.intrinsics.height, self.config.intrinsics.width
        on_s = e.warmed_up_s + self.clock.now_ns() / 1e9
        bias = self._rng.normal(0, e.systematic_sigma_m) + self._rng.uniform(-1, 1) * e.systematic_per_m * z
        bias = bias + e.warmup_offset_m * np.exp(-on_s / e.warmup_tau_s)
        img = np.where(valid, z, 0).reshape(h, w).astype(np.float32)
        weight = cv2.blur(valid.reshape(h, w).astype(np.float32), (CONCAVE_WINDOW_PX,) * 2)
        around = cv2.blur(img, (CONCAVE_WINDOW_PX,) * 2) / np.maximum(weight, 1e-6)
        behind = np.clip((img - around) / CONCAVE_SCALE_M, 0, 1).ravel()
        bias = bias + e.concave_bias_m * np.where(valid, behind, 0.0)
        wrong = self._patches(specular, e.specular_bias_patches)
        return bias + np.where(wrong, e.specular_bias_m, 0.0)

    def _illuminated(self) -> np.ndarray:
        """The WFOV illumination circle around the image centre."""
        intr, e = self.config.intrinsics, self.effects
        v, u = np.mgrid[0:intr.height, 0:intr.width]
        r = np.hypot(u - (intr.width - 1) / 2, v - (intr.height - 1) / 2)
        return (r <= e.illumination_radius * intr.width / 2).ravel()

    def _patches(self, specular: np.ndarray, count: int) -> np.ndarray:
        """Random discs (3-12 px) on specular surfaces (lost or wrong depth from multipath / saturation)."""
        h, w = self.config.intrinsics.height, self.config.intrinsics.width
        lost = np.zeros((h, w), bool)
        candidates = np.flatnonzero(specular)
        if len(candidates) == 0:
            return lost.ravel()
        v, u = np.mgrid[0:h, 0:w]
        for centre in self._rng.choice(candidates, size=min(count, len(candidates))):
            cv, cu = divmod(int(centre), w)
            lost |= (v - cv) ** 2 + (u - cu) ** 2 < self._rng.uniform(3, 12) ** 2
        return lost.ravel() & specular

    def _shade(self, obj_index, cos_inc, rays) -> np.ndarray:
        """Headlight Lambert shading; transparent surfaces show the opaque scene behind, tinted."""
        colours = np.vstack([np.array([o.colour for o in self.world.objects]), BACKGROUND_RGB])
        lit = colours[obj_index] * (0.35 + 0.65 * cos_inc[:, None])
        lit[obj_index < 0] = BACKGROUND_RGB
        clear = self._materials(obj_index) == "transparent"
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
