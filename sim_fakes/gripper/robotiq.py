"""A fake Robotiq 2F-140 answering Modbus RTU on a pty, with jaws that travel in time.

Plays the gripper's firmware, independent of the driver: its own CRC-16/MODBUS
and request framing (FC03/FC04 read from 0x07D0, FC16 write at 0x03E8; a
frame with a bad CRC is ignored, as a real slave does, and counted).
Physics run every tick (``time_scale`` > 1 runs them faster than real time):

- rACT 0 -> 1 starts activation (gSTA 1) for the sweep time 2 * stroke / max
  speed, then gSTA 3 and the jaws fully open; ``never_activates`` keeps gSTA 1;
- with rGTO set the jaws move towards rPR at the rSP speed; closing, they stop
  with gOBJ 2 where ``touching(width_m)`` first says both fingers touch an
  object (``world_touch_probe`` asks the simulated world); gOBJ 3 on arrival;
- or, with ``jaws`` (the simulated cell's ``SimGripper``), the world's own jaw physics
  decide: each new goal is handed to ``jaws.move`` (squeeze, hold, carry, release, in
  simulated time), and the reported opening travels to where those jaws stopped, with
  gOBJ 2 when they stopped on an object; so a grasp through the real driver carries the
  object in the world exactly as in the in-process cell;
- ``set_fault(code)`` latches a fault until rACT goes to 0; ``corrupt_replies``
  spoils the next replies (one byte flipped, CRC left as it was).
"""

import struct
import threading
from typing import Callable

import numpy as np

from config.hand_geometry import T_gripper_finger, finger_box
from config.schema import GripperConfig
from core.errors import CellError
from core.transforms import apply
from drivers.interfaces import ObjectDetection
from sim_fakes.pty_peer import PtyDevice

COMMAND_ADDR, STATUS_ADDR = 0x03E8, 0x07D0
MIN_SPEED_M_S = 0.030
MIN_FORCE_N = 10.0
JAW_REFUSED_FAULT = 0x05  # "action delayed": the jaws' physics refused the goal (see ``jaw_error``)
MAX_TICK_S = 0.01


def crc16(data: bytes) -> int:
    crc = 0xFFFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ 0xA001 if crc & 1 else crc >> 1
    return crc


def _framed(body: bytes) -> bytes:
    return body + struct.pack("<H", crc16(body))


def world_touch_probe(world, T_world_gripper: Callable[[], np.ndarray], config: GripperConfig,
                      samples: int = 5) -> Callable[[float], bool]:
    """touching(width_m): do both inner faces reach into an object of ``world`` at that opening?"""
    half, _ = finger_box(config)
    g = np.linspace(-0.9, 0.9, samples)
    xx, zz = np.meshgrid(g * half[0], g * half[2])
    face = np.column_stack([xx.ravel(), np.zeros(xx.size), zz.ravel()])

    def touching(width_m: float) -> bool:
        for finger in ("left", "right"):
            T = T_world_gripper() @ T_gripper_finger(config, finger, min(max(width_m, 0.0), config.stroke_m))
            if world.signed_distance(apply(T, face))[0].min() > 0.0:
                return False
        return True

    return touching


