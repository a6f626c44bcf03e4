"""robot.motor_session and robot.controller_clock: the serial driver's exchanges with the simulated
controller's firmware (pure, no port, no thread), and the controller's clock dated on the host's."""

from __future__ import annotations

from robot.controller_clock import ControllerClock
from robot.motor_controller_sim import MotorControllerDevice
from robot.motor_protocol import EncoderReport, ReadEncoders, ReadStatus, StatusReport, Stop, StopAck, encode
from robot.motor_session import MotorSession, Reply


def session(reply_timeout: float = 0.1, idle_flush: float = 0.05) -> MotorSession:
    ticks = iter(range(1_000, 10**9, 1_000))
    return MotorSession(reply_timeout=reply_timeout, idle_flush=idle_flush, clock=lambda: next(ticks))


def test_replies_are_matched_to_their_requests_by_sequence_number() -> None:
    device = MotorControllerDevice()
    s = session()
    sent = [s.request(m, 1.0) for m in (ReadStatus(), Stop(), ReadEncoders())]
    answers = b"".join(device.feed(frame, 1.0) for frame in reversed(sent))  # answered in another order
    replies = [s.match(f, 1.02) for f in s.frames(answers, 1.02)]
    assert all(isinstance(r, Reply) for r in replies)
    kinds = [type(r.message) for r in replies if isinstance(r, Reply)]
    assert kinds == [EncoderReport, StopAck, StatusReport]
    assert all(isinstance(r, Reply) and abs(r.rtt - 0.02) < 1e-9 for r in replies)
    assert s.match(s.frames(device.feed(sent[0], 1.0), 1.03)[0], 1.03) == "unexpected_replies"  # answered twice


def test_a_reply_after_its_timeout_is_late_and_one_of_the_wrong_type_unexpected() -> None:
    device = MotorControllerDevice()
    s = session(reply_timeout=0.1)
    frame = s.request(ReadEncoders(), 0.0)
    assert s.expire(0.05) == 0
    assert s.expire(0.2) == 1
    assert s.match(s.frames(device.feed(frame, 0.0), 0.3)[0], 0.3) == "late_replies"
    s.request(ReadStatus(), 1.0)  # number 1, answered by a stop's ack
    assert s.match(s.frames(encode(StopAck(0), 1), 1.01)[0], 1.01) == "unexpected_replies"


def test_a_partial_frame_is_flushed_after_idle_flush_and_a_restart_drops_the_rest() -> None:
    device = MotorControllerDevice()
    s = session(idle_flush=0.05)
    reply = device.feed(s.request(ReadStatus(), 0.0), 0.0)
    assert s.frames(reply[:5], 0.0) == []
    assert s.frames(b"", 0.04) == []
    assert s.frames(b"", 0.06) == []  # a truncated frame is counted and dropped, not decoded
    assert s.parser.pending == 0 and s.parser.errors["partial"] == 1
    s.request(ReadStatus(), 1.0)
    s.restart(1.0)
    assert s.expire(5.0) == 0  # nothing awaited any more


def test_the_controller_clock_keeps_the_offset_of_the_shortest_round_trip() -> None:
    clock = ControllerClock()
    # a 4 ms exchange dates controller time 0 at host time 10.001 s; a slower one (20 ms) leaves that
    assert clock.date(1_000, 10_000_000_000, 10_004_000_000) == 10_002_000_000
    assert clock.date(3_000, 10_004_000_000, 10_024_000_000) == 10_004_000_000
    assert not clock.went_back(3_000)
    assert clock.went_back(2_999)


def test_the_controller_clock_always_advances_and_forgets_a_restarted_controller() -> None:
    clock = ControllerClock()
    first = clock.date(1_000_000, 5_000_000_000, 5_000_100_000)
    # a tighter exchange moves the offset back: the date still advances by 1 ns
    assert clock.date(1_000_001, 4_000_000_000, 4_000_000_002) == first + 1
    # a restarted controller (its clock back to 0.5 ms): the old offsets are dropped
    assert clock.went_back(500)
    assert clock.date(500, 9_000_000_000, 9_000_000_002) == 9_000_000_001
