"""Place recognition under the sim's lightings (robot.sites on swarm.sim.ceilings' renders), and
references learned on the way (robot.sites.adapt). Seeded renders, no files beyond tmp_path."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt
import pytest

from robot.sites import store
from robot.sites.adapt import AdaptPolicy, adapt, lighting_change
from robot.sites.features import FEATURES, lights_off, structure_image
from robot.sites.learning import learn
from robot.sites.model import SitesMap
from robot.sites.recognition import Params, Recognition, Recognizer
from swarm.core.errors import ConfigError, SitesError
from swarm.core.geometry import Pose2
from swarm.sim.auto_exposure import AutoExposure
from swarm.sim.ceilings import SPOTS, UNKNOWN, LightState, SiteViews, default_site_views, light_at
from swarm.sim.lighting import LIGHTINGS

U8 = npt.NDArray[np.uint8]
SIZE = (320, 240)


def jitter(pose: Pose2, rng: np.random.Generator) -> Pose2:
    """A self-positioning as the paper's: sigma 2.4 cm, 1.3 deg."""
    return Pose2(pose.x + rng.normal(0, 0.024), pose.y + rng.normal(0, 0.024),
                 pose.theta + rng.normal(0, math.radians(1.3)))


def nearest_lamp(views: SiteViews, pose: Pose2) -> int:
    lamps = views.scene.lamps
    return min(range(len(lamps)), key=lambda i: math.hypot(lamps[i].x - pose.x, lamps[i].y - pose.y))


@pytest.fixture(scope="module")
def views() -> SiteViews:
    return default_site_views(seed=0)


@pytest.fixture(scope="module")
def learned(views: SiteViews) -> SitesMap:
    """The eight sites learned under C1, the camera's auto-exposure settled, as a robot learns."""
    rng = np.random.default_rng(0)
    m = SitesMap()
    for name, pose in SPOTS.items():
        m = learn(m, name, views.render(jitter(pose, rng), "C1", SIZE, auto_exposure=AutoExposure()),
                  n=3, k=64, shift=32).map
    return m


def state_for(case: str, pose: Pose2, views: SiteViews) -> tuple[LightState, bool]:
    """The light state of a case at a site, and whether the camera auto-exposes."""
    if case in ("tube", "flicker-lit"):
        return LightState("C1", failing=nearest_lamp(views, pose), failing_level=0.0 if case == "tube" else 1.0), True
    if case == "day":
        return LightState("C2", daylight=1.6, lamp_level=0.9), True
    return LightState(case), case not in ("C1", "C2", "C3", "C4", "C5")


CASES = [x.name for x in LIGHTINGS] + ["tube", "day"]


@pytest.mark.parametrize("case", CASES)
def test_every_lighting_right_sites_no_wrong_unknowns_rejected(views: SiteViews, learned: SitesMap,
                                                              case: str) -> None:
    """Learned under C1; recognised under the paper's C1..C5 (a fixed exposure) and the new
    cases (lamps dimmed, morning sun, dusk, a dark tube, daylight at its highest; auto-exposure)."""
    rng = np.random.default_rng(sum(map(ord, case)))
    rec = Recognizer(learned, Params())
    right, wrong = 0, []
    for name, pose in SPOTS.items():
        state, ae = state_for(case, pose, views)
        site = rec.recognize(views.render(jitter(pose, rng), state, SIZE,
                                          auto_exposure=AutoExposure() if ae else None)).site
        right += site == name
        if site is not None and site != name:
            wrong.append(f"{name}->{site}")
    accepted = []
    for name, pose in UNKNOWN.items():
        state, ae = state_for(case, pose, views)
        result = rec.recognize(views.render(jitter(pose, rng), state, SIZE,
                                            auto_exposure=AutoExposure() if ae else None))
        if result.site is not None:
            accepted.append(f"{name}->{result.site}")
    assert wrong == [] and accepted == []
    assert right >= 7, f"{case}: {right} of 8 sites recognised"


