"""Azure Kinect through Open3D's ``AzureKinectSensor``, always in its own process.

Open3D loads libk4a lazily, and destroying an ``AzureKinectSensor`` when the library
is missing aborts the whole process. So, before any sensor object exists:
1. here, in the supervisor (:func:`azure_kinect_preflight`): the modes in the config
   are valid, ``ctypes.util.find_library("k4a")`` finds libk4a and the camera is
   listed on USB (045e:097c depth, 045e:097d colour);
2. in the camera process (:class:`AzureKinectSource`): libk4a.so loads, libk4a
   counts the device, and its factory calibration is read (``drivers.camera.k4a``).
Only then is the sensor built and connected, inside the camera process.

Frames: with ``align_depth_to_colour`` Open3D warps depth into the colour camera
(frames at the colour resolution, colour intrinsics); without it (the default for
this kind) colour is registered to the depth camera here (``drivers.camera.registration``),
giving frames in the depth mode's size with depth intrinsics. Timestamps are the
camera process's ``time.monotonic_ns()`` when Open3D hands over the capture, since
Open3D does not expose the device timestamp.
"""

import time
from dataclasses import dataclass

import numpy as np

from config.schema import CameraConfig, Intrinsics
from core.errors import ConfigError, DeviceError, DeviceTimeout
from drivers.camera.k4a import K4A_FIX
from drivers.camera.usb import USB_FIX, UsbFind, azure_kinect_usb, k4a_library
from drivers.camera.process import ProcessCamera
from drivers.camera.source import SourceFrame, SourceInfo

# name -> (k4a_depth_mode_t, width, height); colour: name -> (k4a_color_resolution_t, width, height)
DEPTH_MODES = {"nfov_2x2binned": (1, 320, 288), "nfov_unbinned": (2, 640, 576),
               "wfov_2x2binned": (3, 512, 512), "wfov_unbinned": (4, 1024, 1024)}
COLOUR_RESOLUTIONS = {"720p": (1, 1280, 720), "1080p": (2, 1920, 1080), "1440p": (3, 2560, 1440),
                      "1536p": (4, 2048, 1536), "2160p": (5, 3840, 2160), "3072p": (6, 4096, 3072)}
FPS = {5: "K4A_FRAMES_PER_SECOND_5", 15: "K4A_FRAMES_PER_SECOND_15", 30: "K4A_FRAMES_PER_SECOND_30"}
MAX_15_FPS = ("wfov_unbinned", "3072p")  # modes the device cannot run at 30 Hz


@dataclass(frozen=True)
class AzureSettings:
    """The validated device modes and the frame size they give (px)."""

    depth_mode: str
    colour_resolution: str
    fps: int
    align_depth_to_colour: bool
    width: int
    height: int

    def open3d_config(self) -> dict[str, str]:
        return {"depth_mode": f"K4A_DEPTH_MODE_{self.depth_mode.upper()}",
                "color_resolution": f"K4A_COLOR_RESOLUTION_{self.colour_resolution.upper()}",
                "camera_fps": FPS[self.fps], "color_format": "K4A_IMAGE_FORMAT_COLOR_MJPG",
                "synchronized_images_only": "true"}


def azure_settings(config: CameraConfig) -> AzureSettings:
    """Check the camera section against what an Azure Kinect can do; ConfigError names the field."""
    if config.colour_resolution not in COLOUR_RESOLUTIONS:
        raise ConfigError(f"camera.colour_resolution={config.colour_resolution!r} is not an Azure Kinect mode; "
                          f"use one of {sorted(COLOUR_RESOLUTIONS)}")
    fps = int(config.fps)
    if fps != config.fps or fps not in FPS:
        raise ConfigError(f"camera.fps={config.fps} is not an Azure Kinect rate; use 5, 15 or 30")
    slow = [m for m in (config.depth_mode, config.colour_resolution) if m in MAX_15_FPS]
    if fps == 30 and slow:
        raise ConfigError(f"camera.fps=30 is too fast for {slow[0]}; the device runs it at 15 Hz at most")
    align = bool(config.align_depth_to_colour)  # None: the depth camera's geometry
    _, w, h = COLOUR_RESOLUTIONS[config.colour_resolution] if align else DEPTH_MODES[config.depth_mode]
    if (w, h) != (config.intrinsics.width, config.intrinsics.height):
        geometry = f"colour {config.colour_resolution}" if align else f"depth mode {config.depth_mode}"
        raise ConfigError(f"camera.intrinsics is {config.intrinsics.width}x{config.intrinsics.height} but the "
                          f"Azure Kinect's {geometry} frames are {w}x{h}; set camera.intrinsics to {w}x{h} "
                          "(factory values are read from the device), or change the mode")
    return AzureSettings(config.depth_mode, config.colour_resolution, fps, align, w, h)


