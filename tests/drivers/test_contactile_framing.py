"""Contactile frames: byte-exact layout, resynchronisation, and fuzzing of the parser."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.tactile import FrameParser, payload_checksum
from drivers.tactile.contactile import tables as T
from sim_fakes.tactile import encode_frame

# seq 1, t 1000 us, 1000 Hz, one sensor (id 0, one pillar: Fx = 1.0 N), status 0, bias count 0.
# Checksum = sum of the 31 payload bytes = 0x0298, little-endian.
KNOWN = bytes.fromhex(
    "55667788" "01000000" "e8030000" "e803" "01" "00" "00" "00" "01" "0000"
    "0000803f" + "00000000" * 5 + "9802" "aabbccdd")

FUZZ = settings(derandomize=True, max_examples=150, deadline=None)


def _frame(seq=1, pillars=None, status=0):
    pillars = np.arange(54, dtype=float).reshape(9, 6) / 10 if pillars is None else pillars
    return encode_frame(seq, seq * 1000, 1000, status, 3, [(0, 0, pillars), (1, 0b101, pillars[::-1])])


def test_known_frame_decodes_and_the_fake_encodes_the_same_bytes():
    assert payload_checksum(KNOWN[4:-6]) == 0x0298
    (frame,) = FrameParser().feed(KNOWN)
    assert (frame.seq, frame.t_us, frame.rate_hz, frame.status, frame.bias_count) == (1, 1000, 1000, 0, 0)
    assert frame.sensors[0].pillars.tolist() == [[1.0, 0, 0, 0, 0, 0]]
    assert encode_frame(1, 1000, 1000, 0, 0, [(0, 0, np.array([[1.0, 0, 0, 0, 0, 0]]))]) == KNOWN
    assert len(KNOWN) == T.frame_length([1])


def test_frames_survive_any_chunking_and_garbage_between_them():
    stream = b"\x01\x02junk" + _frame(1) + b"\x55\x66" + _frame(2) + bytes(range(40)) + _frame(3)
    parser = FrameParser()
    frames = [f for i in range(0, len(stream), 7) for f in parser.feed(stream[i:i + 7])]
    assert [f.seq for f in frames] == [1, 2, 3]
    assert frames[1].sensors[1].slip_mask == 0b101
    assert parser.counters.corrupt == 0 and parser.counters.garbage_bytes == 6 + 2 + 40


def test_bad_checksum_and_truncation_cost_only_their_own_frame():
    good = _frame(2)
    bad_sum = bytearray(_frame(1))
    bad_sum[-6] ^= 0x01
    truncated = _frame(3)[:100]
    parser = FrameParser()
    frames = parser.feed(bytes(bad_sum) + good + truncated + _frame(4) + _frame(5))
    assert [f.seq for f in frames] == [2, 4, 5]
    assert parser.counters.corrupt >= 2


def test_implausible_structure_is_rejected_without_waiting():
    header = T.START + T.HEADER.pack(1, 0, 1000, 200, 0, 0)  # 200 sensors: not a frame
    parser = FrameParser()
    assert parser.feed(header + _frame(7))[0].seq == 7
    assert parser.counters.corrupt == 1


@FUZZ
@given(st.binary(max_size=3000))
def test_arbitrary_bytes_never_raise(data):
    parser = FrameParser()
    for frame in parser.feed(data):  # anything accepted must carry a matching checksum
        assert 1 <= len(frame.sensors) <= T.MAX_SENSORS


@FUZZ
@given(st.integers(min_value=0, max_value=len(_frame()) - 1), st.integers(min_value=1, max_value=255))
def test_no_single_byte_corruption_is_ever_accepted(position, flip):
    data = bytearray(_frame(9))
    data[position] ^= flip
    assert FrameParser().feed(bytes(data)) == []


@FUZZ
@given(st.lists(st.tuples(st.integers(0, 2**32 - 1), st.binary(max_size=60).filter(lambda b: 0x55 not in b)),
                max_size=8))
def test_valid_frames_between_garbage_all_come_through(items):
    stream = b"".join(garbage + _frame(seq) for seq, garbage in items)
    assert [f.seq for f in FrameParser().feed(stream)] == [seq for seq, _ in items]
