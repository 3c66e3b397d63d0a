"""XELA uSkin over raw CAN through python-can (slcan, socketcan, PCAN, virtual).

Each taxel arrives in its own CAN frame (layout in ``drivers.tactile.xela.tables``);
``TaxelAssembler`` turns a run of taxel frames 0..N-1 into one sample and
counts a sample with a missing taxel as dropped rather than publishing it half
old. Raw values are counts along the taxel's own axes (x, y shear, z normal);
``perception.tactile.normalise`` turns them into newtons in the finger frame.

An slcan adapter is read through ``LineSlcanBus`` (``drivers.tactile.xela.slcan_lines``):
python-can's slcan bus, reading whole lines instead of one byte per call.
"""

import time

import can
import numpy as np

from config.schema import FingerGeometry, TactileSensorConfig
from core.errors import ConfigError, DeviceError
from drivers.serial_port import resolve_serial_port
from drivers.tactile.xela import tables as T
from drivers.tactile.xela.slcan_lines import LineSlcanBus
from drivers.tactile.reader import FrameCounters, Normaliser, RawSample
from drivers.tactile.stream import StreamingTactileSensor

_AXIS_SLICES = tuple(slice(first, first + size) for _, first, size in T.TAXEL_FIELDS)


def taxel_index(arbitration_id: int, n_taxels: int) -> int | None:
    """Taxel index of a CAN id, or None when the frame is not one of this array's taxels."""
    index = arbitration_id - T.TAXEL_ID_BASE
    return index if 0 <= index < min(n_taxels, T.MAX_TAXELS) else None


def decode_taxel_payload(data: bytes) -> tuple[int, int, int] | None:
    """(x, y, z) counts of one taxel frame, or None when it is short or marked invalid."""
    if len(data) < T.TAXEL_MIN_DLC or data[T.INVALID_MARKER_BYTE] >= T.INVALID_MARKER_MIN:
        return None
    x, y, z = (int.from_bytes(data[s], "big") for s in _AXIS_SLICES)
    return x, y, z


class TaxelAssembler:
    """Collects per-taxel frames (any order within a sample, ending with taxel N-1)."""

    def __init__(self, n_taxels: int, counters: FrameCounters):
        self.n, self.counters = n_taxels, counters
        self._values = np.zeros((n_taxels, 3))
        self._valid = np.ones(n_taxels, bool)
        self._seen = np.zeros(n_taxels, bool)
        self._last = -1
        self._corrupt_at_start = counters.corrupt
        self.samples = 0

    def _reset(self, abandoned: bool) -> None:
        if abandoned and self._seen.any() and self.counters.corrupt == self._corrupt_at_start:
            self.counters.dropped += 1  # a taxel frame vanished; one rejected as corrupt is counted there
        self._corrupt_at_start = self.counters.corrupt
        self._valid[:] = True
        self._seen[:] = False
        self._last = -1

    def add(self, index: int, xyz: tuple[int, int, int] | None) -> tuple[np.ndarray, np.ndarray] | None:
        """Add one taxel; returns (values, valid) when taxel N-1 completes a sample."""
        if index <= self._last or self._seen[index]:
            self._reset(abandoned=True)  # a new sample began before the old one ended
        self._seen[index] = True
        self._last = index
        if xyz is None:
            self._valid[index] = False
        else:
            self._values[index] = xyz
        if index != self.n - 1:
            return None
        if not self._seen.all():
            self._reset(abandoned=True)
            return None
        out = (self._values.copy(), self._valid.copy())
        self._reset(abandoned=False)
        self.samples += 1
        return out


def open_can_bus(config: TactileSensorConfig, *, slcan_settle_s: float = 2.0, comports=None) -> can.BusABC:
    """The python-can bus a XELA sensor's config names; DeviceError with a fix hint on failure.

    An slcan adapter is found by ``serial_number`` when one is set (``comports``: the port lister)."""
    interface = config.can_interface
    if interface == "slcan":
        channel = config.can_channel or resolve_serial_port(f"tactile {config.name}", "tactile", config.port,
                                                            config.serial_number, comports=comports)
        if not channel:
            raise ConfigError(f"tactile {config.name}: slcan needs `port` (e.g. /dev/ttyUSB1) or `can_channel`")
        kwargs = dict(tty_baudrate=config.serial_baudrate, bitrate=config.can_bitrate, sleep_after_open=slcan_settle_s)
    elif interface == "socketcan":
        channel, kwargs = config.can_channel or "can0", {}  # the bit rate is set with `ip link`
    elif interface == "pcan":
        channel, kwargs = config.can_channel or "PCAN_USBBUS1", dict(bitrate=config.can_bitrate)
    else:
        channel, kwargs = config.can_channel or config.name, {}
    try:
        if interface == "slcan":
            return LineSlcanBus(channel=channel, **kwargs)
        return can.Bus(interface=interface, channel=channel, **kwargs)
    except (can.CanError, OSError, ValueError, ImportError) as exc:
        raise DeviceError(f"tactile {config.name}: cannot open CAN {interface} channel {channel!r}: {exc}; "
                          f"check the adapter is plugged in (cell doctor) and the port is readable") from exc


