"""The device side of ``bench.tactile``: the protocol fakes, run in their own process.

Keeping the fakes out of the measured process means their CPU and GIL time do
not count against the drivers. The child reports each press onset as the fake
saw it (the first frame carrying the press, and when its bytes were written),
injects ``corrupt_per_s`` corrupt frames per second per sensor while no press is on,
and answers the Robotiq latency probes.
"""

import os
import time
from dataclasses import dataclass, field

import numpy as np

from config.hand_geometry import taxel_layout


@dataclass
class PeerPlan:
    """What the child runs; all picklable."""

    config: object  # CellConfig
    xela_transport: str  # slcan | websocket
    press_period_s: float
    press_duty_s: float
    press_force_n: float
    corrupt_per_s: float  # injected corrupt frames per second and sensor
    seed: int
    rt_priority: int = 0  # SCHED_FIFO for the whole child: emulated devices are not slowed by host load


@dataclass
class PeerLog:
    """What the child reports back per sensor: onset (seq, t_write_ns) and counts."""

    onsets: dict = field(default_factory=dict)
    writes: dict = field(default_factory=dict)  # name -> (seq, t_write_ns) of every frame sent in the window
    injected: dict = field(default_factory=dict)
    frames: dict = field(default_factory=dict)
    overflow_bytes: dict = field(default_factory=dict)
    cpu_s: float = 0.0
    scheduling: str = "default"


def set_process_priority(priority: int) -> str:
    """SCHED_FIFO for the calling thread and every thread it starts later; says what it got."""
    if priority <= 0:
        return "default"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, AttributeError) as exc:
        return f"default (SCHED_FIFO refused: {exc})"
    return f"SCHED_FIFO {priority}"


class GatedPress:
    """PeriodicPress whose start time arrives later through a shared value (0 = not yet)."""

    def __init__(self, layout, taxels, t0, plan: PeerPlan):
        self.t0, self.plan = t0, plan
        self.pressed = np.zeros((layout.count, 3))
        self.pressed[taxels] = -layout.normals[taxels] * plan.press_force_n
        self.rest = np.zeros_like(self.pressed)

    def phase_s(self) -> float | None:
        t0 = self.t0.value
        if not t0 or time.monotonic_ns() < t0:
            return None
        return ((time.monotonic_ns() - t0) / 1e9) % self.plan.press_period_s

    def __call__(self) -> np.ndarray:
        phase = self.phase_s()
        return self.pressed if phase is not None and phase < self.plan.press_duty_s else self.rest


def pressed_taxels(config, name: str):
    sensor = next(s for s in config.tactile if s.name == name)
    layout = taxel_layout(sensor, config.gripper.finger)
    pad = "outer" if "outer" in layout.pad_names else layout.pad_names[0]
    return sensor, layout, layout.pad_taxels(pad)[:4]


class _OnsetRecorder:
    """on_emit hook: logs onset frames; arms a fault every 1/corrupt_per_s s, fires it in a quiet phase."""

    def __init__(self, log: PeerLog, name: str, press: GatedPress, plan: PeerPlan, inject, fault: str, rate_hz: float):
        self.log, self.name, self.press, self.plan, self.inject, self.fault = log, name, press, plan, inject, fault
        self.every = max(1, int(rate_hz / plan.corrupt_per_s)) if plan.corrupt_per_s > 0 else 0
        self.was_pressed = self.armed = False
        log.onsets[name], log.injected[name], log.frames[name], log.writes[name] = [], 0, 0, []

    def __call__(self, seq: int, t_ns: int, forces) -> None:
        pressed = bool(np.any(forces))
        if pressed and not self.was_pressed:
            self.log.onsets[self.name].append((seq, t_ns))
        self.was_pressed = pressed
        if self.press.t0.value:  # the window is open: every frame's write time, for per-frame latency
            self.log.writes[self.name].append((seq, t_ns))
        self.log.frames[self.name] += 1
        if self.every and self.log.frames[self.name] % self.every == 0:
            self.armed = True
        phase = self.press.phase_s()
        quiet = phase is not None and self.plan.press_duty_s + 0.005 < phase < self.plan.press_period_s - 0.015
        if self.armed and quiet:  # the next frame is corrupted; it cannot be a press onset
            self.inject(self.fault)
            self.log.injected[self.name] += 1
            self.armed = False


