"""Contactile PTSCOM 2.0 frames: the public source's bytes, the documented layout, resync, fuzzing.

Frames here are built from the documented layout by this file's own builder (not by the
fake's encoder, not by the parser's tables), plus one frame kept byte for byte as the
public PTSCOM 2.0 parser's test builder (papillarray-pts tests/test_protocol.py,
``_build_packet_data(42, 987654321, ...)``) writes it.
"""

import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.tactile import FrameParser, payload_checksum

# papillarray-pts tests/test_protocol.py: one sensor, pillars (1,2,3,.1,.2,.3) and (4,5,6,.4,.5,.6),
# global (7,8,9,.7,.8,.9), packet counter 42, timestamp 987654321 us, index size 2; 127 bytes.
PUBLIC_FRAME = bytes.fromhex(
    "556677880201000d0003001900040057002a000000b168de3a00000000010004"
    "0002000600200002000000803f0000004000004040cdcccc3dcdcc4c3e9a9999"
    "3e0200000080400000a0400000c040cdcccc3e0000003f9a99193f0100040002"
    "000000e04000000041000010413333333fcdcc4c3f6666663f9418aabbccdd")

FUZZ = settings(derandomize=True, max_examples=150, deadline=None)


# --- an independent builder of the documented layout --------------------------------------

def _off(value: int, size: int) -> bytes:
    return value.to_bytes(size, "little")


def _listed(entries: list[bytes], isz: int) -> bytes:
    """uint16 count + offset table (from the list's start) + entries."""
    offsets, at = b"", 2 + len(entries) * isz
    for e in entries:
        offsets, at = offsets + _off(at, isz), at + len(e)
    return struct.pack("<H", len(entries)) + offsets + b"".join(entries)


def build(counter, t_us, sensors, *, isz=2, slip=None, extra=(), entry_type=2, order=(1, 3, 4), omit=()):
    """A whole frame. ``sensors``: per sensor (pillars (n,6), global (6,)); ``slip``: per sensor
    (pillar states, pillar friction, sensor state, friction, target grip); ``extra``: (type, bytes)."""
    blocks = {1: struct.pack("<IQ", counter, t_us),
              3: _listed([_listed([struct.pack("<H6f", entry_type, *p) for p in pillars], isz)
                          for pillars, _ in sensors], isz),
              4: _listed([struct.pack("<H6f", 2, *g) for _, g in sensors], isz)}
    if slip is not None:
        blocks[5] = _listed([_listed([struct.pack("<Hbf", 1, s, f) for s, f in zip(states, fr)], isz)
                             for states, fr, *_ in slip], isz)
        blocks[6] = _listed([struct.pack("<HBff", 1, state, f, g) for *_, state, f, g in slip], isz)
    blocks.update(dict(extra))
    blocks = {t: b for t, b in blocks.items() if t not in omit}
    types = [t for t in order if t in blocks] + [t for t in blocks if t not in order]
    at = 1 + len(types) * (2 + isz)
    table = bytes([isz])
    for t in types:
        table, at = table + struct.pack("<H", t) + _off(at, isz), at + len(blocks[t])
    packet = table + b"".join(blocks[t] for t in types)
    return b"\x55\x66\x77\x88" + packet + struct.pack("<H", sum(packet) & 0xFFFF) + b"\xaa\xbb\xcc\xdd"


def _pads(seed=0, counts=(9, 9)):
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-2, 2, (n, 6)).astype(np.float32), rng.uniform(-2, 2, 6).astype(np.float32))
            for n in counts]


def _frame(seq=1):
    return build(seq, seq * 1000, _pads(seq))


# --- the public source's frame ----------------------------------------------------------