class FakeRobotiq(PtyDevice):
    """``port`` is the tty the driver opens; ``requests`` logs every well-formed request."""

    catch_up = False  # physics integrate real elapsed time; owed ticks are skipped, not replayed

    def __init__(self, config: GripperConfig, *, touching: Callable[[float], bool] | None = None,
                 time_scale: float = 1.0, never_activates: bool = False, tick_hz: float = 500.0,
                 link_path: str | None = None, jaws=None, world_lock=None):
        """``jaws``/``world_lock``: the simulated gripper that does the physics, and the lock the
        world's other writers (the arm mirror) hold while they change it."""
        super().__init__(tick_hz, name="robotiq", link_path=link_path)
        self.config, self.touching, self.time_scale = config, touching, time_scale
        self.jaws, self.world_lock = jaws, world_lock
        # Called before the jaws settle a goal: the simulated cell brings the world's arm to where the
        # driven arm stands (its mirror copies every 10-15 ms; the goal follows the arm's arrival).
        self.before_jaws: Callable[[], None] | None = None
        self._jaw_stop: tuple[float, bool] | None = None  # (width_m, on an object) of the jaws' last goal
        self.jaw_error = ""
        self._goal_id = 0  # a settling worker's result counts only for the goal it was started for
        self.never_activates = never_activates
        self.command = bytearray(6)
        self.width_m = config.stroke_m
        self.gsta, self.gobj, self.fault = 0, 0, 0
        self._activation_left_s = 0.0
        self._last_ns: int | None = None
        self._rx = bytearray()
        self.requests: list[bytes] = []
        self.crc_errors = 0
        self.corrupt_replies = 0  # > 0: flip a byte in that many of the next replies

    def set_fault(self, code: int) -> None:
        self.fault = code

    # --- Modbus ---------------------------------------------------------------------

    def on_bytes(self, data: bytes) -> None:
        self._rx += data
        while len(self._rx) >= 8:
            fc = self._rx[1]
            length = 9 + self._rx[6] if fc == 0x10 and len(self._rx) >= 7 else 8
            if len(self._rx) < length:
                return
            frame = bytes(self._rx[:length])
            if struct.unpack("<H", frame[-2:])[0] != crc16(frame[:-2]):
                self.crc_errors += 1
                del self._rx[:1]  # a real slave waits for silence; here: slide to the next byte
                continue
            del self._rx[:length]
            self.requests.append(frame)
            if frame[0] == self.config.slave_id:
                reply = self._answer(frame)
                if self.corrupt_replies > 0:
                    self.corrupt_replies -= 1
                    reply = reply[:3] + bytes([reply[3] ^ 0x5A]) + reply[4:]
                self.peer.write(reply)

    def _answer(self, frame: bytes) -> bytes:
        slave, fc = frame[0], frame[1]
        if fc in (0x03, 0x04):
            address, count = struct.unpack(">HH", frame[2:6])
            data = self.status_bytes()
            offset = 2 * (address - STATUS_ADDR)
            if offset < 0 or count == 0 or offset + 2 * count > len(data):
                return _framed(bytes([slave, fc | 0x80, 0x02]))  # illegal data address
            return _framed(bytes([slave, fc, 2 * count]) + data[offset:offset + 2 * count])
        if fc == 0x10:
            address, count = struct.unpack(">HH", frame[2:6])
            offset = 2 * (address - COMMAND_ADDR)
            if offset < 0 or offset + 2 * count > 6 or frame[6] != 2 * count:
                return _framed(bytes([slave, 0x90, 0x02]))
            self._write(offset, frame[7:7 + 2 * count])
            return _framed(frame[:6])
        return _framed(bytes([slave, fc | 0x80, 0x01]))

    def _write(self, offset: int, data: bytes) -> None:
        was_active = self.command[0] & 0x01
        self.command[offset:offset + len(data)] = data
        active = self.command[0] & 0x01
        if active and not was_active:
            self.gsta, self._activation_left_s = 1, 2 * self.config.stroke_m / self.config.max_speed_m_s
        elif not active:
            self.gsta, self.gobj, self.fault = 0, 0, 0
        elif self.command[0] & 0x08:
            self.gobj = 0  # a new goal: moving until it is reached or blocked
            self._jaw_stop, self._goal_id = None, self._goal_id + 1

    def status_bytes(self) -> bytes:
        action = self.command[0]
        go = bool(action & 0x08) and self.gsta == 3
        status = (action & 0x01) | (0x08 if go else 0) | (self.gsta << 4) | ((self.gobj if go else 0) << 6)
        position = int(round(255 * (1 - self.width_m / self.config.stroke_m)))
        moving = go and self.gobj == 0
        current = 30 if moving else (self.command[5] // 4 if go and self.gobj in (1, 2) else 0)
        return bytes([status, 0, self.fault, self.command[3] if go else 0, position, current])

    # --- physics --------------------------------------------------------------------

    def on_tick(self, now_ns: int) -> bytes:
        # at most MAX_TICK_S of physics per tick: when world queries are slow the fake runs slower than
        # real time instead of blocking its Modbus replies behind one long catch-up step
        dt = 0.0 if self._last_ns is None else min((now_ns - self._last_ns) / 1e9 * self.time_scale, MAX_TICK_S)
        self._last_ns = now_ns
        if self.gsta == 1 and not self.never_activates and not self.fault:
            self._activation_left_s -= dt
            if self._activation_left_s <= 0:
                self.gsta, self.width_m = 3, self.config.stroke_m
                if self.jaws is not None:
                    with self.world_lock:
                        self.jaws.activate()
        if self.gsta == 3 and self.command[0] & 0x08 and self.gobj == 0 and not self.fault:
            self._travel(dt)
        return b""

    def _goal(self) -> tuple[float, float]:
        """The commanded opening (m) and speed (m/s)."""
        c = self.config
        return (c.stroke_m * (1 - self.command[3] / 255),
                MIN_SPEED_M_S + self.command[4] / 255 * (c.max_speed_m_s - MIN_SPEED_M_S))

    def _travel(self, dt: float) -> None:
        if self.jaws is not None:
            return self._travel_with_jaws(dt)
        target, speed = self._goal()
        left = min(abs(target - self.width_m), speed * dt)
        closing = target < self.width_m
        while left > 1e-12:  # contact checks every 0.5 mm: finer than a taxel pitch
            d = min(0.0005, left)
            self.width_m += -d if closing else d
            left -= d
            if closing and self.touching is not None and self.touching(self.width_m):
                self.gobj = 2
                return
        if abs(target - self.width_m) < 1e-9:
            self.width_m, self.gobj = target, 3

    def _travel_with_jaws(self, dt: float) -> None:
        """The jaws' physics settle each goal in a worker (simulated time; seconds of world
        queries in clutter, which must not delay the Modbus replies); the reported opening
        then travels to where they stopped at the commanded speed."""
        target, speed = self._goal()
        if self._jaw_stop is None:
            self._jaw_stop = "settling"
            force = MIN_FORCE_N + self.command[5] / 255 * (self.config.max_force_n - MIN_FORCE_N)
            threading.Thread(target=self._settle,
                             args=(self._goal_id, target, speed, min(force, self.config.max_force_n)),
                             name="fake-robotiq-jaws", daemon=True).start()
        if self._jaw_stop == "settling":
            return
        stop, on_object = self._jaw_stop
        step = speed * dt
        self.width_m = stop if abs(stop - self.width_m) <= step else self.width_m + np.sign(stop - self.width_m) * step
        if self.width_m == stop:
            self.gobj = 2 if on_object else 3

    def _settle(self, goal_id: int, width_m: float, speed_m_s: float, force_n: float) -> None:
        if self.before_jaws is not None:
            try:
                self.before_jaws()
            except Exception:  # noqa: BLE001 - a dead arm link: the world keeps its last copy; health holds the cell
                pass
        try:
            with self.world_lock:
                status = self.jaws.move(width_m, speed_m_s, force_n)
        except CellError as exc:  # the jaws refused (not activated, outside limits): a latched fault
            self.jaw_error, self.fault = str(exc), JAW_REFUSED_FAULT
            return
        if goal_id == self._goal_id:
            self._jaw_stop = (status.width_m, status.object_detection == ObjectDetection.CONTACT_CLOSING)
