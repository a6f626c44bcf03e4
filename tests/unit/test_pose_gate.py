"""navigator.pose_gate: each robot key's poses at most at its rate; a flooder loses only its own."""

from __future__ import annotations

from navigator.pose_gate import PoseGate
from swarm.core.testing import FakeClock


def test_a_flooding_key_loses_only_its_own_excess() -> None:
    clock = FakeClock()
    gate = PoseGate(rate=100.0, burst=5, max_keys=3, clock=clock)
    taken = {"a": 0, "b": 0}
    for step in range(100):  # 1 s: "a" sends 1000 poses, "b" 30
        clock.advance(0.01)
        for _ in range(10):
            taken["a"] += gate.admit("a")
        if step % 3 == 0:
            taken["b"] += gate.admit("b")
    assert 100 <= taken["a"] <= 106  # its rate, and its burst once
    assert taken["b"] == 34  # every one of the well-behaved key's
    assert gate.flooded == 1000 - taken["a"]


def test_keys_beyond_the_bound_are_refused_and_a_forgotten_one_frees_its_place() -> None:
    gate = PoseGate(rate=10.0, burst=1, max_keys=2, clock=FakeClock())
    assert gate.admit("a") and gate.admit("b")
    assert not gate.admit("c") and gate.refused_keys == 1
    gate.forget("a")
    assert gate.admit("c")