def azure_kinect_preflight(config: CameraConfig, *, find_library=None, usb_find: UsbFind | None = None) -> None:
    """Everything checked before a camera process is started; raises with the fix."""
    azure_settings(config)
    if k4a_library(find_library) is None:
        raise DeviceError(f"the Azure Kinect needs libk4a, which is not installed; {K4A_FIX}")
    devices = azure_kinect_usb(usb_find)
    if not any(d.pid == 0x097C for d in devices):
        raise DeviceError(f"no Azure Kinect depth camera (045e:097c) on USB; {USB_FIX}")


def _factory_intrinsics(model, config: CameraConfig) -> Intrinsics:
    K = model.K
    intr = Intrinsics(width=model.width, height=model.height, fx=K[0, 0], fy=K[1, 1], cx=K[0, 2], cy=K[1, 2],
                      distortion=[float(d) for d in model.distortion])
    want = config.intrinsics
    if (intr.width, intr.height) != (want.width, want.height):
        raise ConfigError(f"the device calibration is {intr.width}x{intr.height} (fx={intr.fx:.2f} fy={intr.fy:.2f} "
                          f"cx={intr.cx:.2f} cy={intr.cy:.2f}) but camera.intrinsics is {want.width}x{want.height}; "
                          "copy the device's values into camera.intrinsics or change the mode")
    return intr


@dataclass
class AzureKinectSource:
    """The live Azure Kinect; opened only inside the camera process."""

    config: CameraConfig

    def open(self) -> SourceInfo:
        from drivers.camera.k4a import load_k4a, read_calibration

        settings = azure_settings(self.config)
        cfg = self.config
        lib = load_k4a()  # before any Open3D sensor object exists: see the module docstring
        cal = read_calibration(lib, cfg.device_index, DEPTH_MODES[settings.depth_mode][0],
                               COLOUR_RESOLUTIONS[settings.colour_resolution][0])
        geometry = cal.colour if settings.align_depth_to_colour else cal.depth
        intrinsics = _factory_intrinsics(geometry, cfg) if cfg.use_factory_intrinsics else cfg.intrinsics
        self._register = None
        if not settings.align_depth_to_colour:
            from drivers.camera.registration import ColourToDepth

            d = cal.depth
            self._register = ColourToDepth(d.K, d.distortion, (d.width, d.height), cal.colour.K,
                                           cal.colour.distortion, cal.T_colour_depth)
        import open3d as o3d

        self._sensor = o3d.io.AzureKinectSensor(o3d.io.AzureKinectSensorConfig(settings.open3d_config()))
        if not self._sensor.connect(cfg.device_index):
            raise DeviceError(f"Open3D could not start Azure Kinect {cfg.device_index} ({cal.serial}); "
                              "close other programs using it and replug it")
        self._align = settings.align_depth_to_colour
        return SourceInfo(intrinsics, cfg.depth_scale, "Azure Kinect", cal.serial, live=True, fps=settings.fps)

    def read(self, timeout_s: float) -> SourceFrame:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            rgbd = self._sensor.capture_frame(self._align)  # None while no synchronised capture is ready
            if rgbd is None:
                continue
            t_ns = time.monotonic_ns()
            colour = np.ascontiguousarray(np.asarray(rgbd.color)[..., :3], np.uint8)
            depth = np.ascontiguousarray(np.asarray(rgbd.depth), np.uint16)
            if self._register is not None:
                colour = self._register(colour, depth, self.config.depth_scale)
            return SourceFrame(t_ns, colour, depth)
        raise DeviceTimeout(f"no capture from the Azure Kinect within {timeout_s} s")

    def close(self) -> None:
        sensor = getattr(self, "_sensor", None)
        if sensor is not None:
            sensor.disconnect()
            self._sensor = None


def azure_kinect_camera(config: CameraConfig, *, name: str = "azure_kinect", find_library=None,
                        usb_find: UsbFind | None = None) -> ProcessCamera:
    """The Azure Kinect as an RGBDCamera running in its own process (nothing is opened yet)."""
    return ProcessCamera(AzureKinectSource(config), name=name, startup_timeout_s=config.startup_timeout_s,
                         max_restarts=config.max_restarts,
                         preflight=lambda: azure_kinect_preflight(config, find_library=find_library, usb_find=usb_find))
