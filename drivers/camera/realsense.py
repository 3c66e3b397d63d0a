"""Intel RealSense through Open3D's ``t.io.RealSenseSensor`` (librealsense is built into
Open3D), with the same contract as the Azure Kinect: checked here first (USB listed,
modes valid), opened and read only inside its own camera process.

Open3D aligns depth to the colour stream, and the intrinsics it reports are the
colour stream's, so this kind always delivers frames in colour geometry
(``align_depth_to_colour`` must be true or unset). Timestamps are the camera
process's ``time.monotonic_ns()`` when a frame set arrives.
"""

import time
from dataclasses import dataclass

import numpy as np

from config.schema import CameraConfig, Intrinsics
from core.errors import ConfigError, DeviceError, DeviceTimeout
from drivers.camera.usb import USB_FIX, UsbFind, realsense_usb
from drivers.camera.process import ProcessCamera
from drivers.camera.source import SourceFrame, SourceInfo

COLOUR_RESOLUTIONS = {"480p": (640, 480), "720p": (1280, 720), "1080p": (1920, 1080)}
FPS = (6, 15, 30, 60)


def realsense_settings(config: CameraConfig) -> dict[str, str]:
    """Open3D's RealSenseSensorConfig map for the camera section; ConfigError names the field."""
    if config.align_depth_to_colour is False:
        raise ConfigError("camera.align_depth_to_colour=false is not available for a RealSense: Open3D aligns depth "
                          "to colour only; set it to true or remove it")
    if config.colour_resolution not in COLOUR_RESOLUTIONS:
        raise ConfigError(f"camera.colour_resolution={config.colour_resolution!r} is not a RealSense colour mode "
                          f"here; use one of {sorted(COLOUR_RESOLUTIONS)}")
    if config.fps not in FPS:
        raise ConfigError(f"camera.fps={config.fps} is not a RealSense rate; use one of {list(FPS)}")
    w, h = COLOUR_RESOLUTIONS[config.colour_resolution]
    if (w, h) != (config.intrinsics.width, config.intrinsics.height):
        raise ConfigError(f"camera.intrinsics is {config.intrinsics.width}x{config.intrinsics.height} but RealSense "
                          f"{config.colour_resolution} frames are {w}x{h}; set camera.intrinsics to {w}x{h}")
    fps = str(int(config.fps))
    settings = {"color_format": "RS2_FORMAT_RGB8", "color_resolution": f"{w},{h}", "depth_format": "RS2_FORMAT_Z16",
                "depth_resolution": "0,0", "color_fps": fps, "depth_fps": fps}
    if config.serial_number:
        settings["serial"] = config.serial_number
    return settings


def realsense_preflight(config: CameraConfig, *, usb_find: UsbFind | None = None) -> None:
    realsense_settings(config)
    if not realsense_usb(usb_find):
        raise DeviceError(f"no Intel RealSense (8086:*) on USB; {USB_FIX}")


@dataclass
class RealSenseSource:
    """The live RealSense; opened only inside the camera process."""

    config: CameraConfig

    def open(self) -> SourceInfo:
        import open3d as o3d

        cfg = self.config
        self._sensor = o3d.t.io.RealSenseSensor()
        try:
            if not self._sensor.init_sensor(o3d.t.io.RealSenseSensorConfig(realsense_settings(cfg)), cfg.device_index):
                raise DeviceError("Open3D refused the RealSense configuration")
            if not self._sensor.start_capture(False):
                raise DeviceError("the RealSense did not start streaming")
        except RuntimeError as exc:  # Open3D reports "no device connected" and bad modes this way
            raise DeviceError(f"RealSense {cfg.device_index} cannot be opened ({str(exc).strip()}); "
                              f"check the camera and camera.colour_resolution / fps") from exc
        meta = self._sensor.get_metadata()
        K = np.asarray(meta.intrinsics.intrinsic_matrix, float)
        intrinsics = cfg.intrinsics
        if cfg.use_factory_intrinsics:
            intrinsics = Intrinsics(width=meta.width, height=meta.height, fx=K[0, 0], fy=K[1, 1], cx=K[0, 2],
                                    cy=K[1, 2])
        if (meta.width, meta.height) != (cfg.intrinsics.width, cfg.intrinsics.height):
            raise ConfigError(f"the RealSense streams {meta.width}x{meta.height} but camera.intrinsics is "
                              f"{cfg.intrinsics.width}x{cfg.intrinsics.height}; set camera.intrinsics to match")
        scale = float(meta.depth_scale) or cfg.depth_scale
        return SourceInfo(intrinsics, scale, f"RealSense {meta.device_name}", str(meta.serial_number), live=True,
                          fps=float(cfg.fps))

    def read(self, timeout_s: float) -> SourceFrame:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                rgbd = self._sensor.capture_frame(True, True)
            except RuntimeError as exc:  # librealsense: frame timeout, device lost
                raise DeviceError(f"the RealSense stopped delivering frames ({str(exc).strip()}); is it unplugged?")
            if rgbd.is_empty():
                continue
            t_ns = time.monotonic_ns()
            colour = np.ascontiguousarray(rgbd.color.as_tensor().numpy()[..., :3], np.uint8)
            depth = rgbd.depth.as_tensor().numpy()
            return SourceFrame(t_ns, colour, np.ascontiguousarray(depth.reshape(depth.shape[:2]), np.uint16))
        raise DeviceTimeout(f"no frame set from the RealSense within {timeout_s} s")

    def close(self) -> None:
        sensor = getattr(self, "_sensor", None)
        if sensor is not None:
            try:
                sensor.stop_capture()
            except RuntimeError:
                pass  # it never started
            self._sensor = None


def realsense_camera(config: CameraConfig, *, name: str = "realsense", usb_find: UsbFind | None = None) -> ProcessCamera:
    """The RealSense as an RGBDCamera running in its own process (nothing is opened yet)."""
    return ProcessCamera(RealSenseSource(config), name=name, startup_timeout_s=config.startup_timeout_s,
                         max_restarts=config.max_restarts, preflight=lambda: realsense_preflight(config, usb_find=usb_find))