def test_locally_normalised_features_keep_structure_under_a_ramp_of_light(views: SiteViews) -> None:
    """Light falling off by 10x across the view at half the exposure: the grey image's correlation
    with the reference drops, the locally normalised one's hardly moves."""
    ref = views.render(SPOTS["s5"], "C1", SIZE)
    ramp = np.linspace(1.0, 0.1, SIZE[0], dtype=np.float32)[None, :]
    dim = np.clip(ref.astype(np.float32) * ramp * 0.5 + np.random.default_rng(1).normal(0, 2, ref.shape), 0, 255
                  ).astype(np.uint8)
    window = (slice(40, 200), slice(40, 280))

    def rho(kind: str) -> float:
        a = structure_image(ref, kind)[window].astype(np.float32)  # type: ignore[arg-type]
        b = structure_image(dim, kind)[window].astype(np.float32)  # type: ignore[arg-type]
        return float(cv2.matchTemplate(a, b, cv2.TM_CCOEFF_NORMED)[0, 0])

    assert rho("local") > 0.95 and rho("local") > rho("grey") + 0.04
    for kind in FEATURES:
        assert structure_image(ref, kind).shape == ref.shape and structure_image(ref, kind).dtype == np.uint8


def test_lights_off_fills_lamps_in() -> None:
    img = np.full((60, 80), 90, np.uint8)
    img[20:30, 10:60] = 250
    out = lights_off(img)
    assert out.max() < 200 and abs(float(out[25, 30]) - 90) < 20
    plain = np.full((60, 80), 90, np.uint8)
    assert lights_off(plain) is plain



def test_lights_off_divides_out_the_light_a_lamp_casts_beside_it() -> None:
    """A lit tube brightens the tiles beside it (2x at the tube, falling off over 20 px): with its
    lamps off most of that light is gone from the tiles beside it (what is left is at a scale
    below LAMP_LIGHT_PX), and the tile grid's lines keep their contrast."""
    h, w = 240, 320
    yy = np.mgrid[0:h, 0:w][0].astype(np.float32)
    ceiling = np.full((h, w), 100.0, np.float32)
    ceiling[(yy.astype(int) % 40) < 2] = 70.0  # the tile grid
    ceiling[:, (np.arange(w) % 40) < 2] = 70.0
    tube_y = 110.0
    near = 1.0 + np.exp(-np.abs(yy - tube_y) / 20.0)
    img = np.clip(ceiling * near, 0, 255).astype(np.uint8)
    img[106:114, 60:260] = 250  # the lit tube, saturated
    out = lights_off(img).astype(np.float32)
    beside, far = (slice(124, 128), slice(165, 175)), (slice(205, 215), slice(165, 175))
    lit = float(img[beside].mean()) / float(img[far].mean())
    unlit = float(out[beside].mean()) / float(out[far].mean())
    assert lit > 1.4 and 0.95 < unlit < 1.0 + 0.4 * (lit - 1.0)
    line, tile = float(out[200:202, 165:175].mean()), float(out[far].mean())
    assert line < 0.8 * tile  # the grid stays
    assert out.max() < 200  # the tube is gone

# ---- references learned on the way (robot.sites.adapt)


def confident_result(site: str, score: float = 0.9) -> Recognition:
    return Recognition(site, {site: score, "other": None})