def test_the_public_sources_frame_decodes():
    assert payload_checksum(PUBLIC_FRAME[4:-6]) == 0x1894
    parser = FrameParser()
    (frame,) = parser.feed(PUBLIC_FRAME)
    assert (frame.seq, frame.t_us, len(frame.sensors)) == (42, 987654321, 1)
    assert np.allclose(frame.sensors[0].pillars, [[1, 2, 3, .1, .2, .3], [4, 5, 6, .4, .5, .6]])
    assert np.allclose(frame.sensors[0].global_ft, [7, 8, 9, .7, .8, .9])
    assert frame.sensors[0].slip is None and parser.counters.corrupt == 0
    assert build(42, 987654321, [([[1, 2, 3, .1, .2, .3], [4, 5, 6, .4, .5, .6]], [7, 8, 9, .7, .8, .9])]) \
        == PUBLIC_FRAME  # this file's builder writes the public layout byte for byte


@pytest.mark.parametrize("isz", [2, 4])
def test_two_sensors_with_slip_blocks_and_any_index_size(isz):
    pads = _pads(3)
    slip = [(np.array([3] + [1] * 8), np.full(9, 0.72), 2, 0.68, 12.5),
            (np.zeros(9, int), np.full(9, -1.0), 0, -1.0, -1.0)]
    (frame,) = FrameParser().feed(build(7, 2**40, pads, isz=isz, slip=slip, extra=[(7, b"\xde\xad\xbe\xef")]))
    assert (frame.seq, frame.t_us, frame.other_blocks) == (7, 2**40, (7,))
    for block, (pillars, ft) in zip(frame.sensors, pads):
        assert np.array_equal(block.pillars, pillars) and np.array_equal(block.global_ft, ft)
    a, b = frame.sensors
    assert a.slip_states.tolist() == [3] + [1] * 8 and np.allclose(a.friction, 0.72)
    assert a.slip.active and a.slip.reference_loaded and a.slip.target_grip_force_n == pytest.approx(12.5)
    assert not b.slip.active and b.slip.friction_estimate == -1.0


def test_one_byte_offsets_address_a_small_packet():
    pads = _pads(6, counts=(3,))
    (frame,) = FrameParser().feed(build(5, 6, pads, isz=1))
    assert frame.seq == 5 and np.array_equal(frame.sensors[0].pillars, pads[0][0])


def test_block_order_follows_the_index_table():
    pads = _pads(4)
    (frame,) = FrameParser().feed(build(9, 5, pads, order=(4, 3, 1)))
    assert frame.seq == 9 and np.array_equal(frame.sensors[1].pillars, pads[1][0])


def test_the_fake_controller_writes_the_documented_layout():
    from sim_fakes.tactile import encode_packet
    pads = _pads(5)
    slip = [(np.array([3, 1, 1, 1, 1, 1, 1, 1, 3]), np.full(9, 0.5), 2, 0.5, 3.0)] * 2
    ours = build(11, 22, pads, slip=slip)
    assert encode_packet(11, 22, [p for p, _ in pads], [g for _, g in pads], slip) == ours
    assert encode_packet(11, 22, [p for p, _ in pads], [g for _, g in pads]) == build(11, 22, pads)


# --- what is not a frame --------------------------------------------------------------

def test_checksum_valid_frames_with_a_broken_structure_are_corrupt():
    bad = [build(1, 0, _pads(), entry_type=5),  # pillar entries must be type 2
           build(1, 0, _pads(), omit=(3,)),  # no pillar block
           build(1, 0, []),  # no sensors
           build(1, 0, _pads(counts=(9, 40)))]  # more pillars than a sensor has
    parser = FrameParser()
    assert parser.feed(b"".join(bad) + _frame(8))[0].seq == 8
    assert parser.counters.corrupt == len(bad)


def test_frames_survive_any_chunking_and_garbage_between_them():
    stream = b"\x01\x02junk" + _frame(1) + b"\x55\x66" + _frame(2) + bytes(range(40)) + _frame(3)
    parser = FrameParser()
    frames = [f for i in range(0, len(stream), 7) for f in parser.feed(stream[i:i + 7])]
    assert [f.seq for f in frames] == [1, 2, 3]
    assert parser.counters.corrupt == 0 and parser.counters.garbage_bytes == 6 + 2 + 40


