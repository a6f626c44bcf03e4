"""The overlay's transforms (robot frame -> world -> image and back) and its drawing rules."""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np
import pytest

from observer.homography import apply_homography, calibrate_homography
from observer.overlay import (
    AXES,
    HISTORY,
    IDS,
    LOG,
    OverlaySettings,
    draw_overlay,
    image_to_world,
    parse_colour,
    robot_colour,
    robot_to_world,
    world_to_image,
    world_to_robot,
)
from swarm.core.errors import ConfigError
from swarm.core.messages import Log, Symbol, Viz, VizItem

# a perspective camera: image corners of a 640x480 frame over a trapezoid of floor
IMAGE = [[0.0, 0.0], [639.0, 0.0], [639.0, 479.0], [0.0, 479.0]]
WORLD = [[-0.4, 2.6], [2.4, 2.5], [2.0, 0.1], [0.0, 0.0]]
H = calibrate_homography(IMAGE, WORLD)
ONLY_LAYERS = [IDS, AXES, HISTORY, LOG]


@dataclass(frozen=True)
class Robot:
    id: str | None
    u: float
    v: float
    x: float
    y: float
    theta: float | None


def robot_at(rid: str, x: float, y: float, theta: float | None) -> Robot:
    u, v = world_to_image(H, [[x, y]])[0]
    return Robot(rid, float(u), float(v), x, y, theta)


def quiet() -> OverlaySettings:
    """Settings with the built-in classes hidden, so a test sees only the layers it publishes."""
    s = OverlaySettings()
    for name in ONLY_LAYERS:
        s.set(name, visible=False)
    return s


def blank() -> np.ndarray:
    return np.full((480, 640, 3), 40, np.uint8)


def test_robot_frame_point_goes_to_the_image_and_back_within_half_a_pixel() -> None:
    rng = np.random.default_rng(3)
    for _ in range(200):
        pose = (float(rng.uniform(0.2, 1.8)), float(rng.uniform(0.3, 2.2)), float(rng.uniform(-math.pi, math.pi)))
        p_r = rng.uniform(-0.3, 0.3, size=(5, 2))
        px = world_to_image(H, robot_to_world(p_r, pose))
        back = world_to_robot(image_to_world(H, px), pose)
        # compare in pixels: the round trip's error mapped back to the image
        again = world_to_image(H, robot_to_world(back, pose))
        assert np.max(np.linalg.norm(again - px, axis=1)) < 0.5
        assert np.allclose(back, p_r, atol=1e-9)


def test_robot_to_world_follows_conventions() -> None:
    # robot at (1, 2) facing +y: its forward (x_R) is world +y, its left (y_R) is world -x
    got = robot_to_world([[0.5, 0.0], [0.0, 0.5]], (1.0, 2.0, math.pi / 2))
    assert np.allclose(got, [[1.0, 2.5], [0.5, 2.0]])
    assert np.allclose(world_to_robot(got, (1.0, 2.0, math.pi / 2)), [[0.5, 0.0], [0.0, 0.5]])


def test_wkt_point_in_robot_frame_lands_where_the_pose_and_heading_put_it() -> None:
    robot = robot_at("r1", 1.0, 1.0, math.pi / 2)
    viz = {("r1", "target"): Viz(t=1, frame="robot",
                                 items=[VizItem(wkt="POINT (0.4 0.2)", style={"color": "#ff0000", "width": 2})])}
    out = draw_overlay(blank(), H_image_to_world=H, robots=[robot], viz=viz, settings=quiet())
    # forward 0.4 along +y, left 0.2 along -x: world (0.8, 1.4)
    expected = world_to_image(H, [[0.8, 1.4]])[0]
    red = np.argwhere((out[:, :, 2] > 200) & (out[:, :, 0] < 80))
    assert len(red) > 5
    centre = red.mean(axis=0)[::-1]  # (row, col) -> (u, v)
    assert np.linalg.norm(centre - expected) < 1.0
    # and nowhere near where a wrong heading (0) would put it: world (1.4, 1.2)
    wrong = world_to_image(H, [[1.4, 1.2]])[0]
    assert np.linalg.norm(centre - wrong) > 20