def test_a_confident_recognition_under_other_lighting_adds_a_reference(views: SiteViews, learned: SitesMap) -> None:
    rec = Recognizer(learned, Params())
    dusk = views.render(SPOTS["s3"], "C8", SIZE, auto_exposure=AutoExposure())
    result = rec.recognize(dusk)
    assert result.site == "s3"
    assert lighting_change(dusk, learned.sites["s3"].references[0].image) > AdaptPolicy().change
    added = adapt(learned, result, dusk, AdaptPolicy(), shift=32, learned_at="t")
    assert added is not None
    refs = added.map.sites["s3"].references
    assert len(refs) == 2 and refs[1].adapted and not refs[0].adapted and refs[1].image is dusk
    assert [len(s.references) for n, s in added.map.sites.items() if n != "s3"] == [1] * 7
    # under the same lighting as a reference: nothing new to learn
    same = views.render(SPOTS["s3"], "C1", SIZE, auto_exposure=AutoExposure())
    assert adapt(learned, rec.recognize(same), same, AdaptPolicy(), shift=32) is None
    # not confident: no site, or a low score, or a close runner-up
    assert adapt(learned, Recognition(None, {"s3": None}), dusk, AdaptPolicy(), shift=32) is None
    assert adapt(learned, confident_result("s3", 0.7), dusk, AdaptPolicy(), shift=32) is None
    close = Recognition("s3", {"s3": 0.9, "s2": 0.85})
    assert adapt(learned, close, dusk, AdaptPolicy(), shift=32) is None


def test_references_are_bounded_and_hand_learned_ones_stay(views: SiteViews, learned: SitesMap) -> None:
    policy = AdaptPolicy(max_references=3)
    m = learned
    images = {}
    for i, state in enumerate([LightState("C8"), LightState("C7"), LightState("C3"), LightState("C6")]):
        images[i] = views.render(SPOTS["s5"], state, SIZE)
        out = adapt(m, confident_result("s5"), images[i], policy, shift=32, learned_at=f"t{i}")
        if out is not None:
            m = out.map
    refs = m.sites["s5"].references
    assert len(refs) == 3
    assert not refs[0].adapted and refs[0].image is learned.sites["s5"].references[0].image
    assert all(r.adapted for r in refs[1:]) and refs[-1].learned_at == "t3"  # the oldest adapted gave way
    full_by_hand = SitesMap(m.width, m.height, {**m.sites, "s5": replace(m.sites["s5"], references=tuple(
        replace(r, adapted=False) for r in refs))})
    assert adapt(full_by_hand, confident_result("s5"), images[0], policy, shift=32) is None
    with pytest.raises(SitesError, match="max_references"):
        AdaptPolicy(max_references=0)


def test_adapted_references_survive_the_store_and_old_maps_read(views: SiteViews, learned: SitesMap,
                                                               tmp_path: Path) -> None:
    dusk = views.render(SPOTS["s3"], "C8", SIZE, auto_exposure=AutoExposure())
    added = adapt(learned, Recognizer(learned, Params()).recognize(dusk), dusk, AdaptPolicy(), shift=32)
    assert added is not None
    store.save(tmp_path / "m", added.map)
    back = store.load(tmp_path / "m")
    assert [r.adapted for r in back.sites["s3"].references] == [False, True]
    index = (tmp_path / "m" / "sites.json")
    index.write_text(index.read_text().replace('"adapted": true', '"x": 1').replace('"adapted": false', '"y": 2'))
    assert not any(r.adapted for s in store.load(tmp_path / "m").sites.values() for r in s.references)


# ---- the sim's lighting effects (swarm.sim.ceilings, swarm.sim.auto_exposure, swarm.sim.render)


def test_light_states_flicker_and_daylight() -> None:
    rng = np.random.default_rng(3)
    states = [light_at("C2", t, rng, failing_lamp=2, flicker=0.3, day_swing=0.5, day_period_s=100.0)
              for t in np.linspace(0, 100, 400)]
    lit = np.mean([s.failing_level == 1.0 for s in states])
    assert 0.2 < lit < 0.4
    days = [s.daylight for s in states]
    assert max(days) == pytest.approx(1.5, abs=0.01) and min(days) == pytest.approx(0.5, abs=0.01)
    off = light_at("C2", 30.0, rng)  # every effect off: the lighting itself
    assert off.key() == LightState("C2").key()
    with pytest.raises(ConfigError, match="lighting 'C9'"):
        LightState("C9")


