"""A fake Contactile PapillArray controller on a pty: binary frames at the chosen rate.

It plays the controller's firmware, so it encodes frames on its own (it may not
import the driver): start 55 66 77 88, header, one block per pad (9 pillars of
Fx, Fy, Fz, Dx, Dy, Dz float32), uint16 payload sum, end AA BB CC DD, all
little-endian. Forces come from a force source (finger frame) turned into
pillar axes; a slow warm-up offset (temperature drift) builds up until a bias
command zeroes it. Commands: ``z`` bias (status bit 1 for ``bias_duration_s``, then the
bias counter increments), ``S``/``s`` slip detection on/off, ``f<rate>``.

``inject(kind)`` corrupts the next frame: bad_checksum, truncated, garbage
(bytes before it), nan, out_of_range, bad_end.
"""

import struct
import time
from collections import deque
from typing import Callable

import numpy as np

from config.schema import TactileSensorConfig
from perception.tactile.normalise import finger_to_sensor, taxel_rotations
from sim_fakes.tactile.force_sources import ForceSource
from sim_fakes.pty_peer import PtyDevice

START, END = bytes.fromhex("55667788"), bytes.fromhex("AABBCCDD")
RATES = (100, 250, 500, 1000)
PILLAR_STIFFNESS_N_PER_MM = 2.0  # displacement = force / stiffness
SLIP_RATIO = 0.5  # a pillar slips when |shear| > ratio * normal (friction cone)
FAULTS = ("bad_checksum", "truncated", "garbage", "nan", "out_of_range", "bad_end")


def encode_frame(seq: int, t_us: int, rate_hz: int, status: int, bias_count: int,
                 blocks: list[tuple[int, int, np.ndarray]]) -> bytes:
    """One frame; ``blocks`` = (sensor_id, slip_mask, pillars (n,6) float)."""
    payload = struct.pack("<IIHBBB", seq & 0xFFFFFFFF, t_us & 0xFFFFFFFF, rate_hz, len(blocks), status,
                          bias_count & 0xFF)
    for sensor_id, slip_mask, pillars in blocks:
        payload += struct.pack("<BBH", sensor_id, len(pillars), slip_mask) + np.asarray(pillars, "<f4").tobytes()
    return START + payload + struct.pack("<H", sum(payload) & 0xFFFF) + END


class FakeContactile(PtyDevice):
    """``port`` is the path the driver opens; ``force_source`` gives (N,3) finger-frame forces."""

    def __init__(self, config: TactileSensorConfig, force_source: ForceSource, *, rate_hz: int | None = None,
                 noise_n: float = 0.003, warmup_drift_n: float = 0.05, warmup_tau_s: float = 120.0, bias_duration_s: float = 0.02, seed: int = 0,
                 on_emit: Callable[[int, int, np.ndarray], None] | None = None, link_path: str | None = None):
        super().__init__(rate_hz or int(config.rate_hz), name=f"contactile-{config.name}", link_path=link_path)
        self.config, self.source, self.on_emit = config, force_source, on_emit
        self.rotations = taxel_rotations(config)
        self.pad_sizes = [p.rows * p.cols for p in config.pads]
        self.noise_n, self.bias_duration_s = noise_n, bias_duration_s
        self.warmup_drift_n, self.warmup_tau_s = warmup_drift_n, warmup_tau_s
        self._rng = np.random.default_rng(seed)
        self._drift_dir = self._rng.normal(0, 1, (len(self.rotations), 3))
        self._bias_t = time.monotonic()
        self._biasing_until = 0.0
        self.bias_count = 0
        self.slip_detection = False
        self.seq = 0
        self.commands: list[bytes] = []
        self._line = b""
        self._faults: deque[str] = deque()
        self._last_forces = None

    def inject(self, kind: str, count: int = 1) -> None:
        if kind not in FAULTS:
            raise ValueError(f"unknown fault {kind!r}; one of {FAULTS}")
        self._faults.extend([kind] * count)

    # --- commands -------------------------------------------------------------------

    def on_bytes(self, data: bytes) -> None:
        self._line += data
        *lines, self._line = self._line.split(b"\n")
        for line in lines:
            self.commands.append(line)
            self._command(line.strip())

    def _command(self, line: bytes) -> None:
        if line == b"z":
            self._biasing_until = time.monotonic() + self.bias_duration_s
        elif line in (b"S", b"s"):
            self.slip_detection = line == b"S"
        elif line.startswith(b"f") and line[1:].isdigit() and int(line[1:]) in RATES:
            self.rate_hz = float(int(line[1:]))

    # --- frames ---------------------------------------------------------------------

    def _pillars(self, now: float) -> tuple[np.ndarray, bool]:
        forces = finger_to_sensor(self.rotations, np.asarray(self.source(), float))
        self._last_forces = forces
        biasing = now < self._biasing_until
        if not biasing and self._biasing_until:
            self._biasing_until = 0.0
            self._bias_t = now
            self.bias_count += 1
        # warm-up drift: an offset creeping towards warmup_drift_n; a bias zeroes what has built up
        drift = self._drift_dir * self.warmup_drift_n * (1.0 - np.exp(-(now - self._bias_t) / self.warmup_tau_s))
        forces = forces + drift + self._rng.normal(0, self.noise_n, forces.shape)
        return np.hstack([forces, forces / PILLAR_STIFFNESS_N_PER_MM]), biasing

    def _slip_mask(self, pillars: np.ndarray) -> int:
        if not self.slip_detection:
            return 0
        shear = np.linalg.norm(pillars[:, :2], axis=1)
        slipping = (pillars[:, 2] > 0.1) & (shear > SLIP_RATIO * pillars[:, 2])
        return int(sum(1 << j for j in np.flatnonzero(slipping)))

    def on_tick(self, now_ns: int) -> bytes:
        pillars, biasing = self._pillars(now_ns / 1e9)
        fault = self._faults.popleft() if self._faults else None
        if fault == "nan":
            pillars[0, 2] = np.nan
        elif fault == "out_of_range":
            pillars[0, 2] = 1e4
        blocks, at = [], 0
        for k, n in enumerate(self.pad_sizes):
            block = pillars[at:at + n]
            blocks.append((k, self._slip_mask(block), block))
            at += n
        status = (0x01 if self.slip_detection else 0) | (0x02 if biasing else 0)
        self.seq += 1
        frame = encode_frame(self.seq, now_ns // 1000, int(self.rate_hz), status, self.bias_count, blocks)
        if fault == "bad_checksum":
            frame = frame[:-6] + bytes([frame[-6] ^ 0xFF]) + frame[-5:]
        elif fault == "bad_end":
            frame = frame[:-1] + b"\x00"
        elif fault == "truncated":
            frame = frame[: len(frame) // 2]
        elif fault == "garbage":
            frame = bytes(self._rng.integers(0, 256, 37, dtype=np.uint8)) + frame
        return frame

    def after_write(self, t_ns: int) -> None:
        if self.on_emit is not None:
            self.on_emit(self.seq, t_ns, self._last_forces)