def test_bad_checksum_and_truncation_cost_only_their_own_frame():
    bad_sum = bytearray(_frame(1))
    bad_sum[-6] ^= 0x01
    parser = FrameParser()
    frames = parser.feed(bytes(bad_sum) + _frame(2) + _frame(3)[:100] + _frame(4) + _frame(5))
    assert [f.seq for f in frames] == [2, 4, 5]
    assert parser.counters.corrupt >= 2


def test_an_end_marker_inside_the_data_does_not_cut_the_frame():
    pillars = np.zeros((9, 6), np.float32)
    pillars[0, :1] = np.frombuffer(b"\xaa\xbb\xcc\xdd", "<f4")  # a float whose bytes are the end marker
    (frame,) = FrameParser().feed(build(3, 0, [(pillars, np.zeros(6))]))
    assert frame.seq == 3 and frame.sensors[0].pillars[0, 0] == pillars[0, 0]


@FUZZ
@given(st.binary(max_size=3000))
def test_arbitrary_bytes_never_raise(data):
    parser = FrameParser()
    for frame in parser.feed(data):
        assert 1 <= len(frame.sensors) <= 4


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
    stream = b"".join(garbage + build(seq, 0, _pads()) for seq, garbage in items)
    assert [f.seq for f in FrameParser().feed(stream)] == [seq for seq, _ in items]


# --- the layout cache: the same frames as the full decoder --------------------------------

def _same_frame(a, b):
    assert (a.seq, a.t_us, a.other_blocks) == (b.seq, b.t_us, b.other_blocks) and len(a.sensors) == len(b.sensors)
    for x, y in zip(a.sensors, b.sensors):
        assert np.array_equal(x.pillars, y.pillars) and x.slip == y.slip
        for f in ("global_ft", "slip_states", "friction"):
            u, v = getattr(x, f), getattr(y, f)
            assert (u is None) == (v is None) and (u is None or np.array_equal(u, v))


@FUZZ
@given(st.lists(st.tuples(st.integers(0, 2**32 - 1), st.booleans(), st.integers(0, 3), st.sampled_from([(9, 9), (9, 4)])),
                min_size=2, max_size=8))
def test_frames_read_through_the_cached_layout_equal_the_full_decoders(specs):
    """Values, counters and slip states change from frame to frame; slip blocks and pillar counts come
    and go (a new structure must fall back to the full decoder, never be read at the old places)."""
    from drivers.tactile.contactile.framing import decode_packet

    stream = []
    for i, (counter, slip_on, state, counts) in enumerate(specs):
        pads = _pads(i, counts)
        slip = [(np.full(len(p), state % 4 - 1, np.int8), np.full(len(p), 0.5), state % 3, 0.4, 1.5) for p, _ in pads] \
            if slip_on else None
        stream.append(build(counter, counter * 7, pads, slip=slip))
    parser = FrameParser()
    frames = [f for raw in stream for f in parser.feed(raw)]
    assert len(frames) == len(stream)
    for raw, frame in zip(stream, frames):
        _same_frame(frame, decode_packet(raw[4:-6]))
    # every frame after a structurally identical one took the fast path
    structures = [(slip_on, counts) for _, slip_on, _, counts in specs]
    repeats = sum(a == b for a, b in zip(structures, structures[1:]))
    assert parser.fast_decodes == repeats


def test_a_frame_whose_structure_bytes_differ_falls_back_to_the_full_decoder():
    """Same length, checksum valid, but the pillar entries' type is not 2: the full decoder refuses it."""
    parser = FrameParser()
    assert len(parser.feed(_frame(1))) == 1
    wrong_type = build(2, 2000, _pads(2), entry_type=3)
    assert len(wrong_type) == len(_frame(2))
    frames = parser.feed(wrong_type + _frame(3))
    assert [f.seq for f in frames] == [3] and parser.counters.corrupt == 1
    assert parser.fast_decodes == 1  # frame 3 only: the refused one was not read at the cached places