def test_effects_change_the_ceiling_and_off_values_do_not(views: SiteViews) -> None:
    scene = views.scene
    base = scene.texture("C1")
    assert scene.texture(LightState("C1", lamp_level=1.0, failing=-1)) is base
    dim = scene.texture("C6")
    assert float(dim.mean()) < 0.7 * float(base.mean())
    lamp = scene.lamps[6]
    tube_dark = scene.texture(LightState("C1", failing=6, failing_level=0.0))
    x0, y0 = scene.extent[0], scene.extent[1]
    col, row = int((lamp.x - x0) / scene.mpp), int((lamp.y - y0) / scene.mpp)
    assert base[row, col] >= 225 and tube_dark[row, col] < 200
    morning, dusk = scene.texture("C7"), scene.texture("C8")
    assert float(morning.mean()) > 3 * float(dusk.mean())


def test_lit_tubes_light_the_ceiling_beside_them_more_than_between_them() -> None:
    """The near field of a lit tube (swarm.sim.ceilings.NEAR_FIELD): in the hall, tubes 1 m apart,
    the ceiling beside a tube gets at least 1.25 times the light of the ceiling half-way between two
    tubes (the independent renders show about 1.35), and with that tube off (C4: the western tubes
    only, no daylight) the swing is gone."""
    scene = default_site_views(seed=0, hall=True).scene
    x0, y0 = scene.extent[0], scene.extent[1]

    def light(field: npt.NDArray[np.float32], x: float, y: float) -> float:
        return float(field[int((y - y0) / scene.mpp), int((x - x0) / scene.mpp)])

    tube = next(fx for fx in scene.lamps if fx.kind == "tube" and abs(fx.x - 1.8) < 1e-6 and abs(fx.y - 1.5) < 1e-6)
    beside, between = tube.y + tube.width / 2 + 0.05, tube.y + 0.5  # 5 cm from the batten; between two rows
    lit = scene.illumination(LightState("C1"))
    assert light(lit, tube.x, beside) > 1.25 * light(lit, tube.x, between)
    off = scene.illumination(LightState("C4"))
    assert light(off, tube.x, beside) == pytest.approx(light(off, tube.x, between), rel=0.05)


def test_auto_exposure_settles_towards_its_target(views: SiteViews) -> None:
    ae = AutoExposure()
    dark = views.render(SPOTS["s3"], "C8", SIZE)
    settled = views.render(SPOTS["s3"], "C8", SIZE, auto_exposure=ae)
    assert ae.gain > 1.5 and float(settled.mean()) > 1.5 * float(dark.mean())
    bright = AutoExposure()
    sunny = views.render(SPOTS["s1"], "C7", SIZE, auto_exposure=bright)
    assert bright.gain < 0.9 and abs(float(sunny.mean()) - bright.target) < 0.15 * bright.target
    with pytest.raises(ConfigError, match="auto-exposure"):
        AutoExposure(min_gain=2.0, max_gain=1.0)


def test_scene_keys_have_off_values() -> None:
    from swarm.core.config import apply_mapping
    from swarm.sim.config import SimScene

    on = SimScene()
    assert on.lamp_level < 1.0 and on.failing_lamp >= 0 and on.day_swing > 0 and on.auto_exposure
    SimScene(lamp_level=1.0, failing_lamp=-1, flicker=0.0, day_swing=0.0, auto_exposure=False, lighting="C8")
    with pytest.raises(ConfigError, match="flicker"):  # configs are validated as they are layered
        apply_mapping(SimScene(), {"flicker": 1.5}, "test")


