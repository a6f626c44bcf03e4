"""The navigator's answers to ``state`` (the whole swarm) and ``navigator/{id}/served`` (its part).

A ``state`` query is answered on its queryable's thread: the other navigators' parts are asked
then (a get on ``navigator/*/served``, remote sessions only, for at most ``peer_timeout`` s),
merged with this navigator's own robots (navigator.state_merge), and the subset the query asks
for is selected (navigator.state_query). A part that does not decode is counted and left out.
The whole swarm is thus built on demand: no navigator takes in the others' poses as they come,
so each one's load is its own robots' (docs/navigator.md, "Scale").
"""

from __future__ import annotations

from collections.abc import Callable

import zenoh

from navigator.state_merge import merge_parts
from navigator.state_query import StateQuery
from swarm.core.errors import SchemaError
from swarm.core.keys import Keys
from swarm.core.messages import SwarmState
from swarm.core.runtime import BadInput, reply
from swarm.core.schema import decode


class StateService:
    def __init__(self, session: zenoh.Session, keys: Keys, navigator_id: str, own: Callable[[], SwarmState],
                 bad: BadInput, peer_timeout: float) -> None:
        self.session, self.keys, self.id, self.own, self.bad = session, keys, navigator_id, own, bad
        self.peer_timeout = peer_timeout

    def parts(self) -> list[SwarmState]:
        """The other navigators' own robots, as they answer now."""
        out = []
        for r in self.session.get(self.keys.pattern("navigator_served"), timeout=self.peer_timeout,
                                  allowed_destination=zenoh.Locality.REMOTE):
            if r.ok is None:
                continue  # a time-out or an error reply: that navigator's robots are missing from this answer
            try:
                out.append(decode(SwarmState, r.ok.payload.to_bytes(), str(r.ok.key_expr)))
            except SchemaError as exc:
                self.bad.record("served part", exc)
        return out

    def whole(self) -> SwarmState:
        """Every navigator's robots, each once."""
        return merge_parts(self.own(), self.parts())

    def on_state(self, query: zenoh.Query) -> None:
        """``state``, or ``state?robots=r1,r2`` / ``?within=x0,y0,x1,y1`` / ``?page=N`` (navigator.state_query)."""
        params = query.parameters
        try:
            asked = StateQuery.parse(params.get("robots"), params.get("within"), params.get("page"))
        except ValueError as exc:
            self.bad.record("state query", exc)
            query.reply_err(f"{self.keys.state()}: {exc}")
            return
        reply(query, self.keys.state(), asked.select(self.whole()))

    def on_served(self, query: zenoh.Query) -> None:
        """``navigator/{id}/served``: its own robots only."""
        reply(query, self.keys.navigator_served(self.id), self.own())
