"""The motor-controller serial protocol, version 1 (docs/motor-protocol.md): frames and messages. Pure.

One frame, every multi-byte field little-endian::

    A5 | version | type | seq (u16) | len (u8) | payload (len bytes) | crc (u16)

``crc`` is CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) over version..payload. The host sends
requests (types 0x01-0x7F); the controller answers each with the reply type ``request | 0x80``
and the request's ``seq``. Quantities are integers in micro-units: wheel speeds in um/s,
distances in um, controller time in us since its boot.

``FrameParser`` is the incremental decoder both sides use: feed it bytes as they come, get whole
frames back. It never raises on bad input; it resynchronises on the next start byte and counts
what it rejected by class (``crc``, ``partial``, ``bad_length``, ``bad_version``,
``unknown_type``) and the bytes it skipped between frames (``garbage_bytes``).
"""

from __future__ import annotations

import binascii
import struct
from collections import Counter
from dataclasses import astuple, dataclass
from enum import IntEnum, IntFlag
from typing import ClassVar

from swarm.core.errors import ProtocolError

START = 0xA5
VERSION = 1
HEADER_LEN = 6  # start, version, type, seq (2), len
CRC_LEN = 2
MAX_PAYLOAD = 64
MAX_FRAME = HEADER_LEN + MAX_PAYLOAD + CRC_LEN
REPLY_BIT = 0x80
ERROR_CLASSES = ("crc", "partial", "bad_length", "bad_version", "unknown_type")


class MsgType(IntEnum):
    SET_WHEELS = 0x01
    STOP = 0x02
    READ_ENCODERS = 0x03
    READ_STATUS = 0x04
    HEARTBEAT = 0x05
    WHEELS_ACK = 0x81
    STOP_ACK = 0x82
    ENCODERS = 0x83
    STATUS = 0x84
    HEARTBEAT_ACK = 0x85

    @property
    def is_request(self) -> bool:
        return not self.value & REPLY_BIT

    @property
    def reply(self) -> MsgType:
        """The reply type of a request type."""
        return MsgType(self.value | REPLY_BIT)


class Flags(IntFlag):
    """Controller state bits, in every ack and in the status reply."""

    MOVING = 0x01  # the commanded wheel speeds are not both zero
    WATCHDOG_STOPPED = 0x02  # the heartbeat timeout stopped the motors; cleared by SET_WHEELS or STOP
    FAULT = 0x04  # motor driver fault (over-current, over-temperature)
    CLAMPED = 0x08  # the last SET_WHEELS exceeded the controller's speed limit and was clamped


def crc16(data: bytes | bytearray | memoryview) -> int:
    """CRC-16/CCITT-FALSE (check value of b"123456789": 0x29B1)."""
    return binascii.crc_hqx(bytes(data), 0xFFFF)


# --- messages: one dataclass per type, fields in wire units ------------------------------------


@dataclass(frozen=True)
class SetWheels:
    """Hold these wheel surface speeds (um/s, positive forward) until the next command or the watchdog."""

    TYPE: ClassVar[MsgType] = MsgType.SET_WHEELS
    FORMAT: ClassVar[str] = "<ii"
    left_um_s: int
    right_um_s: int

    @classmethod
    def from_m_s(cls, left: float, right: float) -> SetWheels:
        return cls(round(left * 1e6), round(right * 1e6))


@dataclass(frozen=True)
class Stop:
    TYPE: ClassVar[MsgType] = MsgType.STOP
    FORMAT: ClassVar[str] = "<"


@dataclass(frozen=True)
class ReadEncoders:
    TYPE: ClassVar[MsgType] = MsgType.READ_ENCODERS
    FORMAT: ClassVar[str] = "<"


@dataclass(frozen=True)
class ReadStatus:
    TYPE: ClassVar[MsgType] = MsgType.READ_STATUS
    FORMAT: ClassVar[str] = "<"