def run_peers(plan: PeerPlan, conn, t0) -> None:
    """Child entry point: start the fakes, send their ports, serve until told to stop."""
    from sim_fakes.gripper import FakeRobotiq
    from sim_fakes.tactile import FakeContactile, FakeXelaServer, FakeXelaSlcan

    log = PeerLog()
    log.scheduling = set_process_priority(plan.rt_priority)
    config = plan.config
    xela, xela_layout, xela_taxels = pressed_taxels(config, "xela")
    contactile, ct_layout, ct_taxels = pressed_taxels(config, "contactile")
    xela_press = GatedPress(xela_layout, xela_taxels, t0, plan)
    ct_press = GatedPress(ct_layout, ct_taxels, t0, plan)
    fake_ct = FakeContactile(contactile, ct_press, rate_hz=int(contactile.rate_hz), seed=plan.seed)
    fake_ct.on_emit = _OnsetRecorder(log, "contactile", ct_press, plan, fake_ct.inject, "bad_checksum",
                                    contactile.rate_hz)
    if plan.xela_transport == "websocket":
        fake_xela = FakeXelaServer(xela, xela_press, seed=plan.seed)
        xela_address = fake_xela.url
        recorder = _OnsetRecorder(log, "xela", xela_press, plan, fake_xela.inject, "bad_hex", xela.rate_hz)
        message = fake_xela.message

        def recorded_message():
            text = message()
            recorder(fake_xela.seq, time.monotonic_ns(), fake_xela.signal.last_forces)
            return text

        fake_xela.message = recorded_message
    else:
        fake_xela = FakeXelaSlcan(xela, xela_press, seed=plan.seed)
        fake_xela.on_emit = _OnsetRecorder(log, "xela", xela_press, plan, fake_xela.inject, "bad_line", xela.rate_hz)
        xela_address = fake_xela.port
    robotiq = FakeRobotiq(config.gripper, time_scale=50.0, tick_hz=100.0)
    with fake_ct, fake_xela, robotiq:
        conn.send({"contactile": fake_ct.port, "xela": xela_address, "robotiq": robotiq.port})
        overflow = lambda: {"contactile": fake_ct.peer.overflow_bytes,  # noqa: E731
                            "xela": getattr(getattr(fake_xela, "peer", None), "overflow_bytes", 0)}
        conn.recv()  # "mark": the measurement starts; bytes lost before the driver opened the port do not count
        start = overflow()
        conn.recv()  # "end": the window is over; bytes lost while the drivers close do not count either
        log.overflow_bytes = {k: v - start[k] for k, v in overflow().items()}
        conn.recv()  # "stop"
        log.cpu_s = time.process_time()
    conn.send(log)
    conn.close()


def robotiq_latency(config, port: str, polls: int = 200) -> dict:
    """Status-poll round trip (ms) through pymodbus and through raw pyserial, same fake slave."""
    import serial

    from drivers.gripper import RobotiqGripper, parse_read_response, read_request, read_response_length
    from drivers.gripper import tables as R

    def stats(samples):
        samples = np.sort(np.asarray(samples) * 1e3)
        return {"p50_ms": round(float(np.percentile(samples, 50)), 3), "p99_ms": round(float(np.percentile(samples, 99)), 3)}

    gripper = RobotiqGripper(config.gripper.model_copy(update={"port": port}))
    with gripper:
        gripper.activate(timeout_s=2.0)
        lib = []
        for _ in range(polls):
            t = time.perf_counter()
            gripper.status()
            lib.append(time.perf_counter() - t)
    request = read_request(config.gripper.slave_id, R.FC_READ_HOLDING, R.STATUS_REGISTER, R.STATUS_REGISTERS)
    length = read_response_length(R.STATUS_REGISTERS)
    raw = []
    with serial.serial_for_url(port, baudrate=config.gripper.baudrate, timeout=0.1) as link:
        for _ in range(polls):
            t = time.perf_counter()
            link.write(request)
            reply = link.read(length)
            raw.append(time.perf_counter() - t)
            if parse_read_response(reply, config.gripper.slave_id, R.FC_READ_HOLDING, R.STATUS_REGISTERS) is None:
                raise RuntimeError(f"raw status poll got {reply.hex()}")
    return {"pymodbus_status_poll": stats(lib), "raw_pyserial_status_poll": stats(raw), "polls": polls}
