"""robot.motor_protocol (docs/motor-protocol.md): round trips of every message, and rejection of every
corrupted-frame class with resynchronisation on the next good frame; the simulated controller's firmware."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from robot.motor_controller_sim import MotorControllerDevice
from robot.motor_protocol import (
    ERROR_CLASSES,
    MAX_PAYLOAD,
    MESSAGES,
    START,
    EncoderReport,
    Flags,
    FrameParser,
    Heartbeat,
    HeartbeatAck,
    Message,
    MsgType,
    ReadEncoders,
    ReadStatus,
    SetWheels,
    StatusReport,
    Stop,
    StopAck,
    WheelsAck,
    crc16,
    encode,
    encode_raw,
)
from swarm.core.errors import ProtocolError

EXAMPLES: list[Message] = [
    SetWheels(120_000, -36_000),
    SetWheels(-(2**31), 2**31 - 1),
    Stop(),
    ReadEncoders(),
    ReadStatus(),
    Heartbeat(),
    WheelsAck(250_000, -250_000, int(Flags.MOVING | Flags.CLAMPED)),
    StopAck(int(Flags.WATCHDOG_STOPPED)),
    EncoderReport(2**64 - 1, -(2**63), 2**63 - 1),
    EncoderReport(1_234_567, 5_000_000, -12),
    StatusReport(1, 1, 0, int(Flags.MOVING), 300, 7, 3, 2),
    HeartbeatAck(0),
]
GOOD = encode(Heartbeat(), 77)  # the frame every corrupted one is followed by
NO_START = bytes(b for b in range(256) if b != START)


def stats_without(parser: FrameParser, *names: str) -> dict[str, int]:
    return {k: v for k, v in parser.errors.items() if k not in names and v}


def test_crc_is_ccitt_false() -> None:
    assert crc16(b"123456789") == 0x29B1


def test_every_type_has_an_example() -> None:
    assert {type(m) for m in EXAMPLES} == set(MESSAGES.values())
    assert all(t.reply in MESSAGES for t in MsgType if t.is_request)


@pytest.mark.parametrize("message", EXAMPLES, ids=lambda m: type(m).__name__)
def test_round_trip(message: Message) -> None:
    parser = FrameParser()
    frames = parser.feed(encode(message, 0xBEEF))
    assert len(frames) == 1
    assert frames[0].message == message
    assert frames[0].seq == 0xBEEF
    assert parser.pending == 0
    assert sum(parser.errors.values()) == 0 and parser.garbage_bytes == 0


def test_si_helpers() -> None:
    assert SetWheels.from_m_s(0.12, -0.0361) == SetWheels(120_000, -36_100)


def test_out_of_range_values_are_refused_when_encoding() -> None:
    with pytest.raises(ProtocolError, match="out of its wire range"):
        encode(SetWheels(2**31, 0), 1)
    with pytest.raises(ProtocolError, match="seq"):
        encode(Stop(), 70_000)
    with pytest.raises(ProtocolError, match="payload"):
        encode_raw(0x01, 1, bytes(MAX_PAYLOAD + 1))


def test_a_stream_split_into_single_bytes() -> None:
    stream = b"".join(encode(m, i) for i, m in enumerate(EXAMPLES))
    parser = FrameParser()
    got = [f.message for b in stream for f in parser.feed(bytes([b]))]
    assert got == EXAMPLES


def test_a_stream_split_at_random_points() -> None:
    rng = np.random.default_rng(5)
    stream = b"".join(encode(m, i) for i, m in enumerate(EXAMPLES * 5))
    cuts = sorted(int(c) for c in rng.integers(0, len(stream), 40))
    parser = FrameParser()
    got = []
    for a, b in zip([0, *cuts], [*cuts, len(stream)]):
        got += [f.message for f in parser.feed(stream[a:b])]
    assert got == EXAMPLES * 5


def corrupt_crc(frame: bytes) -> bytes:
    return frame[:-1] + bytes([frame[-1] ^ 0x01])


def flip_payload_bit(frame: bytes) -> bytes:
    return frame[:7] + bytes([frame[7] ^ 0x10]) + frame[8:]


def with_crc(body: bytes) -> bytes:
    return bytes([START]) + body + struct.pack("<H", crc16(body))


CORRUPTED = {
    "crc": [corrupt_crc(encode(SetWheels(1, 2), 3)), flip_payload_bit(encode(SetWheels(1, 2), 3))],
    "partial": [encode(EncoderReport(1, 2, 3), 4)[:-5]],  # cut short, then a new frame starts
    "bad_length": [
        bytes([START, 1, 0x01, 0, 0, MAX_PAYLOAD + 1]) + bytes(10),  # len beyond the maximum
        encode_raw(MsgType.SET_WHEELS, 5, bytes(7)),  # CRC fine, but 7 is not SET_WHEELS' 8 bytes
        encode_raw(MsgType.STOP, 5, b"\x00"),
    ],
    "bad_version": [encode_raw(MsgType.STOP, 6, b"", version=2), encode_raw(MsgType.STOP, 6, b"", version=0)],
    "unknown_type": [encode_raw(0x42, 7, b"abc"), encode_raw(0xFF, 7, b"")],
}


@pytest.mark.parametrize(("cls", "bad"), [(c, b) for c, bs in CORRUPTED.items() for b in bs],
                         ids=[f"{c}{i}" for c, bs in CORRUPTED.items() for i in range(len(bs))])
@pytest.mark.parametrize("chunk", [1, 3, 1000])
def test_corrupted_frames_are_counted_by_class_and_the_next_frame_decodes(cls: str, bad: bytes, chunk: int) -> None:
    parser = FrameParser()
    stream = bad + GOOD
    frames = []
    for i in range(0, len(stream), chunk):
        frames += parser.feed(stream[i:i + chunk])
    assert [f.message for f in frames] == [Heartbeat()]
    assert frames[0].seq == 77
    assert parser.errors[cls] == 1
    assert stats_without(parser, cls) == {}
    assert parser.pending == 0


def test_garbage_before_and_after() -> None:
    parser = FrameParser()
    frames = parser.feed(NO_START[:40] + GOOD + NO_START[100:130])
    assert [f.message for f in frames] == [Heartbeat()]
    assert parser.garbage_bytes == 70
    assert sum(parser.errors.values()) == 0


def test_random_garbage_between_frames_never_loses_a_good_frame_and_never_raises() -> None:
    rng = np.random.default_rng(7)
    parser = FrameParser()
    sent = []
    got = []
    for i in range(300):
        noise = rng.integers(0, 256, int(rng.integers(0, 20)), dtype=np.uint8).tobytes()
        msg = EXAMPLES[i % len(EXAMPLES)]
        sent.append(msg)
        got += [f.message for f in parser.feed(noise + encode(msg, i))]
    got += [f.message for f in parser.flush()]
    # random noise can fake a start byte; such a false start is rejected and rescanned, so every good
    # frame still arrives, in order (a CRC-valid frame made of pure noise is a 1 in 65536 event)
    assert [m for m in got if m in sent] == sent
    assert parser.garbage_bytes > 0


def test_truncated_frame_at_the_end_of_a_burst_is_partial_once_the_line_is_idle() -> None:
    parser = FrameParser()
    assert parser.feed(GOOD + encode(StatusReport(1, 1, 0, 0, 300, 0, 0, 0), 9)[:10]) != []
    assert parser.pending == 10
    assert parser.flush() == []
    assert parser.errors["partial"] == 1 and parser.pending == 0


def test_flush_finds_a_good_frame_behind_a_false_start() -> None:
    parser = FrameParser()
    # a lone start byte with a plausible length holds the parser until the line goes idle
    false_start = bytes([START, 1, 0x03, 0, 0, 40])
    assert parser.feed(false_start + GOOD) == []
    frames = parser.flush()
    assert [f.message for f in frames] == [Heartbeat()]
    assert parser.errors["partial"] == 1


def test_status_and_stats_shape() -> None:
    parser = FrameParser()
    parser.feed(GOOD)
    assert parser.stats() == {"frames": 1, "garbage_bytes": 0, **{c: 0 for c in ERROR_CLASSES}}


# --- the simulated controller's firmware (pure) -------------------------------------------------


def exchange(device: MotorControllerDevice, message: Message, now: float, seq: int = 1) -> Message:
    parser = FrameParser()
    frames = parser.feed(device.feed(encode(message, seq), now))
    assert len(frames) == 1 and frames[0].seq == seq
    return frames[0].message


def test_device_answers_each_request_with_its_reply_type() -> None:
    device = MotorControllerDevice()
    for request in (SetWheels(1000, 2000), Stop(), ReadEncoders(), ReadStatus(), Heartbeat()):
        assert request.TYPE.reply == exchange(device, request, 0.0).TYPE


def test_device_watchdog_stops_the_wheels_at_its_deadline() -> None:
    calls: list[tuple[float, float]] = []
    device = MotorControllerDevice(timeout=0.3, on_wheels=lambda left, right: calls.append((left, right)))
    device.poll(10.0)
    ack = exchange(device, SetWheels(100_000, 50_000), 10.0)
    assert ack == WheelsAck(100_000, 50_000, int(Flags.MOVING))
    device.poll(10.29)
    assert device.wheels == (0.1, 0.05)
    exchange(device, ReadEncoders(), 10.25)  # reads do not feed the watchdog
    device.poll(10.31)
    assert device.wheels == (0.0, 0.0)
    assert device.last_trip == pytest.approx(10.3)
    assert device.watchdog_trips == 1
    assert calls[-1] == (0.0, 0.0)
    # the encoders integrated exactly up to the deadline, not to the late poll
    report = exchange(device, ReadEncoders(), 11.0)
    assert isinstance(report, EncoderReport)
    assert report.left_um == pytest.approx(0.1 * 0.3 * 1e6, abs=1)
    assert report.t_us == 1_000_000
    status = exchange(device, ReadStatus(), 11.0)
    assert isinstance(status, StatusReport)
    assert status.flags & Flags.WATCHDOG_STOPPED and status.watchdog_trips == 1 and status.timeout_ms == 300
    # the next motion command clears the flag
    assert exchange(device, SetWheels(0, 0), 11.1) == WheelsAck(0, 0, 0)


def test_device_heartbeats_keep_the_wheels_turning() -> None:
    device = MotorControllerDevice(timeout=0.3)
    device.poll(0.0)
    exchange(device, SetWheels(100_000, 100_000), 0.0)
    for k in range(1, 20):
        exchange(device, Heartbeat(), 0.2 * k)
    device.poll(0.2 * 19 + 0.29)
    assert device.wheels == (0.1, 0.1)
    assert device.watchdog_trips == 0
    assert device.max_gap == pytest.approx(0.2)  # the longest time between commands: the margin used
    exchange(device, ReadEncoders(), 4.0)  # a read is not a command
    exchange(device, Stop(), 4.05)
    assert device.max_gap == pytest.approx(0.25)


def test_device_clamps_to_its_limit_and_says_so() -> None:
    device = MotorControllerDevice(max_wheel_speed=0.25)
    ack = exchange(device, SetWheels(400_000, -300_000), 0.0)
    assert ack == WheelsAck(250_000, -250_000, int(Flags.MOVING | Flags.CLAMPED))


def test_device_counts_bad_frames_and_answers_the_good_ones() -> None:
    device = MotorControllerDevice()
    replies = device.feed(corrupt_crc(encode(Stop(), 1)) + encode_raw(0x33, 2, b"") + encode(ReadStatus(), 3), 0.0)
    frames = FrameParser().feed(replies)
    assert len(frames) == 1
    status = frames[0].message
    assert isinstance(status, StatusReport)
    assert (status.crc_errors, status.frame_errors) == (1, 1)


def test_device_gives_up_on_a_frame_cut_by_an_idle_line() -> None:
    device = MotorControllerDevice(idle_flush=0.02)
    frame = encode(Stop(), 1)
    assert device.feed(frame[:4], 0.0) == b""
    replies = device.feed(encode(Heartbeat(), 2), 0.5)  # long after: the first frame is abandoned
    assert [f.message for f in FrameParser().feed(replies)] == [HeartbeatAck(0)]
    assert device.parser.errors["partial"] == 1


def test_device_ignores_replies_sent_to_it() -> None:
    device = MotorControllerDevice()
    assert device.feed(encode(StopAck(0), 1), 0.0) == b""
    assert device.unexpected == 1