def test_the_robot_learns_a_reference_on_the_way(views: SiteViews, tmp_path: Path) -> None:
    """robot.site_service: a site taught under C1, seen confidently at dusk: the map on disk gets
    an adapted reference (learned in its own thread, waited for by close), and no more under the same light."""
    from robot.config import SitesConfig
    from robot.site_service import SiteService
    from swarm.core.camera_feed import Frame

    service = SiteService(SitesConfig(map=str(tmp_path / "m")), camera_name="r1")
    for i, name in enumerate(("s5", "s6")):
        service.keep(Frame(views.render(SPOTS[name], "C1", None, auto_exposure=AutoExposure()), i, i))
        service.learn(name)
    dusk = views.render(SPOTS["s5"], "C8", None, auto_exposure=AutoExposure())
    service.keep(Frame(dusk, 10, 10))
    assert service.recognize(lost=True).site == "s5"
    assert service._adapting is not None
    service.close(timeout_s=30.0)  # waits for the reference being learned (the daemon's close does)
    assert not service._adapting.is_alive()
    on_disk = store.load(tmp_path / "m")
    assert [r.adapted for r in on_disk.sites["s5"].references] == [False, True]
    assert on_disk.sites["s5"].references[1].camera == "r1"
    service.keep(Frame(dusk, 11, 11))
    assert service.recognize(lost=True).site == "s5"
    if service._adapting is not None:
        service._adapting.join(30.0)
    assert len(store.load(tmp_path / "m").sites["s5"].references) == 2
    off = SiteService(SitesConfig(map=str(tmp_path / "m"), max_references=1))
    off.keep(Frame(views.render(SPOTS["s6"], "C8", None, auto_exposure=AutoExposure()), 12, 12))
    assert off.recognize(lost=True).site == "s6" and off._adapting is None


@pytest.fixture(scope="module")
def hall() -> tuple[SiteViews, Recognizer]:
    """The second building (HALL_SPOTS), its sites learned with every tube on."""
    from swarm.sim.ceilings import HALL_SPOTS

    views = default_site_views(seed=2, hall=True)
    rng = np.random.default_rng(2)
    m = SitesMap()
    for name, pose in HALL_SPOTS.items():
        m = learn(m, name, views.render(jitter(pose, rng), "C1", SIZE, auto_exposure=AutoExposure()),
                  n=3, k=64, shift=32).map
    return views, Recognizer(m, Params())


@pytest.mark.parametrize("lighting", ["C3", "C4", "C5", "C8"])
def test_the_hall_of_repeated_tubes_with_its_tubes_off(hall: tuple[SiteViews, Recognizer], lighting: str) -> None:
    """Every site under the same array of tubes, told apart by one detail; learned with every
    tube on, recognised with some or all off (the tubes then all but vanish), and the places
    between the sites, under the same tubes, rejected. h4 has nothing but a 6 cm detector: it may
    be rejected, never taken for another site; hu2, one tube period from h4, is the next test's."""
    from swarm.sim.ceilings import HALL_SPOTS, HALL_UNKNOWN

    views, rec = hall
    rng = np.random.default_rng(sum(map(ord, lighting)))
    for name, pose in HALL_SPOTS.items():
        site = rec.recognize(views.render(jitter(pose, rng), lighting, SIZE, auto_exposure=AutoExposure())).site
        assert site == name or (name == "h4" and site is None), (lighting, name, site)
    for name, pose in HALL_UNKNOWN.items():
        result = rec.recognize(views.render(jitter(pose, rng), lighting, SIZE, auto_exposure=AutoExposure()))
        assert result.site is None or name == "hu2", (lighting, name, result.scores)


def test_a_place_one_tube_period_from_a_dot_only_site_is_rejected(hall: tuple[SiteViews, Recognizer]) -> None:
    """hu2 shows h4's tubes one period (1 m) away, without h4's 6 cm detector. Before the sim
    rendered the tubes' near field this place was taken for h4 (a strict xfail); with the lit
    ceiling's scalloping in the learning frame, h4's templates are chosen elsewhere and hu2 is
    rejected (map seeds 0-5 measured). The limit behind it stands: docs/sites.md."""
    from swarm.sim.ceilings import HALL_UNKNOWN

    views, rec = hall
    rng = np.random.default_rng(5)
    answers = [rec.recognize(views.render(jitter(HALL_UNKNOWN["hu2"], rng), lighting, SIZE,
                                          auto_exposure=AutoExposure())).site for lighting in ("C1", "C3", "C6")
               for _ in range(3)]
    assert answers == [None] * 9, answers
