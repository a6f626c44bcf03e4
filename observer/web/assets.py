"""The page itself: HTML, CSS and JavaScript files in ``observer/web/static/`` (package data, so a
non-editable install serves them too), read once when the page starts."""

from __future__ import annotations

from collections.abc import Mapping
from importlib import resources
from types import MappingProxyType

# URL path -> (file in static/, content type)
STATIC: Mapping[str, tuple[str, str]] = MappingProxyType({
    "/": ("index.html", "text/html; charset=utf-8"),
    "/index.html": ("index.html", "text/html; charset=utf-8"),
    "/app.css": ("app.css", "text/css; charset=utf-8"),
    "/app.js": ("app.js", "text/javascript; charset=utf-8"),
    "/login": ("login.html", "text/html; charset=utf-8"),  # served without a session (observer.web.auth)
})


def load_static() -> dict[str, tuple[bytes, str]]:
    """URL path -> (body, content type) of every static file; FileNotFoundError if one is missing
    from the install."""
    root = resources.files("observer.web").joinpath("static")
    files = {name: root.joinpath(name).read_bytes() for name, _ in STATIC.values()}
    return {path: (files[name], ctype) for path, (name, ctype) in STATIC.items()}
