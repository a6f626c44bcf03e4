"""observer.observer: the whole pipeline on rendered frames, with distractors and an occluder; the
reports, headings with odometry, counters, and the evaluation bookkeeping."""

from __future__ import annotations

import math

import numpy as np
import pytest

from observer.blink_codes import BlinkCode
from observer.evaluate import evaluate
from observer.observer import Observer, ObserverParams, TrackReport
from swarm.core.errors import ConfigError
from swarm.core.geometry import angle_diff
from swarm.sim.overhead import IDEAL, Clip, make_clip


@pytest.fixture(scope="module")
def clip() -> Clip:
    return make_clip(6, 150, seed=21, world=IDEAL)  # the realistic world: bench/observe.py, test_swarm_up


def run(clip: Clip, observer: Observer, odometry: bool = False) -> list[list[TrackReport]]:
    out = []
    for f, frame in enumerate(clip.frames()):
        t = 100.0 + f / clip.fps  # any epoch: only differences matter
        if odometry:
            for r in clip.truth[f]:
                observer.feed_odometry(r.id, t, r.odom_theta, r.w, r.speed)
        out.append(observer.process(frame, t))
    return out


def test_identifies_tracks_and_never_names_a_distractor(clip: Clip) -> None:
    observer = Observer(codes=clip.codes, H_image_to_world=clip.camera.H_image_to_world)  # type: ignore[arg-type]
    reports = run(clip, observer, odometry=True)
    lines = [[{"id": r.id, "u": r.u, "v": r.v, "x": r.x, "y": r.y} for r in rs if r.identified] for rs in reports]
    q = evaluate(lines, clip.truth, clip.distractor_px)
    assert q.identified == 6 and q.max_frames_to_id is not None and q.max_frames_to_id <= 40
    assert q.wrong == 0 and q.at_distractors == 0
    assert q.recall > 0.98
    assert q.world_err_median_m < 0.005
    unnamed = [r for rs in reports for r in rs if not r.identified]
    assert unnamed and all(r.id is None and r.theta is None for r in unnamed)
    stats = observer.stats()
    assert stats["frames"] == 150 and stats["identifications"] >= 6 and stats["ms_per_frame"] > 0
    assert stats["odometry_accepted"] == 6 * 150
    # headings: moving robots' theta against the truth
    errors = []
    truth = {(f, r.id): r for f, rows in enumerate(clip.truth) for r in rows}
    for f, rs in enumerate(reports):
        for r in rs:
            row = truth[(f, r.id)] if r.id is not None else None
            if row is not None and r.theta is not None and f > 60:
                errors.append(abs(angle_diff(r.theta, row.theta)))
    assert errors and float(np.median(errors)) < math.radians(8)


def test_reports_and_bad_input() -> None:
    codes = [BlinkCode("a", 1, 2)]
    obs = Observer(codes=codes, H_image_to_world=np.eye(3), params=ObserverParams(fps=30))
    assert obs.stats()["frames"] == 0 and obs.process(np.zeros((120, 160, 3), np.uint8), 0.0) == []
    obs.feed_odometry("nobody", 0.0, 0.0, 0.0)
    assert obs.stats()["odometry_unknown_robot"] == 1
    with pytest.raises(ValueError, match="size changed"):
        obs.process(np.zeros((100, 160, 3), np.uint8), 0.1)
    with pytest.raises(ConfigError, match="singular"):
        Observer(codes=codes, H_image_to_world=np.zeros((3, 3)))
    with pytest.raises(ConfigError, match="already used"):
        Observer(codes=[BlinkCode("a", 1, 2), BlinkCode("b", 1, 2)], H_image_to_world=np.eye(3))
    with pytest.raises(ConfigError, match="fps"):
        ObserverParams(fps=0)


def test_evaluation_counts_wrong_lines_and_distractors(clip: Clip) -> None:
    truth = clip.truth[:2]
    r0 = truth[0][0]
    d = clip.distractor_px[0]
    lines = [[{"id": r0.id, "u": r0.u, "v": r0.v, "x": r0.x, "y": r0.y},
              {"id": truth[0][1].id, "u": float(d[0]), "v": float(d[1]), "x": 0.0, "y": 0.0}], []]
    q = evaluate(lines, truth, clip.distractor_px)
    assert q.lines == 2 and q.wrong == 1 and q.at_distractors == 1 and q.identified == 1
    assert q.world_err_median_m == pytest.approx(0.0)
    assert q.frames_to_id[truth[0][2].id] is None


def test_a_new_homography_keeps_identities_and_moves_world_positions(clip: Clip) -> None:
    """Recalibrating mid-stream (the page's /calibrate): the same tracks keep their ids, world
    positions follow the new H from the next frame on, and a bad H is refused."""
    H = np.asarray(clip.camera.H_image_to_world, dtype=np.float64)
    observer = Observer(codes=clip.codes, H_image_to_world=H)
    frames = list(clip.frames())
    before = [observer.process(frame, 100.0 + f / clip.fps) for f, frame in enumerate(frames[:100])][-1]
    shift = np.array([[1.0, 0.0, 2.0], [0.0, 1.0, -1.0], [0.0, 0.0, 1.0]])  # world moved by (+2, -1) m
    observer.set_homography(shift @ H)
    after = observer.process(frames[100], 100.0 + 100 / clip.fps)
    old = {r.id: (r.track, r.x, r.y) for r in before if r.id is not None}
    new = {r.id: (r.track, r.x, r.y) for r in after if r.id is not None}
    common = set(old) & set(new)
    assert len(common) >= 4
    for rid in common:
        track, x, y = new[rid]
        assert track == old[rid][0]
        assert abs(x - old[rid][1] - 2.0) < 0.05 and abs(y - old[rid][2] + 1.0) < 0.05
    with pytest.raises(ConfigError):
        observer.set_homography(np.zeros((3, 3)))