class XelaCanSensor(StreamingTactileSensor):
    """A XELA array on a CAN bus; ``transport: can`` in the config."""

    units = "counts"

    def __init__(self, config: TactileSensorConfig, finger: FingerGeometry, normaliser: Normaliser, *,
                 slcan_settle_s: float = 2.0, comports=None, **kwargs):
        super().__init__(config, finger, normaliser, **kwargs)
        self.comports = comports  # the port lister for finding the slcan adapter by serial number
        if self.layout.count > T.MAX_TAXELS:
            raise ConfigError(f"tactile {config.name}: {self.layout.count} taxels exceed the CAN id range "
                              f"({T.MAX_TAXELS})")
        self.slcan_settle_s = slcan_settle_s
        self._bus: can.BusABC | None = None
        self._assembler = TaxelAssembler(self.layout.count, self.counters)
        self._seq = 0

    def _open_transport(self) -> None:
        self._bus = open_can_bus(self.config, slcan_settle_s=self.slcan_settle_s, comports=self.comports)
        self._assembler = TaxelAssembler(self.layout.count, self.counters)

    def _close_transport(self) -> None:
        bus, self._bus = self._bus, None
        if bus is not None:
            try:
                bus.shutdown()
            except (can.CanError, OSError, ValueError):
                pass  # the adapter may be gone already

    def _start_stream(self) -> None:
        start = can.Message(arbitration_id=T.START_ID_BASE | self.config.xela_board_id, data=T.START_PAYLOAD,
                            is_extended_id=False)
        try:
            self._bus.send(start, timeout=0.1)
        except (can.CanError, OSError) as exc:
            raise DeviceError(f"{self.name}: cannot send the start frame: {exc}; check the CAN link") from exc

    def _receive(self, timeout_s: float) -> can.Message | None:
        try:
            return self._bus.recv(timeout_s)
        except can.CanOperationError as exc:
            if isinstance(exc.__cause__, UnicodeDecodeError):  # non-ASCII garbage on an slcan line
                self.counters.corrupt += 1
                self._bus.flush()  # python-can keeps the bad bytes otherwise and every later line fails
                return None
            raise DeviceError(f"{self.name}: CAN link lost: {exc}") from exc
        except (ValueError, IndexError):  # an slcan line python-can could not parse
            self.counters.corrupt += 1
            return None
        except AttributeError as exc:  # the bus was shut down under us
            raise DeviceError(f"{self.name}: CAN bus closed") from exc

    def _read_sample(self, timeout_s: float) -> RawSample | None:
        deadline = time.monotonic() + timeout_s
        while True:
            msg = self._receive(max(0.0, deadline - time.monotonic()))
            if msg is not None:
                sample = self._decode(msg)
                if sample is not None:
                    return sample
            if time.monotonic() >= deadline:
                return None

    def _decode(self, msg: can.Message) -> RawSample | None:
        if msg.is_error_frame:
            self.counters.corrupt += 1
            return None
        if msg.is_remote_frame or msg.is_extended_id:
            return None
        index = taxel_index(msg.arbitration_id, self.layout.count)
        if index is None:
            return None  # other traffic on the bus
        xyz = decode_taxel_payload(bytes(msg.data))
        if xyz is None:
            self.counters.corrupt += 1
        done = self._assembler.add(index, xyz)
        if done is None:
            return None
        self._seq += 1
        return RawSample(time.monotonic_ns(), self._seq, *done)


def xela_sensor(config: TactileSensorConfig, finger: FingerGeometry, normaliser: Normaliser, **kwargs):
    """The XELA driver for the config's transport ('can' or 'websocket')."""
    if config.transport == "can":
        return XelaCanSensor(config, finger, normaliser, **kwargs)
    if config.transport == "websocket":
        from drivers.tactile.xela.server import XelaServerSensor

        return XelaServerSensor(config, finger, normaliser, **kwargs)
    raise ConfigError(f"tactile {config.name}: transport {config.transport!r} has no XELA driver; use can or websocket")
