"""swarm.core.files: secrets written whole, 0600 whatever the old file's mode, never through a
planted link, and only in the user's own folder that no one else may write."""

from __future__ import annotations

from pathlib import Path

import pytest

from swarm.core.errors import ConfigError
from swarm.core.files import private_folder, write_file


def mode(path: Path) -> int:
    return path.stat().st_mode & 0o777


def test_a_rewritten_secret_is_0600_and_whole(tmp_path: Path) -> None:
    path = tmp_path / "robot-r1.key"
    path.write_text("old")
    path.chmod(0o644)  # as an earlier version left it
    write_file(path, "new secret", secret=True)
    assert path.read_text() == "new secret" and mode(path) == 0o600
    write_file(tmp_path / "ca.pem", b"public", secret=False)
    assert mode(tmp_path / "ca.pem") == 0o644
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ca.pem", "robot-r1.key"]  # no temporary left


def test_a_planted_link_is_replaced_not_followed(tmp_path: Path) -> None:
    victim = tmp_path / "elsewhere.txt"
    victim.write_text("someone else's file")
    path = tmp_path / "users.txt"
    path.symlink_to(victim)
    write_file(path, "passwords", secret=True)
    assert victim.read_text() == "someone else's file"
    assert not path.is_symlink() and path.read_text() == "passwords"


def test_secrets_only_in_a_folder_no_one_else_may_write(tmp_path: Path) -> None:
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o777)
    with pytest.raises(ConfigError, match="others may write"):
        write_file(shared / "robot-r1.key", "x", secret=True)
    assert not (shared / "robot-r1.key").exists()
    link = tmp_path / "link"
    link.symlink_to(shared)
    with pytest.raises(ConfigError, match="not a folder"):
        private_folder(link)
    made = private_folder(tmp_path / "new" / "config")
    assert made.is_dir() and mode(made) == 0o700
