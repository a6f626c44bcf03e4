"""`swarm observe` as README.md's observer section says, on a simulated video (encoded, decoded by OpenCV), and the
`swarm observer calibrate`, `calibrate-colors` and `run` subcommands."""

from __future__ import annotations

import json
import re
from pathlib import Path

import cv2
import numpy as np
import pytest

from observer.blink_codes import dump_blink_codes
from observer.colours import load_colours
from observer.evaluate import evaluate
from observer.homography import apply_homography, load_homography, save_homography
from swarm.core.testing import swarm_cli
from swarm.sim.overhead import IDEAL, Clip, make_clip

FRAMES = 150


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Clip]:
    folder = tmp_path_factory.mktemp("observe")
    clip = make_clip(6, FRAMES, seed=5, world=IDEAL)  # the realistic world's figures: bench/observe.py
    (folder / "keys.yaml").write_text(dump_blink_codes(clip.codes))  # type: ignore[arg-type]
    save_homography(folder / "H.yaml", clip.camera.H_image_to_world)
    for name, fourcc in (("clip.mp4", "mp4v"), ("clip.avi", "MJPG")):  # the first this OpenCV reads back
        clip.write(folder / name, fourcc)
        cap = cv2.VideoCapture(str(folder / name))
        ok = cap.read()[0] and int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == FRAMES
        cap.release()
        if ok:
            (folder / "video").write_text(name)
            break
    else:
        pytest.fail("this OpenCV reads back neither mp4v nor MJPG video")
    return folder, clip


def video(folder: Path) -> str:
    return str(folder / (folder / "video").read_text())


def observe(folder: Path, *extra: str, out: str = "tracks.jsonl"):  # type: ignore[no-untyped-def]
    return swarm_cli("observe", video(folder), "--keys", str(folder / "keys.yaml"),
                     "--homography", str(folder / "H.yaml"), "--out", str(folder / out), *extra, timeout=60)


def test_tracks_per_contract(scene: tuple[Path, Clip]) -> None:
    folder, clip = scene
    result = observe(folder)
    assert result.returncode == 0, result.stderr
    assert result.stdout == ""
    raw = (folder / "tracks.jsonl").read_text().splitlines()
    lines = [json.loads(line) for line in raw]
    assert lines and all(set(d) == {"frame", "id", "u", "v", "x", "y"} for d in lines)
    assert all(isinstance(d["frame"], int) and 0 <= d["frame"] < FRAMES for d in lines)
    assert [d["frame"] for d in lines] == sorted(d["frame"] for d in lines)
    per_frame: list[list[dict]] = [[] for _ in range(FRAMES)]
    for d in lines:
        per_frame[d["frame"]].append(d)
    assert all(len({d["id"] for d in fl}) == len(fl) for fl in per_frame)
    # x, y are u, v through H_IW
    uv = np.array([[d["u"], d["v"]] for d in lines])
    assert np.abs(apply_homography(clip.camera.H_image_to_world, uv) - [[d["x"], d["y"]] for d in lines]).max() < 1e-4
    q = evaluate(per_frame, clip.truth, clip.distractor_px)
    assert q.identified == 6 and q.max_frames_to_id is not None and q.max_frames_to_id <= 60
    assert q.wrong == 0 and q.at_distractors == 0
    assert q.recall >= 0.98
    assert q.world_err_median_m < 0.01
    summary = result.stderr.strip().splitlines()
    assert len(summary) == 1, result.stderr
    assert re.search(rf"{FRAMES} frames, \d+ fps processed, 6 of 6 robots identified: r1 r2 r3 r4 r5 r6", summary[0])


