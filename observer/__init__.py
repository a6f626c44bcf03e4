"""The observer: a fixed camera over the arena that identifies robots by their LED blink codes,
tracks them and overlays their published state (issues 4 and 5). Not built yet: the spine has
only the place where it plugs in (``swarm observer``, keys ``observer/{oid}/track/{id}``)."""