def test_world_frame_geometry_ignores_the_pose() -> None:
    robot = robot_at("r1", 1.0, 1.0, 0.3)
    viz = {("r1", "goal"): Viz(t=1, frame="world", items=[VizItem(wkt="POINT (1.5 0.5)",
                                                                   style={"color": "#00ff00"})])}
    out = draw_overlay(blank(), H_image_to_world=H, robots=[robot], viz=viz, settings=quiet())
    green = np.argwhere((out[:, :, 1] > 200) & (out[:, :, 2] < 80))
    assert np.linalg.norm(green.mean(axis=0)[::-1] - world_to_image(H, [[1.5, 0.5]])[0]) < 1.0


def test_hidden_class_draws_nothing_and_other_kinds_draw() -> None:
    robot = robot_at("r1", 1.0, 1.0, 0.0)
    items = [VizItem(wkt="LINESTRING (0 0, 0.5 0.2)"), VizItem(wkt="POLYGON ((0 0, 0.2 0, 0.2 0.2, 0 0))",
                                                                 style={"fill": True}, label="area"),
             VizItem(wkt="GEOMETRYCOLLECTION (POINT (0.1 -0.1), MULTIPOINT ((0 0.3), (0.1 0.3)))")]
    viz = {("r1", "plan"): Viz(t=1, frame="robot", items=items)}
    settings = quiet()
    frame = blank()
    shown = draw_overlay(frame, H_image_to_world=H, robots=[robot], viz=viz, settings=settings)
    assert np.count_nonzero(np.any(shown != frame, axis=2)) > 50
    settings.set("plan", visible=False)
    hidden = draw_overlay(frame, H_image_to_world=H, robots=[robot], viz=viz, settings=settings)
    assert np.array_equal(hidden, frame)
    assert np.array_equal(frame, blank())  # the input frame is never drawn on


def test_robot_frame_geometry_needs_a_heading() -> None:
    viz = {("r1", "plan"): Viz(t=1, frame="robot", items=[VizItem(wkt="POINT (0.2 0)")])}
    out = draw_overlay(blank(), H_image_to_world=H, robots=[robot_at("r1", 1.0, 1.0, None)], viz=viz,
                       settings=quiet())
    assert np.array_equal(out, blank())


def test_alpha_blends_the_class_colour_with_the_frame() -> None:
    robot = robot_at("r1", 1.0, 1.0, 0.0)
    viz = {("r1", "blob"): Viz(t=1, frame="robot", items=[VizItem(wkt="POINT (0 0)", style={"width": 8})])}
    settings = quiet()
    settings.set("blob", color="#ffffff", alpha=0.5)
    out = draw_overlay(blank(), H_image_to_world=H, robots=[robot], viz=viz, settings=settings)
    u, v = (int(c) for c in np.round(world_to_image(H, [[1.0, 1.0]])[0]))
    assert abs(int(out[v, u, 0]) - round(0.5 * 255 + 0.5 * 40)) <= 2
    settings.set("blob", alpha=1.0)
    opaque = draw_overlay(blank(), H_image_to_world=H, robots=[robot], viz=viz, settings=settings)
    assert tuple(opaque[v, u]) == (255, 255, 255)
    settings.set("blob", alpha=0.0)
    assert np.array_equal(draw_overlay(blank(), H_image_to_world=H, robots=[robot], viz=viz, settings=settings),
                          blank())


def test_item_alpha_multiplies_class_alpha() -> None:
    robot = robot_at("r1", 1.0, 1.0, 0.0)
    viz = {("r1", "blob"): Viz(t=1, frame="robot",
                               items=[VizItem(wkt="POINT (0 0)", style={"width": 8, "alpha": 0.5})])}
    settings = quiet()
    settings.set("blob", color="#ffffff", alpha=0.5)
    out = draw_overlay(blank(), H_image_to_world=H, robots=[robot], viz=viz, settings=settings)
    u, v = (int(c) for c in np.round(world_to_image(H, [[1.0, 1.0]])[0]))
    assert abs(int(out[v, u, 0]) - round(0.25 * 255 + 0.75 * 40)) <= 2