def test_annotated_video_and_trained_colours(scene: tuple[Path, Clip]) -> None:
    folder, _ = scene
    result = swarm_cli("observer", "calibrate-colors", video(folder), "--keys", str(folder / "keys.yaml"),
                       "--homography", str(folder / "H.yaml"), "--out", str(folder / "colours.yaml"), timeout=60)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    # only frames whose colour the code is sure of are labelled (no exposure straddling a switch)
    assert report["robots"] == 6 and report["samples"] > 250 and report["accuracy"] > 0.99
    assert report["blue"] > 100 and report["green"] > 100
    assert load_colours(folder / "colours.yaml").samples == report["samples"]
    result = observe(folder, "--colours", str(folder / "colours.yaml"), "--annotated", str(folder / "ann.mp4"),
                     out="tracks2.jsonl")
    assert result.returncode == 0, result.stderr
    assert "6 of 6 robots identified" in result.stderr
    cap = cv2.VideoCapture(str(folder / "ann.mp4"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == FRAMES
    frames = [cap.read()[1] for _ in range(FRAMES)]
    cap.release()
    src = cv2.VideoCapture(video(folder))
    plain = [src.read()[1] for _ in range(FRAMES)]
    src.release()
    # the overlay is drawn where it belongs: around each identified robot (its id label and ring),
    # not far from every robot; and the world origin's axes
    last = FRAMES - 1
    tracks = [json.loads(line) for line in (folder / "tracks2.jsonl").read_text().splitlines()]
    at_last = [d for d in tracks if d["frame"] == last]
    assert len(at_last) >= 5
    diff = cv2.absdiff(frames[last], plain[last]).max(axis=2) > 60
    for d in at_last:
        u, v = round(d["u"]), round(d["v"])
        assert diff[max(0, v - 30):v + 30, max(0, u - 30):u + 40].sum() > 20, d["id"]
    H = load_homography(folder / "H.yaml")
    ou, ov = (round(c) for c in apply_homography(np.linalg.inv(H), np.array([[0.0, 0.0]]))[0])
    if 0 <= ou < diff.shape[1] and 0 <= ov < diff.shape[0]:
        assert diff[max(0, ov - 15):ov + 15, max(0, ou - 15):ou + 15].sum() > 10
    near = np.zeros_like(diff)
    for d in at_last:
        cv2.circle(near.view(np.uint8), (round(d["u"]), round(d["v"])), 120, 1, -1)
    cv2.circle(near.view(np.uint8), (ou, ov), 200, 1, -1)
    assert diff[~near].mean() < 0.01  # away from robots and axes the video is the input's


def test_clear_errors(scene: tuple[Path, Clip], tmp_path: Path) -> None:
    folder, _ = scene
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"not a video")
    bad_keys = tmp_path / "keys.yaml"
    bad_keys.write_text("robots:\n  - {id: r1, blue: 2, green: 3}\n  - {id: r2, blue: 2, green: 3}\n")
    bad_h = tmp_path / "H.yaml"
    bad_h.write_text("H_image_to_world: [[1, 0, 0], [0, 1, 0]]\n")
    cases = [
        (["observe", str(junk), "--keys", str(folder / "keys.yaml"), "--homography", str(folder / "H.yaml"),
          "--out", str(tmp_path / "t.jsonl")], "ConfigError: .*junk.mp4: cannot read video"),
        (["observe", str(tmp_path / "none.mp4"), "--keys", str(folder / "keys.yaml"), "--homography",
          str(folder / "H.yaml"), "--out", str(tmp_path / "t.jsonl")], "ConfigError: .*none.mp4: no such video"),
        (["observe", video(folder), "--keys", str(bad_keys), "--homography", str(folder / "H.yaml"),
          "--out", str(tmp_path / "t.jsonl")], r"ConfigError: .*keys.yaml: robots\[1\].*already used"),
        (["observe", video(folder), "--keys", str(folder / "keys.yaml"), "--homography", str(bad_h),
          "--out", str(tmp_path / "t.jsonl")], "CameraFileError: .*H.yaml: H_image_to_world: expected a list of 3"),
        (["observer", "run", "--keys", str(folder / "keys.yaml"), "--homography", str(bad_h)],
         "CameraFileError: .*H.yaml: H_image_to_world: expected a list of 3 values"),
    ]
    for args, pattern in cases:
        result = swarm_cli(*args)
        assert result.returncode == 1, (args, result.stderr)
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and re.match(pattern, lines[0]), (args, result.stderr)


def test_calibrate_writes_the_homography_and_reports_the_error(tmp_path: Path) -> None:
    out = tmp_path / "H.yaml"
    pts = ["100,400,0,0", "540,410,3,0", "500,60,3,3", "140,70,0,3", "320,240,1.5,1.45"]
    args = ["observer", "calibrate", *[a for p in pts for a in ("--points", p)], "--out", str(out)]
    result = swarm_cli(*args)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["points"] == 5 and 0 < report["rms_m"] < 0.1 and report["out"] == str(out)
    H = load_homography(out)
    assert np.abs(apply_homography(H, [[100, 400], [540, 410]]) - [[0, 0], [3, 0]]).max() < 0.1
    result = swarm_cli(*args, "--origin", "320,240", "--direction", "540,240")
    assert result.returncode == 0, result.stderr
    H2 = load_homography(out)
    assert np.allclose(apply_homography(H2, [[320, 240]]), 0, atol=1e-9)
    result = swarm_cli("observer", "calibrate", "--points", "1,2,3,4", "--out", str(out))
    assert result.returncode == 1 and "at least 4 points" in result.stderr
