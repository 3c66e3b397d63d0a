"""The reader thread on its own, fed from a queue: counters, staleness, disconnects."""

import queue
import time

import numpy as np
import pytest

from core.errors import DeviceError, DeviceTimeout
from drivers.tactile import FrameCounters, RawSample, TactileReader

N = 4


class Normaliser:
    """The smallest normaliser: baseline mean, normalised = 1 + |delta|."""

    def __init__(self):
        self.baseline = None

    @property
    def fitted(self):
        return self.baseline is not None

    def fit(self, samples):
        if np.isnan(samples).all():
            raise ValueError("all samples invalid")
        self.baseline = np.nanmean(samples, axis=0)

    def __call__(self, values, valid):
        delta = np.where(valid[:, None], values - self.baseline, 0.0)
        return delta, 1.0 + np.linalg.norm(delta, axis=1)


class Source:
    """read_sample(timeout) from a queue; items may be samples or exceptions to raise."""

    def __init__(self):
        self.items = queue.Queue()

    def __call__(self, timeout_s):
        try:
            item = self.items.get(timeout=timeout_s)
        except queue.Empty:
            return None
        if isinstance(item, BaseException):
            raise item
        return item

    def put(self, seq, value=0.0, t_ns=None, valid=None):
        values = np.full((N, 3), float(value))
        self.items.put(RawSample(time.monotonic_ns() if t_ns is None else t_ns, seq, values,
                                 np.ones(N, bool) if valid is None else valid))


@pytest.fixture()
def reader():
    src = Source()
    r = TactileReader("test", src, Normaliser(), FrameCounters(), rate_hz=100.0, capacity=8, poll_s=0.01)
    r.source = src
    r.start()
    yield r
    r.stop()


def _biased(reader):
    for seq in range(1, 4):
        reader.source.put(seq)
    reader.take_baseline(3, timeout_s=2.0)


def test_frames_are_published_after_the_baseline(reader):
    with pytest.raises(DeviceTimeout, match="no frame yet"):
        reader.latest(1.0)
    _biased(reader)
    q = reader.subscribe()
    reader.source.put(4, value=1.0)
    frame = reader.wait_frame(3, timeout_s=2.0)
    assert frame.seq == 4 and frame.normalised[0] == pytest.approx(1.0 + np.sqrt(3))
    assert q.get(timeout=2.0) is frame
    assert reader.latest(1.0) is frame and reader.counters.frames == 2  # the sample completing the baseline, then 4


def test_stale_frames_raise_device_timeout(reader):
    _biased(reader)
    reader.source.put(4, t_ns=time.monotonic_ns() - 500_000_000)  # decoded half a second ago
    reader.wait_frame(3, timeout_s=2.0)
    with pytest.raises(DeviceTimeout, match="ms old"):
        reader.latest(0.1)


def test_sequence_gaps_count_as_dropped_and_stalls_as_late(reader):
    _biased(reader)
    t = time.monotonic_ns()
    reader.source.put(4, t_ns=t)
    reader.source.put(9, t_ns=t + 1_000_000)  # 4 samples missing
    reader.source.put(10, t_ns=t + 100_000_000)  # 100 ms after the last at 100 Hz: late
    reader.wait_frame(9, timeout_s=2.0)
    assert reader.counters.dropped == 4 and reader.counters.late >= 1


def test_gaps_explained_by_rejected_frames_are_not_dropped(reader):
    _biased(reader)
    reader.source.put(4)
    reader.wait_frame(3, timeout_s=2.0)
    reader.counters.reject()  # the driver refused two frames (checksum) in between
    reader.counters.reject()
    reader.source.put(7)
    reader.wait_frame(6, timeout_s=2.0)
    assert reader.counters.dropped == 0 and reader.counters.corrupt == 2


def test_a_frame_refused_before_the_samples_decoded_with_it_still_explains_its_gap(reader):
    """One read decoded frames 4 (good), 5 (bad checksum) and 6 (good): the driver counted the
    refusal before handing over 4. The old rule spent that credit on 4 (no gap) and counted 5 as
    dropped at 6; the frame was corrupt, not dropped."""
    _biased(reader)
    reader.counters.reject()  # frame 5, refused while decoding the batch
    reader.source.put(4)
    reader.source.put(6)
    reader.wait_frame(5, timeout_s=2.0)
    assert reader.counters.dropped == 0 and reader.counters.corrupt == 1


def test_a_refusal_no_gap_claims_expires(reader):
    _biased(reader)
    reader.counters.reject()  # e.g. a false start marker inside a frame's floats: no frame lost
    for seq in range(4, 4 + 70):  # more than REJECT_CREDIT_SAMPLES samples without a gap
        reader.source.put(seq)
    reader.source.put(4 + 70 + 1)  # then one frame really is lost
    reader.wait_frame(4 + 70, timeout_s=2.0)
    assert reader.counters.dropped == 1


def test_a_frame_delivered_with_invalid_taxels_explains_no_gap(reader):
    """Its corrupt count is for its own taxels; it used its own sequence number (the old rule,
    "corrupt since the last sample", let it excuse a lost frame beside it)."""
    _biased(reader)
    reader.source.put(4)
    reader.wait_frame(3, timeout_s=2.0)
    reader.counters.corrupt += 1  # the driver flagged a NaN taxel in frame 7 and delivers it
    reader.source.put(7, valid=np.array([False] + [True] * (N - 1)))  # 5 and 6 never arrived
    reader.wait_frame(6, timeout_s=2.0)
    assert reader.counters.dropped == 2


def test_a_decoder_bug_is_counted_and_the_reader_lives_on(reader):
    _biased(reader)
    reader.source.items.put(ZeroDivisionError("bug"))
    reader.source.put(4)
    assert reader.wait_frame(3, timeout_s=2.0).seq == 4
    assert reader.counters.extra["decoder_errors"] == 1 and "bug" in reader.last_decoder_error


def test_a_full_subscriber_queue_counts_drops(reader):
    _biased(reader)
    reader.subscribe(maxsize=1)
    for seq in (4, 5, 6):
        reader.source.put(seq)
    reader.wait_frame(5, timeout_s=2.0)
    assert reader.counters.dropped == 2


def test_a_disconnect_surfaces_as_device_error(reader):
    _biased(reader)
    reader.source.items.put(DeviceError("test: cable pulled"))
    reader.thread.join(2.0)
    assert not reader.alive
    with pytest.raises(DeviceError, match="cable pulled.*reconnect"):
        reader.latest(1.0)


def test_baseline_timeouts_and_rejections_are_reported(reader):
    with pytest.raises(DeviceTimeout, match="0/5 samples"):
        reader.take_baseline(5, timeout_s=0.05)
    reader.source.put(1, valid=np.zeros(N, bool))
    with pytest.raises(DeviceError, match="baseline rejected"):
        reader.take_baseline(1, timeout_s=2.0)


def test_ring_buffer_keeps_the_newest_frames(reader):
    _biased(reader)
    for seq in range(4, 20):
        reader.source.put(seq)
    reader.wait_frame(18, timeout_s=2.0)
    assert [f.seq for f in reader.recent()] == list(range(12, 20))
    assert [f.seq for f in reader.recent(2)] == [18, 19]