@dataclass(frozen=True)
class Heartbeat:
    TYPE: ClassVar[MsgType] = MsgType.HEARTBEAT
    FORMAT: ClassVar[str] = "<"


@dataclass(frozen=True)
class WheelsAck:
    """The speeds the controller applied (after its own clamp), um/s, and its flags."""

    TYPE: ClassVar[MsgType] = MsgType.WHEELS_ACK
    FORMAT: ClassVar[str] = "<iiB"
    left_um_s: int
    right_um_s: int
    flags: int


@dataclass(frozen=True)
class StopAck:
    TYPE: ClassVar[MsgType] = MsgType.STOP_ACK
    FORMAT: ClassVar[str] = "<B"
    flags: int


@dataclass(frozen=True)
class EncoderReport:
    """Cumulative wheel travel (um, signed) since the controller's boot, at controller time ``t_us``."""

    TYPE: ClassVar[MsgType] = MsgType.ENCODERS
    FORMAT: ClassVar[str] = "<Qqq"
    t_us: int
    left_um: int
    right_um: int


@dataclass(frozen=True)
class StatusReport:
    """Versions, flags, the watchdog timeout and the controller's own error counters."""

    TYPE: ClassVar[MsgType] = MsgType.STATUS
    FORMAT: ClassVar[str] = "<BBBBHIII"
    protocol: int
    fw_major: int
    fw_minor: int
    flags: int
    timeout_ms: int
    crc_errors: int  # frames the controller rejected for their CRC
    frame_errors: int  # every other frame it rejected (partial, length, version, type)
    watchdog_trips: int  # times the heartbeat timeout stopped moving motors


@dataclass(frozen=True)
class HeartbeatAck:
    TYPE: ClassVar[MsgType] = MsgType.HEARTBEAT_ACK
    FORMAT: ClassVar[str] = "<B"
    flags: int


Message = (SetWheels | Stop | ReadEncoders | ReadStatus | Heartbeat | WheelsAck | StopAck | EncoderReport
           | StatusReport | HeartbeatAck)
MESSAGES: dict[MsgType, type[Message]] = {
    cls.TYPE: cls for cls in (SetWheels, Stop, ReadEncoders, ReadStatus, Heartbeat, WheelsAck, StopAck,
                              EncoderReport, StatusReport, HeartbeatAck)
}


@dataclass(frozen=True)
class Frame:
    """One decoded frame: its sequence number and message."""

    seq: int
    message: Message


def encode_raw(msg_type: int, seq: int, payload: bytes, version: int = VERSION) -> bytes:
    """A frame around any type and payload (tests use it to build frames the parser must reject)."""
    if not 0 <= seq <= 0xFFFF:
        raise ProtocolError(f"seq must be in 0..65535, got {seq}")
    if len(payload) > MAX_PAYLOAD:
        raise ProtocolError(f"payload must be at most {MAX_PAYLOAD} bytes, got {len(payload)}")
    body = struct.pack("<BBHB", version, msg_type, seq, len(payload)) + payload
    return bytes([START]) + body + struct.pack("<H", crc16(body))


def encode(message: Message, seq: int) -> bytes:
    """The frame of ``message`` with sequence number ``seq`` (0..65535)."""
    try:
        payload = struct.pack(message.FORMAT, *astuple(message))
    except struct.error as exc:
        raise ProtocolError(f"{type(message).__name__}{astuple(message)}: a value is out of its wire range "
                            f"({message.FORMAT}): {exc}") from None
    return encode_raw(message.TYPE, seq, payload)


def decode_payload(msg_type: MsgType, payload: bytes) -> Message | None:
    """The message of a type and payload; None if the payload's length is not the type's."""
    cls = MESSAGES[msg_type]
    if len(payload) != struct.calcsize(cls.FORMAT):
        return None
    return cls(*struct.unpack(cls.FORMAT, payload))


