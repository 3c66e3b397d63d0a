"""A simulated tactile sensor driver in its own process, for loops that must stay real-time.

Reading a simulated finger costs milliseconds (signed distances to every mesh), too
much for a 2 ms control cycle, and a real tactile driver runs beside the control loop
anyway. So this process samples one sensor of a ``SimCell`` at the sensor's own rate
(XELA: 100 Hz) and publishes the samples through shared memory; the control loop
publishes the UR5 joints it reads from the (fake) controller the same way.

    python -m sim_fakes.tactile.feed --shm NAME [--sensor xela] [--seed 0]

Shared memory: float64 slots, each block guarded by a sequence number that is odd
while its writer is writing (a seqlock: one writer per block, readers retry).
"""

import argparse
import sys
import time
from multiprocessing import resource_tracker, shared_memory

import numpy as np

# Block offsets (float64 slots): joints from the loop, samples from the feed, header.
Q_SEQ, Q_T, Q = 0, 1, slice(2, 8)
S_SEQ, S_T, S_VALUE, S_PUBLISHED, S_Q = 8, 9, 10, 11, slice(12, 18)
STOP, CLEARANCE = 18, 19
SLOTS = 20


class TactileFeedChannel:
    """Both ends of the shared memory block; ``create=True`` on the control-loop side."""

    def __init__(self, name: str | None = None, *, create: bool = False):
        self.shm = shared_memory.SharedMemory(name=name, create=create, size=SLOTS * 8)
        if not create:  # Python 3.11 tracks attached blocks too and would unlink the owner's at exit
            resource_tracker.unregister(self.shm._name, "shared_memory")
        self.buf = np.ndarray((SLOTS,), np.float64, self.shm.buf)
        if create:
            self.buf[:] = 0.0
            self.buf[CLEARANCE] = np.nan
        self.owner = create

    @property
    def name(self) -> str:
        return self.shm.name

    def _write(self, seq: int, fields: list) -> None:
        self.buf[seq] += 1  # odd: being written
        for index, value in fields:
            self.buf[index] = value
        self.buf[seq] += 1

    def _read(self, seq: int, index, tries: int | None = None):
        """(sequence, values) of a consistent read, or None after ``tries`` failed attempts.

        The control loop passes ``tries``: it must never spin on a writer of lower
        priority that was preempted mid-write (that is a priority inversion).
        """
        attempt = 0
        while tries is None or attempt < tries:
            attempt += 1
            before = self.buf[seq]
            value = np.array(self.buf[index])
            if before % 2 == 0 and self.buf[seq] == before:
                return before, value
        return None

    def write_q(self, q, t_ns: int) -> None:
        self._write(Q_SEQ, [(Q_T, float(t_ns)), (Q, q)])

    def read_q(self) -> tuple[float, np.ndarray]:
        """(sequence, [t_ns, q0..q5])."""
        return self._read(Q_SEQ, slice(Q_T, Q.stop))

    def write_sample(self, t_ns: int, value: float, q) -> None:
        self._write(S_SEQ, [(S_T, float(t_ns)), (S_VALUE, value), (S_PUBLISHED, float(time.monotonic_ns())),
                            (S_Q, q)])

    def read_sample(self, tries: int | None = None) -> tuple[float, np.ndarray] | None:
        """(sequence, [t_ns of the joints used, max normalised value, published t_ns, q0..q5]);
        None when ``tries`` attempts all met the feed mid-write."""
        return self._read(S_SEQ, slice(S_T, S_Q.stop), tries)

    def close(self) -> None:
        self.buf = None  # the array views the block: release it before closing
        self.shm.close()
        if self.owner:
            self.shm.unlink()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="simulated tactile sensor feed (see module docstring)")
    p.add_argument("--shm", required=True)
    p.add_argument("--sensor", default="xela")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--rate-hz", type=float, default=0.0, help="sample rate (default: the sensor's rate_hz)")
    p.add_argument("--lifetime-s", type=float, default=600.0)
    args = p.parse_args(argv)

    from config.loader import load_config, shipped_path
    from sim_fakes.ur5 import mirror_joints
    from sim_fakes.world import SimCell

    cell = SimCell(load_config(shipped_path("sim")), args.seed)
    for device in cell.devices:
        device.connect()
    sensor = next(s for s in cell.tactile if s.name == args.sensor)
    sensor.start()
    sensor.bias(samples=10)
    channel = TactileFeedChannel(args.shm)
    points, _ = sensor.world_taxels()
    channel.buf[CLEARANCE] = float(cell.world.signed_distance(points)[0].min())  # gap to the nearest object
    period_ns = int(1e9 / (args.rate_hz or sensor.config.rate_hz))
    print("ready", flush=True)
    end = time.monotonic() + args.lifetime_s
    release = time.monotonic_ns()
    last_seq = -1.0
    while channel.buf[STOP] == 0 and time.monotonic() < end:
        release += period_ns
        time.sleep(max(release - time.monotonic_ns(), 0) / 1e9)
        seq, tq = channel.read_q()
        if seq == last_seq or seq == 0:
            continue
        last_seq = seq
        mirror_joints(cell.ur5, tq[1:])
        frame = sensor.latest()
        channel.write_sample(int(tq[0]), float(frame.normalised.max()), tq[1:])
    channel.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
