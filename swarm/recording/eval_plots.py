"""The paper's figures of a run's errors, as PNG files (matplotlib, Agg backend).

- ``trajectories.png``: each robot's served positions over its true path (Duan Figs. 8a, 10a, 11a);
- ``histograms.png``: histograms of E_pos (cm) and E_ang (°) over all scored poses (Figs. 8b, 10b);
- ``error_vs_distance.png``: E_pos against the true position's distance from its beacon's origin (Fig. 10c);
- ``errors_over_time.png``: E_pos and E_ang of each robot over the run's time (Fig. 11b).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from swarm.recording.evaluation import Evaluation
from swarm.recording.run_tracks import Track

NAMES = ("trajectories.png", "histograms.png", "error_vs_distance.png", "errors_over_time.png")


def write_plots(ev: Evaluation, folder: Path, truth: dict[str, Track] | None = None) -> list[Path]:
    """Draw the four figures into ``folder``; the files written. ``truth``: the true tracks, drawn
    whole over each robot's trials (else the truth at the scored poses only)."""
    folder.mkdir(parents=True, exist_ok=True)
    robots = ev.robots()
    colours = {r: plt.get_cmap("tab10")(i % 10) for i, r in enumerate(robots)}
    out = []
    t0 = min((int(t.t[0]) for t in ev.trials), default=0)

    fig, ax = plt.subplots(figsize=(7, 6.5), dpi=110)
    for tr in ev.trials:
        c = colours[tr.robot]
        track = (truth or {}).get(tr.robot)
        if track is not None and len(track):
            span = (track.t >= tr.t[0]) & (track.t <= tr.t[-1])
            ax.plot(track.x[span], track.y[span], "-", color=c, lw=1.2, alpha=0.6)
        else:
            ax.plot(tr.true_xy[:, 0], tr.true_xy[:, 1], "-", color=c, lw=1.2, alpha=0.6)
        ax.plot(tr.est_xy[:, 0], tr.est_xy[:, 1], ".", color=c, ms=2.5,
                label=f"{tr.robot} (served)" if tr.trial == 1 else None)
    ax.plot([], [], "-", color="grey", label="truth")
    ax.set_aspect("equal")
    ax.set_xlabel("x in G (m)")
    ax.set_ylabel("y in G (m)")
    ax.set_title("served global poses over the true paths")
    ax.legend(fontsize=7, loc="best")
    out.append(_save(fig, folder / NAMES[0]))

    e_pos = np.concatenate([100 * t.e_pos for t in ev.trials]) if ev.trials else np.zeros(0)
    e_ang = np.concatenate([np.degrees(t.e_ang) for t in ev.trials]) if ev.trials else np.zeros(0)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.6), dpi=110)
    a1.hist(e_pos, bins=30, color="tab:blue")
    a1.set_xlabel("position error E_pos (cm)")
    a1.set_ylabel("poses")
    a2.hist(e_ang, bins=30, color="tab:orange")
    a2.set_xlabel("heading error E_ang (°)")
    fig.suptitle(f"{len(e_pos)} scored poses, {len(robots)} robots")
    out.append(_save(fig, folder / NAMES[1]))

    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    for tr in ev.trials:
        ax.plot(tr.beacon_distance, 100 * tr.e_pos, ".", ms=2.5, color=colours[tr.robot],
                label=tr.robot if tr.trial == 1 else None)
    ax.set_xlabel("distance from the beacon's origin (m)")
    ax.set_ylabel("E_pos (cm)")
    ax.legend(fontsize=7)
    out.append(_save(fig, folder / NAMES[2]))

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5.5), dpi=110, sharex=True)
    for tr in ev.trials:
        s = (tr.t - t0) / 1e9
        label = tr.robot if tr.trial == 1 else None
        a1.plot(s, 100 * tr.e_pos, "-", lw=0.8, color=colours[tr.robot], label=label)
        a2.plot(s, np.degrees(tr.e_ang), "-", lw=0.8, color=colours[tr.robot])
    a1.set_ylabel("E_pos (cm)")
    a2.set_ylabel("E_ang (°)")
    a2.set_xlabel("time since the first scored pose (s)")
    a1.legend(fontsize=7, ncol=5)
    out.append(_save(fig, folder / NAMES[3]))
    return out


def _save(fig: plt.Figure, path: Path) -> Path:
    try:
        fig.tight_layout()
        fig.savefig(path)
    finally:
        plt.close(fig)
    return path