def test_builtins_symbols_and_log_draw_near_the_robot() -> None:
    robot = robot_at("r1", 1.0, 1.0, 0.5)
    symbols = {("r1", "state"): Symbol(t=1, kind="text", text="searching"),
               ("r1", "belief"): Symbol(t=1, kind="bars", values=[0.2, 0.8]),
               ("r1", "battery"): Symbol(t=1, kind="gauge", values=[0.6])}
    logs = {"r1": [Log(t=1, text="found it")]}
    history = {"r1": [(100.0, 100.0), (120.0, 110.0), (140.0, 115.0)]}
    frame = blank()
    out = draw_overlay(frame, H_image_to_world=H, robots=[robot, Robot(None, 10, 10, 0, 0, None)],
                       symbols=symbols, logs=logs, history=history)
    changed = np.argwhere(np.any(out != frame, axis=2))
    assert len(changed) > 200
    # each symbol class hides on its own
    settings = quiet()
    base = draw_overlay(frame, H_image_to_world=H, robots=[robot], symbols=symbols, settings=settings)
    settings.set("belief", visible=False)
    assert not np.array_equal(draw_overlay(frame, H_image_to_world=H, robots=[robot], symbols=symbols,
                                           settings=settings), base)


def test_unparseable_wkt_is_skipped_not_fatal() -> None:
    viz = {("r1", "bad"): Viz(t=1, frame="world", items=[VizItem(wkt="POINT (")])}
    out = draw_overlay(blank(), H_image_to_world=H, robots=[robot_at("r1", 1.0, 1.0, 0.0)], viz=viz,
                       settings=quiet())
    assert np.array_equal(out, blank())


def test_settings_validate_and_are_thread_safe() -> None:
    s = OverlaySettings()
    with pytest.raises(ConfigError):
        s.set("plan", alpha=1.5)
    with pytest.raises(ConfigError):
        s.set("plan", color="red")
    with pytest.raises(ConfigError):
        s.set("bad name!", visible=True)

    def flip(n: int) -> None:
        for i in range(500):
            s.set(f"layer{n}", visible=i % 2 == 0, alpha=(i % 10) / 10)

    threads = [threading.Thread(target=flip, args=(n,)) for n in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    snap = s.snapshot()
    assert all(not snap[f"layer{n}"].visible for n in range(4))
    s.set("layer0", color="#abc")
    assert s.get("layer0").color == "#abc"
    assert s.set("layer0", clear_color=True).color is None


def test_colours() -> None:
    assert parse_colour("#ff8000") == (0, 128, 255)
    assert parse_colour("#f00") == (0, 0, 255)
    assert robot_colour("r1") == robot_colour("r1")
    assert robot_colour("r1") != robot_colour("r2")


def test_world_to_image_inverts_H() -> None:
    assert np.allclose(apply_homography(H, world_to_image(H, WORLD)), WORLD)


def test_http_address() -> None:
    from observer.web import parse_http_address

    assert parse_http_address("8080") == ("127.0.0.1", 8080)
    assert parse_http_address("0.0.0.0:9000") == ("0.0.0.0", 9000)
    assert parse_http_address(":81") == ("127.0.0.1", 81)
    with pytest.raises(ConfigError):
        parse_http_address("host:http")


def test_a_navigators_world_geometry_is_drawn_and_an_untracked_robots_is_not() -> None:
    """A navigator's beacon area (world frame, keyed "navigator/ID": nothing to track) is drawn; the
    layers of a robot the observer does not track are not (they belong with the robot on the page)."""
    area = Viz(t=1, frame="world", items=[VizItem(wkt="POLYGON ((1 0.5, 2 0.5, 2 1.5, 1 1.5, 1 0.5))",
                                                  style={"color": "#00ff00"})])
    mine = Viz(t=1, frame="robot", items=[VizItem(wkt="POINT (0.2 0)", style={"color": "#00ff00"})])
    out = draw_overlay(blank(), H_image_to_world=H, robots=[], viz={("navigator/n1", "beacon_area"): area},
                       settings=quiet())
    assert np.count_nonzero((out[:, :, 1] > 200) & (out[:, :, 2] < 80)) > 100
    none = draw_overlay(blank(), H_image_to_world=H, robots=[], viz={("r9", "plan"): mine, ("r9", "zone"): area},
                        settings=quiet())
    assert np.count_nonzero((none[:, :, 1] > 200) & (none[:, :, 2] < 80)) == 0
