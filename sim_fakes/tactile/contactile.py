"""A fake Contactile PapillArray controller on a pty: PTSCOM 2.0 packets at the chosen rate.

It plays the controller's firmware, so it encodes packets on its own (it may not
import the driver), in the layout of the public PTSCOM 2.0 parser (docs/tactile.md):
start 55 66 77 88 | index size (2) | index table (uint16 type, uint16 offset) | blocks |
uint16 sum of the packet bytes | end AA BB CC DD, all little-endian. Blocks: 1 hub
(uint32 counter, uint64 time us), 3 pillars (per pad: 9 x Fx, Fy, Fz N, Dx, Dy, Dz mm
float32), 4 global force/torque per pad, and, while slip detection is on, 5 pillar
slip states (3 = slipped) and 6 sensor slip state. Forces come from a force source
(finger frame) turned into pillar axes; a slow warm-up offset (temperature drift)
builds up until a bias command zeroes it. Commands: ``z`` bias (after
``bias_duration_s``), ``S``/``s`` slip detection on/off, ``f<rate>``.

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
INDEX_SIZE = 2
PILLAR_STIFFNESS_N_PER_MM = 2.0  # displacement = force / stiffness
SLIP_RATIO = 0.5  # a pillar slips when |shear| > ratio * normal (friction cone)
SLIPPED, NOT_SLIPPED = 3, 1  # pillar slip states (1: the fake's choice, see docs/tactile.md)
FAULTS = ("bad_checksum", "truncated", "garbage", "nan", "out_of_range", "bad_end")


def _u16(value: int) -> bytes:
    return struct.pack("<H", value)


def _table_block(entries: list[bytes]) -> bytes:
    """uint16 count, an offset table (from the block's start), then the entries in order."""
    at = 2 + len(entries) * INDEX_SIZE
    offsets = b""
    for entry in entries:
        offsets += _u16(at)
        at += len(entry)
    return _u16(len(entries)) + offsets + b"".join(entries)


def _pillar_block(sensors: list[list[bytes]]) -> bytes:
    return _table_block([_table_block(pillars) for pillars in sensors])


def encode_packet(counter: int, t_us: int, pads: list[np.ndarray], global_ft: list[np.ndarray],
                  slip: list[tuple[np.ndarray, np.ndarray, int, float, float]] | None = None) -> bytes:
    """One frame. ``pads``: (n,6) Fx, Fy, Fz, Dx, Dy, Dz per pad; ``global_ft``: (6,) per pad;
    ``slip``: per pad (pillar states (n,), pillar friction (n,), sensor state, friction, target grip N)."""
    blocks = [(1, struct.pack("<IQ", counter & 0xFFFFFFFF, t_us & 0xFFFFFFFFFFFFFFFF)),
              (3, _pillar_block([[_u16(2) + struct.pack("<6f", *p) for p in pad] for pad in pads])),
              (4, _table_block([_u16(2) + struct.pack("<6f", *ft) for ft in global_ft]))]
    if slip is not None:
        blocks.append((5, _pillar_block([[_u16(1) + struct.pack("<bf", int(s), f) for s, f in zip(states, fric)]
                                         for states, fric, *_ in slip])))
        blocks.append((6, _table_block([_u16(1) + struct.pack("<Bff", state, f, g) for *_, state, f, g in slip])))
    at = 1 + len(blocks) * (2 + INDEX_SIZE)
    index = bytes([INDEX_SIZE])
    for block_type, block in blocks:
        index += _u16(block_type) + _u16(at)
        at += len(block)
    packet = index + b"".join(block for _, block in blocks)
    return START + packet + _u16(sum(packet) & 0xFFFF) + END


def _pillar_positions_mm(pad) -> np.ndarray:
    """(n,3) pillar centres on the pad (row-major), mm, about the pad centre."""
    rows, cols = np.meshgrid(np.arange(pad.rows) - (pad.rows - 1) / 2, np.arange(pad.cols) - (pad.cols - 1) / 2,
                             indexing="ij")
    pitch_mm = pad.pitch_m * 1000.0
    return np.column_stack([cols.ravel() * pitch_mm, rows.ravel() * pitch_mm, np.zeros(rows.size)])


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
        self._positions_mm = [_pillar_positions_mm(p) for p in config.pads]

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

    def _pillars(self, now: float) -> np.ndarray:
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
        return np.hstack([forces, forces / PILLAR_STIFFNESS_N_PER_MM])

    def _slip(self, pad: np.ndarray) -> tuple[np.ndarray, np.ndarray, int, float, float]:
        """Blocks 5 and 6 for one pad: a pillar slips outside the friction cone."""
        shear = np.linalg.norm(pad[:, :2], axis=1)
        loaded = pad[:, 2] > 0.1
        states = np.where(loaded & (shear > SLIP_RATIO * pad[:, 2]), SLIPPED, NOT_SLIPPED)
        friction = np.where(loaded, SLIP_RATIO, -1.0)
        state = 2 if loaded.any() else 1  # active; 2: the reference pillar is loaded
        grip = float(pad[:, 2].sum()) if loaded.any() else -1.0
        return states, friction, state, SLIP_RATIO if loaded.any() else -1.0, grip

    def _global(self, pad: np.ndarray, positions_mm: np.ndarray) -> np.ndarray:
        """Net force (N) and torque about the pad centre (N mm) from the pillars."""
        force = pad[:, :3]
        return np.concatenate([force.sum(axis=0), np.cross(positions_mm, force).sum(axis=0)])

    def on_tick(self, now_ns: int) -> bytes:
        pillars = self._pillars(now_ns / 1e9)
        fault = self._faults.popleft() if self._faults else None
        if fault == "nan":
            pillars[0, 2] = np.nan
        elif fault == "out_of_range":
            pillars[0, 2] = 1e4
        pads = np.split(pillars, np.cumsum(self.pad_sizes)[:-1])
        global_ft = [self._global(pad, pos) for pad, pos in zip(pads, self._positions_mm)]
        slip = [self._slip(pad) for pad in pads] if self.slip_detection else None
        self.seq += 1
        frame = encode_packet(self.seq, now_ns // 1000, pads, global_ft, slip)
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
