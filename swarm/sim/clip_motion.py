"""How the robots of a simulated clip drive (pure, seeded): smooth differential-drive-like wandering
in the arena, staying inside and apart, and (``close_passes``) pairs that deliberately cross within
a few centimetres of each other, LED centres 3-5 cm apart at their closest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from swarm.core.errors import ConfigError
from swarm.sim.overhead_camera import Arena

FloatArray = npt.NDArray[np.float64]


@dataclass
class _Pass:
    """Robots i and j crossing: i drives along ``axis``, j against it, on lines ``offset`` apart
    (either side of the line through ``centre``)."""

    i: int
    j: int
    offset: float  # m
    axis: FloatArray
    centre: FloatArray
    steps: int = 0


def simulate(n: int, frames: int, fps: float, arena: Arena, rng: np.random.Generator, speed: float,
             body_radius: float, *, close_passes: int = 0,
             pass_rng: np.random.Generator | None = None) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Poses (frames, n, 3), forward speeds and turn rates (frames, n) of n robots wandering the arena.

    ``close_passes``: that many times (spread over the clip) the two nearest robots away from the
    walls drive at each other on lines 3-5 cm apart (drawn from ``pass_rng``) and cross."""
    x0, y0, x1, y1 = arena
    dt = 1.0 / fps
    margin = 0.1
    min_sep = 2 * body_radius + 0.06
    pos = np.zeros((n, 2))
    placed = 0
    for _ in range(100000):
        if placed == n:
            break
        p = rng.uniform([x0 + 0.2, y0 + 0.2], [x1 - 0.2, y1 - 0.2])
        if placed == 0 or np.min(np.hypot(*(pos[:placed] - p).T)) > 2.2 * min_sep:
            pos[placed] = p
            placed += 1
    if placed < n:
        raise ConfigError(f"make_clip: cannot place {n} robots apart in arena {arena}")
    theta = rng.uniform(-math.pi, math.pi, n)
    v_target = rng.uniform(0.6, 1.2, n) * speed
    v = v_target.copy()
    w = np.zeros(n)
    turn_left = np.zeros(n)  # seconds left of a turn in place
    turn_rate = np.zeros(n)
    centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    poses = np.zeros((frames, n, 3))
    speeds = np.zeros((frames, n))
    rates = np.zeros((frames, n))
    prng = pass_rng or np.random.default_rng(0)
    pass_starts = {int(frames * (0.04 + 0.9 * p / close_passes)) for p in range(close_passes)} if n >= 2 else set()
    passes: list[_Pass] = []
    for f in range(frames):
        if f in pass_starts:
            started = _start_pass(pos, arena, passes, prng)
            if started is not None:
                passes.append(started)
        poses[f, :, :2], poses[f, :, 2] = pos, theta
        # smooth random steering (Ornstein-Uhlenbeck on w), occasional turns in place
        w += (-w / 1.5) * dt + rng.normal(0.0, 1.0, n) * math.sqrt(dt)
        start_turn = (turn_left <= 0) & (rng.random(n) < 0.04 * dt)
        turn_left[start_turn] = rng.uniform(1.0, 2.5, int(start_turn.sum()))
        turn_rate[start_turn] = rng.choice([-1.5, 1.5], int(start_turn.sum()))
        heading = np.column_stack([np.cos(theta), np.sin(theta)])
        ahead = pos + 0.3 * heading
        v_cmd = v_target.copy()
        w_cmd = np.clip(w, -1.2, 1.2)
        out = (ahead[:, 0] < x0 + margin + 0.1) | (ahead[:, 0] > x1 - margin - 0.1) | \
              (ahead[:, 1] < y0 + margin + 0.1) | (ahead[:, 1] > y1 - margin - 0.1)
        to_centre = np.arctan2(centre[1] - pos[:, 1], centre[0] - pos[:, 0])
        err = np.angle(np.exp(1j * (to_centre - theta)))
        w_cmd = np.where(out, np.clip(3.0 * err, -2.0, 2.0), w_cmd)
        v_cmd = np.where(out, v_cmd * np.clip(np.cos(err), 0.2, 1.0), v_cmd)
        # keep apart: slow down and turn away from the nearest robot ahead
        d = pos[None, :, :] - pos[:, None, :]  # (i, j): j relative to i
        dist = np.hypot(d[..., 0], d[..., 1]) + np.eye(n) * 1e9
        bearing = np.angle(np.exp(1j * (np.arctan2(d[..., 1], d[..., 0]) - theta[:, None])))
        close = (dist < 0.35) & (np.abs(bearing) < 1.2) & ~_pairs(passes, n)
        nearest = np.where(close, dist, np.inf).argmin(axis=1)
        has = close.any(axis=1)
        nb = bearing[np.arange(n), nearest]
        nd = dist[np.arange(n), nearest]
        w_cmd = np.where(has, -np.sign(nb + 1e-9) * 2.0, w_cmd)
        v_cmd = np.where(has, v_cmd * np.clip((nd - min_sep) / 0.2, 0.0, 1.0), v_cmd)
        turning = turn_left > 0
        v_cmd = np.where(turning, 0.0, v_cmd)
        w_cmd = np.where(turning, turn_rate, w_cmd)
        passing = np.zeros((n, n), dtype=bool)  # pairs that may come close
        for cp in passes:
            passing[cp.i, cp.j] = passing[cp.j, cp.i] = True
            _steer_pass(cp, pos, theta, v_target, v_cmd, w_cmd)
            turn_left[[cp.i, cp.j]] = 0.0
        turn_left -= dt
        v += np.clip(v_cmd - v, -0.5 * dt, 0.5 * dt)  # acceleration limit 0.5 m/s^2
        speeds[f], rates[f] = v, w_cmd
        new_theta = theta + w_cmd * dt
        mid = theta + 0.5 * w_cmd * dt
        new_pos = pos + (v * dt)[:, None] * np.column_stack([np.cos(mid), np.sin(mid)])
        new_pos[:, 0] = np.clip(new_pos[:, 0], x0 + 0.05, x1 - 0.05)
        new_pos[:, 1] = np.clip(new_pos[:, 1], y0 + 0.05, y1 - 0.05)
        dd = new_pos[None, :, :] - new_pos[:, None, :]
        nd2 = np.hypot(dd[..., 0], dd[..., 1]) + np.eye(n) * 1e9
        blocked = ((nd2 < min_sep) & ~passing).any(axis=1)  # would bump: stay put this step
        new_pos[blocked] = pos[blocked]
        pos = new_pos
        theta = np.angle(np.exp(1j * new_theta))
        passes = [cp for cp in passes if not _pass_over(cp, pos)]
    return poses, speeds, rates