class FrameParser:
    """Incremental frame decoder: ``feed(bytes) -> frames``; rejects are counted, never raised.

    A candidate frame starts at a start byte. Its header alone rejects it when ``len`` exceeds
    MAX_PAYLOAD (``bad_length``). A complete candidate whose CRC fails is ``partial`` when a
    CRC-valid frame starts inside it (it was cut short), else ``crc``; either way only its start
    byte is dropped and the bytes after it are scanned again, so a good frame behind a false
    start is still found. A CRC-valid frame of another version, of an unknown type, or whose
    payload length is not its type's is skipped whole (``bad_version``, ``unknown_type``,
    ``bad_length``). ``flush()`` tells the parser the line went idle: a frame still incomplete
    is ``partial``.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self.errors: Counter[str] = Counter({name: 0 for name in ERROR_CLASSES})
        self.frames = 0
        self.garbage_bytes = 0

    @property
    def pending(self) -> int:
        """Bytes held back: the start of a frame not complete yet."""
        return len(self._buf)

    def stats(self) -> dict[str, int]:
        return {"frames": self.frames, "garbage_bytes": self.garbage_bytes, **self.errors}

    def feed(self, data: bytes | bytearray | memoryview) -> list[Frame]:
        self._buf += data
        return self._scan(final=False)

    def flush(self) -> list[Frame]:
        """The line is idle: give up on an incomplete frame (``partial``) and scan what follows it."""
        return self._scan(final=True)

    def _complete_frame_at(self, k: int, final: bool) -> bool | None:
        """Whether a CRC-valid frame starts at ``k``; None when more bytes are needed to tell."""
        buf = self._buf
        if len(buf) - k < HEADER_LEN:
            return False if final else None
        length = buf[k + 5]
        if length > MAX_PAYLOAD:
            return False
        end = k + HEADER_LEN + length + CRC_LEN
        if end > len(buf):
            return False if final else None
        return crc16(buf[k + 1:end - CRC_LEN]) == int.from_bytes(buf[end - CRC_LEN:end], "little")

    def _bad_crc_class(self, i: int, end: int, final: bool) -> str | None:
        """``partial`` if a valid frame starts inside [i, end), else ``crc``; None: need more bytes."""
        k = self._buf.find(START, i + 1, end)
        while k >= 0:
            found = self._complete_frame_at(k, final)
            if found is None:
                return None
            if found:
                return "partial"
            k = self._buf.find(START, k + 1, end)
        return "crc"

    def _scan(self, final: bool) -> list[Frame]:
        buf = self._buf
        out: list[Frame] = []
        i = 0
        while i < len(buf):
            j = buf.find(START, i)
            if j < 0:
                self.garbage_bytes += len(buf) - i
                i = len(buf)
                break
            self.garbage_bytes += j - i
            i = j
            if len(buf) - i < HEADER_LEN:
                if not final:
                    break
                self.errors["partial"] += 1
                i += 1
                continue
            length = buf[i + 5]
            if length > MAX_PAYLOAD:
                self.errors["bad_length"] += 1
                i += 1
                continue
            end = i + HEADER_LEN + length + CRC_LEN
            if end > len(buf):
                if not final:
                    break
                self.errors["partial"] += 1
                i += 1
                continue
            body = bytes(buf[i + 1:end - CRC_LEN])
            if crc16(body) != int.from_bytes(buf[end - CRC_LEN:end], "little"):
                cls = self._bad_crc_class(i, end, final)
                if cls is None:
                    break
                self.errors[cls] += 1
                i += 1
                continue
            version, type_code, seq, _ = struct.unpack_from("<BBHB", body)
            i = end
            if version != VERSION:
                self.errors["bad_version"] += 1
                continue
            try:
                msg_type = MsgType(type_code)
            except ValueError:
                self.errors["unknown_type"] += 1
                continue
            message = decode_payload(msg_type, body[HEADER_LEN - 1:])
            if message is None:
                self.errors["bad_length"] += 1
                continue
            self.frames += 1
            out.append(Frame(seq, message))
        del buf[:i]
        return out
