"""The wire stays the same: the exact bytes of messages before msgspec and before each addition,
encoded and decoded by today's schemas (swarm.core.schema, swarm.core.messages)."""

from __future__ import annotations

import pytest

from swarm.core.messages import Command, PoseBeacon
from swarm.core.schema import Schema, decode, encode
from swarm.core.sim_messages import CameraFrame

KEY = "swarm/robot/r1/test"

# the bytes the hand-written engine (before msgspec) encoded these messages to: the wire is unchanged
WIRE_T = 1_700_000_000_123_456_789
WIRE = [
    # epoch (an addition of issue 15, 0 by default) comes last, before the schema version
    (PoseBeacon(t=WIRE_T, beacon="b1", x=1.0, y=-2.5, theta=0.5, q=0.9, seq=5, cov=[0.01] * 9, age=0.1, rate=10.0),
     "8da174cf17979cfe3d85cd15a6626561636f6ea26231a178cb3ff0000000000000a179cbc004000000000000a57468657461cb3fe000"
     "0000000000a171cb3feccccccccccccda373657105a3636f7699" + "cb3f847ae147ae147b" * 9 + "a3666978c3a3616765cb3fb9"
     "99999999999aa472617465cb4024000000000000a565706f636800a25f7601"),
    (Command(t=WIRE_T, kind="velocity", v=0.1, w=-0.2),
     # the contract's addition id (nil when no ack is asked for) follows kind; site (goto-site, nil
     # otherwise) comes last, before the schema version
     "8da174cf17979cfe3d85cd15a46b696e64a876656c6f63697479a26964c0a176cb3fb999999999999aa177cbbfc999999999999aa178c0a179c0"
     "a56672616d65c0a57368617065c0a473697a65c0a9646972656374696f6ec0a473697465c0a25f7601"),
    (CameraFrame(t=WIRE_T, seq=1, width=2, height=1, encoding="mono8", data=b"\x00\xff"),
     "87a174cf17979cfe3d85cd15a373657101a5776964746802a668656967687401a8656e636f64696e67a56d6f6e6f38a464617461c402"
     "00ffa25f7601"),
]


@pytest.mark.parametrize(("msg", "wire"), WIRE, ids=[type(m).__name__ for m, _ in WIRE])
def test_wire_bytes_unchanged(msg: Schema, wire: str) -> None:
    assert encode(msg).hex() == wire
    assert decode(type(msg), bytes.fromhex(wire), KEY) == msg


def test_a_pose_from_before_epochs_decodes_as_epoch_0() -> None:
    """A robot of an older release sends no epoch: its pose is of the beacon's first epoch."""
    before = ("8ca174cf17979cfe3d85cd15a6626561636f6ea26231a178cb3ff0000000000000a179cbc004000000000000a574686574"
              "61cb3fe0000000000000a171cb3feccccccccccccda373657105a3636f7699" + "cb3f847ae147ae147b" * 9 +
              "a3666978c3a3616765cb3fb999999999999aa472617465cb4024000000000000a25f7601")
    assert decode(PoseBeacon, bytes.fromhex(before), KEY).epoch == 0


def test_a_command_from_before_goto_site_decodes_without_a_site() -> None:
    """A controller of an older release sends no site field: its commands decode as before."""
    before = ("8ca174cf17979cfe3d85cd15a46b696e64a876656c6f63697479a26964c0a176cb3fb999999999999aa177cbbfc99999"
              "9999999aa178c0a179c0a56672616d65c0a57368617065c0a473697a65c0a9646972656374696f6ec0a25f7601")
    cmd = decode(Command, bytes.fromhex(before), KEY)
    assert cmd.kind == "velocity" and cmd.site is None and cmd.v == 0.1