def _pairs(passes: list[_Pass], n: int) -> npt.NDArray[np.bool_]:
    out = np.zeros((n, n), dtype=bool)
    for p in passes:
        out[p.i, p.j] = out[p.j, p.i] = True
    return out


def _start_pass(pos: FloatArray, arena: Arena, passes: list[_Pass], rng: np.random.Generator) -> _Pass | None:
    """The nearest pair of free robots 0.4 m or more from the walls, to cross 3-5 cm apart."""
    x0, y0, x1, y1 = arena
    busy = {k for p in passes for k in (p.i, p.j)}
    inner = [k for k in range(len(pos)) if k not in busy and x0 + 0.4 < pos[k, 0] < x1 - 0.4
             and y0 + 0.4 < pos[k, 1] < y1 - 0.4]
    best: tuple[float, int, int] | None = None
    for a in inner:
        for b in inner:
            d = float(np.hypot(*(pos[a] - pos[b])))
            if a < b and d > 0.6 and (best is None or d < best[0]):
                best = (d, a, b)
    if best is None:
        return None
    d, i, j = best
    return _Pass(i, j, float(rng.uniform(0.033, 0.047)), axis=(pos[j] - pos[i]) / d, centre=(pos[i] + pos[j]) / 2)


def _steer_pass(p: _Pass, pos: FloatArray, theta: FloatArray, v_target: FloatArray, v_cmd: FloatArray,
                w_cmd: FloatArray) -> None:
    """Each of the pair holds its line: i at -offset/2 beside the axis driving along it, j at
    +offset/2 driving against it."""
    p.steps += 1
    normal = np.array([-p.axis[1], p.axis[0]])
    along = math.atan2(p.axis[1], p.axis[0])
    for me, sign in ((p.i, 1.0), (p.j, -1.0)):
        lateral = float(np.dot(pos[me] - p.centre, normal))
        want = sign * p.offset / 2
        heading = along + (0.0 if sign > 0 else math.pi) + sign * float(np.clip(8.0 * (want - lateral), -0.7, 0.7))
        err = float(np.angle(np.exp(1j * (heading - theta[me]))))
        w_cmd[me] = float(np.clip(3.0 * err, -2.0, 2.0))
        v_cmd[me] = v_target[me] * float(np.clip(math.cos(err), 0.0, 1.0)) ** 2


def _pass_over(p: _Pass, pos: FloatArray) -> bool:
    """Crossed and 0.25 m beyond each other (or given up after 60 s)."""
    return float(np.dot(pos[p.j] - pos[p.i], p.axis)) < -0.25 or p.steps > 3000


def interpolate(poses: FloatArray, tau: float) -> tuple[FloatArray, int]:
    """Poses (n, 3) at ``tau`` simulation steps (linear in x, y and the heading), and the step below."""
    k0 = min(max(math.floor(tau), 0), len(poses) - 1)
    frac = min(max(tau - k0, 0.0), 1.0)
    if frac == 0.0 or k0 + 1 >= len(poses):
        return poses[k0], k0
    a, b = poses[k0], poses[k0 + 1]
    out = a + frac * (b - a)
    out[:, 2] = np.angle(np.exp(1j * (a[:, 2] + frac * np.angle(np.exp(1j * (b[:, 2] - a[:, 2]))))))
    return out, k0
