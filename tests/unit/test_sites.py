"""Unit tests of place recognition's pure core (robot.sites): scores, NIL and D rules, methods,
template choice, the decision rule, learning. Synthetic seeded images, no files."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest

from robot.sites.correlation import best_match, correlation, shifted_match, window_match
from robot.sites.learning import learn
from robot.sites.model import Reference, SitesMap, Template
from robot.sites.recognition import Params, Recognizer, template_score
from robot.sites.templates import BRIGHT, choose_templates
from swarm.core.errors import SitesError

U8 = npt.NDArray[np.uint8]
W, H = 320, 240


def world(seed: int = 0, size: tuple[int, int] = (700, 900)) -> U8:
    """A large random ceiling: smooth blobs plus fine texture, grey 40..200."""
    import cv2

    rng = np.random.default_rng(seed)
    coarse = cv2.GaussianBlur(rng.normal(0, 1, size).astype(np.float32), (0, 0), 6.0)
    fine = cv2.GaussianBlur(rng.normal(0, 1, size).astype(np.float32), (0, 0), 1.5)
    img = 120 + 60 * coarse / coarse.std() * 0.5 + 15 * fine / fine.std()
    return np.clip(img, 40, 200).astype(np.uint8)


def view(big: U8, x: int, y: int, noise: float = 0.0, seed: int = 1) -> U8:
    out = big[y:y + H, x:x + W].astype(np.float32)
    if noise:
        out += np.random.default_rng(seed).normal(0, noise, out.shape).astype(np.float32)
    return np.clip(out, 0, 255).astype(np.uint8)


def make_map(big: U8, spots: dict[str, tuple[int, int]]) -> SitesMap:
    m = SitesMap()
    for name, (x, y) in spots.items():
        m = learn(m, name, view(big, x, y), n=3, k=64, shift=32).map
    return m


SPOTS = {"a": (20, 20), "b": (400, 30), "c": (60, 420), "d": (520, 400)}


@pytest.fixture(scope="module")
def big() -> U8:
    return world(0)


@pytest.fixture(scope="module")
def sites_map(big: U8) -> SitesMap:
    return make_map(big, SPOTS)


def test_correlation_ignores_gain_and_offset(big: U8) -> None:
    a = view(big, 100, 100)[:64, :64]
    b = np.clip(0.5 * a.astype(np.float32) + 60, 0, 255).astype(np.uint8)
    assert correlation(a, a) == pytest.approx(1.0, abs=1e-5)
    assert correlation(a, b) == pytest.approx(1.0, abs=5e-3)  # rounding to uint8 only
    flat = np.full((64, 64), 90, np.uint8)
    assert correlation(a, flat) == 0.0  # no contrast: no evidence, not NaN


def test_site_scores_do_not_move_with_gain_or_offset(big: U8, sites_map: SitesMap) -> None:
    rec = Recognizer(sites_map, Params())
    q = view(big, 400 + 5, 30 - 3, noise=2.0)
    dim = np.clip(0.6 * q.astype(np.float32) + 30, 0, 255).astype(np.uint8)
    r1, r2 = rec.recognize(q), rec.recognize(dim)
    assert r1.site == r2.site == "b"
    for name in SPOTS:
        s1, s2 = r1.scores[name], r2.scores[name]
        assert (s1 is None) == (s2 is None)
        if s1 is not None and s2 is not None:
            assert s1 == pytest.approx(s2, abs=0.01)


def test_nil_at_or_below_threshold(big: U8, sites_map: SitesMap) -> None:
    ref = sites_map.sites["a"].references[0]
    t = ref.templates[0]
    q = view(big, 20 + 3, 20, noise=8.0)
    rho = template_score(q, ref.patch(t), t, Params(threshold=-1.0)).rho
    assert template_score(q, ref.patch(t), t, Params(threshold=rho - 1e-6)).score == pytest.approx(rho)
    nil = template_score(q, ref.patch(t), t, Params(threshold=rho))  # "at most T" is NIL
    assert nil.score is None and nil.why == "low"


@pytest.mark.parametrize("axis", ["x", "y"])
def test_shift_rule_along_x_or_y(big: U8, axis: str) -> None:
    """A template whose best match lies more than D from where it was learned, along x or along
    y alone, is NIL (method S); within D it scores."""
    ref_img = view(big, 200, 200)
    t = Template(128, 88, 64)
    patch = np.ascontiguousarray(ref_img[t.y:t.y + 64, t.x:t.x + 64])
    for shift, ok in ((20, True), (21, False)):
        dx, dy = (shift, 0) if axis == "x" else (0, shift)
        q = view(big, 200 - dx, 200 - dy)  # the scene moved by (dx, dy) in the image
        s = template_score(q, patch, t, Params(method="S", shift=20))
        assert (s.dx, s.dy) == (dx, dy)
        assert (s.score is not None) == ok, (shift, s)


def test_the_three_searches_find_the_same_shift(big: U8) -> None:
    ref_img = view(big, 200, 200)
    q = view(big, 200 - 7, 200 + 4, noise=2.0)
    t = Template(120, 90, 64)
    patch = np.ascontiguousarray(ref_img[90:154, 120:184])
    s, s2 = best_match(q, patch), window_match(q, patch, 120, 90, 32)
    f = shifted_match(q, ref_img, 32)
    assert s2 is not None
    assert (s.x - t.x, s.y - t.y) == (s2.x - t.x, s2.y - t.y) == (f.x, f.y) == (7, -4)
    assert window_match(q, patch, 120, 90, 3) is not None  # the window is clipped, still a match
    assert window_match(q[:50, :50], patch, 120, 90, 3) is None  # no placement fits


@pytest.mark.parametrize("method", ["F", "S", "S2"])
def test_methods_agree_on_easy_cases(big: U8, sites_map: SitesMap, method: str) -> None:
    rec = Recognizer(sites_map, Params(method=method))  # type: ignore[arg-type]
    for k, (name, (x, y)) in enumerate(SPOTS.items()):
        assert rec.recognize(view(big, x + 3, y - 2, noise=2.0, seed=k)).site == name
    other = world(5)  # another building
    result = rec.recognize(view(other, 100, 100))
    assert result.site is None and all(v is None for v in result.scores.values())
    assert result.reason == "all NIL"


def test_wrong_size_is_an_error(sites_map: SitesMap) -> None:
    with pytest.raises(SitesError, match="320x240"):
        Recognizer(sites_map, Params()).recognize(np.zeros((120, 160), np.uint8))


def grid_ceiling(seed: int = 0) -> U8:
    """A tile grid (period 50 px) with grain, one distinctive fixture and one lit lamp."""
    rng = np.random.default_rng(seed)
    img = 80 + rng.normal(0, 2, (H, W))
    img[:, ::50] -= 25
    img[::50, :] -= 25
    img[150:190, 220:262] = 40  # a dark grille with slots
    img[150:190:6, 222:260] = 130
    img[30:60, 40:140] = 250  # a lit lamp
    return np.clip(img, 0, 255).astype(np.uint8)


def test_template_choice_prefers_distinct_structure_away_from_lamps() -> None:
    img = grid_ceiling()
    chosen = choose_templates(img, 3, 64, 32)
    assert len(chosen) == 3
    bright = img >= BRIGHT
    for t in chosen:
        assert not bright[max(0, t.y - 2):t.y + 66, max(0, t.x - 2):t.x + 66].any()  # no lamp in it
    first = chosen[0]  # the best one holds the grille
    assert first.x <= 220 and first.x + 64 >= 262 and first.y <= 150 and first.y + 64 >= 190
    for i, a in enumerate(chosen):  # disjoint
        for b in chosen[i + 1:]:
            assert abs(a.x - b.x) >= 64 or abs(a.y - b.y) >= 64


def lookalikes() -> tuple[U8, U8, U8]:
    """Two sites with the same fixtures except one detail each, and a decoy with only the common ones."""
    base = grid_ceiling(1).astype(np.float32)
    base[30:60, 40:140] = 80  # no lamp here
    base[40:80, 40:80] = 35  # a common access panel
    a, b, decoy = base.copy(), base.copy(), base.copy()
    a[60:90, 150:175] = 170  # a's exit sign
    b[190:215, 60:110] = 30  # b's duct
    rng = np.random.default_rng(9)
    return tuple(np.clip(x + rng.normal(0, 1.5, x.shape), 0, 255).astype(np.uint8) for x in (a, b, decoy))  # type: ignore[return-value]


def test_strict_rule_tells_lookalikes_apart_and_rejects_the_decoy() -> None:
    a, b, decoy = lookalikes()
    result = learn(learn(SitesMap(), "a", a, n=3, k=64, shift=32).map, "b", b, n=3, k=64, shift=32)
    m = result.map
    strict, paper = Recognizer(m, Params()), Recognizer(m, Params(rule="paper"))
    assert strict.recognize(a).site == "a" and strict.recognize(b).site == "b"
    assert strict.recognize(decoy).site is None
    # the same templates under the paper's rule: the decoy is taken for a site
    shared_only = SitesMap(W, H, {
        name: type(site)(name, (Reference(image=site.references[0].image, templates=(Template(20, 20, 64),
                                                                                     Template(150, 140, 64))),))
        for name, site in m.sites.items()})
    assert Recognizer(shared_only, Params(rule="paper")).recognize(decoy).site is not None
    assert Recognizer(shared_only, Params()).recognize(decoy).site is None
    assert paper.recognize(a).site == "a"


def test_learning_a_lookalike_rechooses_the_earlier_sites_templates() -> None:
    a, b, _ = lookalikes()
    first = learn(SitesMap(), "a", a, n=3, k=64, shift=32)
    templates_alone = first.templates
    second = learn(first.map, "b", b, n=3, k=64, shift=32)
    kept_a = second.map.sites["a"].references[0].templates
    if second.rechosen:
        assert second.rechosen == ("a",) and kept_a != templates_alone
    rec = Recognizer(second.map, Params())
    assert not any(all(flags) for site in rec.shared.values() for flags in site)  # each reference keeps a distinct one


def test_user_templates_are_kept() -> None:
    a, b, _ = lookalikes()
    m = learn(SitesMap(), "a", a, n=3, k=64, shift=32, at=((20, 20), (150, 140))).map
    m2 = learn(m, "b", b, n=3, k=64, shift=32).map
    assert m2.sites["a"].references[0].templates == (Template(20, 20, 64), Template(150, 140, 64))
    assert not m2.sites["a"].references[0].auto


def test_inconsistent_shifts_are_nil(big: U8) -> None:
    """Templates matching at different displacements cannot come from one robot pose."""
    ref_img = view(big, 200, 200)
    m = SitesMap().learned("s", Reference(image=ref_img, templates=(Template(20, 20, 64), Template(220, 150, 64))))
    q = ref_img.copy()
    q[150:214, 235:299] = ref_img[150:214, 220:284]  # the second template's content moved 15 px
    d = Recognizer(m, Params(min_share=1.0)).site_score(q, "s")
    assert d.score is None and sorted(t.why for t in d.templates) == ["", "inconsistent"]
    assert Recognizer(m, Params(min_share=1.0, agree=20)).site_score(q, "s").score is not None


def test_margin_makes_a_tie_no_site(big: U8) -> None:
    img = view(big, 200, 200)
    t = (Template(30, 30, 64), Template(200, 120, 64))
    m = SitesMap().learned("x", Reference(image=img, templates=t)).learned("y", Reference(image=img, templates=t))
    # the same reference twice: every template is shared, so the strict rule never answers
    assert Recognizer(m, Params()).recognize(img).site is None
    paper = Recognizer(m, Params(rule="paper")).recognize(img)
    assert paper.site == "x"  # the paper's rule takes the first of a tie
    no_share_rule = Recognizer(m, Params(rule="strict", margin=0.05))
    no_share_rule.shared = {"x": [[False, False]], "y": [[False, False]]}
    tie = no_share_rule.recognize(img)
    assert tie.site is None and tie.reason.startswith("ambiguous")


def test_several_references_the_best_counts(big: U8) -> None:
    m = SitesMap().learned("a", Reference(image=view(big, 20, 20), templates=(Template(100, 80, 64),)))
    m = m.learned("a", Reference(image=view(big, 300, 300), templates=(Template(100, 80, 64),)), "add")
    assert len(m.sites["a"].references) == 2
    assert Recognizer(m, Params()).recognize(view(big, 302, 298)).site == "a"
    with pytest.raises(SitesError, match="exists already"):
        m.learned("a", Reference(image=view(big, 0, 0), templates=()))
    with pytest.raises(SitesError, match="invalid site name"):
        m.learned("a b", Reference(image=view(big, 0, 0), templates=()))


def test_coarse_to_fine_search_never_beats_the_exhaustive_one(big: U8) -> None:
    from robot.sites.correlation import coarse_to_fine_match, half

    rng = np.random.default_rng(4)
    ref_img = view(big, 200, 200)
    for _ in range(10):
        dx, dy = (int(v) for v in rng.integers(-30, 31, 2))
        q = view(big, 200 - dx, 200 - dy, noise=3.0, seed=int(rng.integers(1000)))
        # a template whose content stays in view after the shift
        x, y = int(rng.integers(max(0, -dx), min(256, 256 - dx))), int(rng.integers(max(0, -dy), min(176, 176 - dy)))
        patch = np.ascontiguousarray(ref_img[y:y + 64, x:x + 64])
        small = np.ascontiguousarray(half(ref_img)[y // 2:y // 2 + 32, x // 2:x // 2 + 32])
        fine = coarse_to_fine_match(q, half(q), patch, small, x, y, 32)
        full = window_match(q, patch, x, y, 32)
        assert fine is not None and full is not None
        assert fine.rho <= full.rho + 1e-5  # float32 sums over windows of other sizes
        assert (fine.x - x, fine.y - y) == (full.x - x, full.y - y) == (dx, dy)  # easy case: the same peak


def test_a_site_contested_by_another_sites_own_template_is_no_site(big: U8) -> None:
    """The strict rule names a only while no other site's distinctive template matches the view
    as well: here b is NIL (1 of its 3 templates) but that one shows b's own fixture, exactly."""
    q = view(big, 200, 200)
    other = world(7)
    a_ref = view(big, 200, 200, noise=12.0, seed=3)
    a_ref[150:214, 220:284] = other[0:64, 0:64]  # a does not have what b has at (220, 150)
    b_ref = view(other, 300, 300)
    b_ref[150:214, 220:284] = q[150:214, 220:284]
    m = SitesMap().learned("a", Reference(image=a_ref, templates=(Template(20, 20, 64), Template(120, 30, 64),
                                                                   Template(20, 150, 64))))
    m = m.learned("b", Reference(image=b_ref, templates=(Template(220, 150, 64), Template(20, 20, 64),
                                                          Template(120, 30, 64))))
    plain = Recognizer(m, Params(contest=False)).recognize(q)
    assert plain.site == "a" and plain.scores["b"] is None
    result = Recognizer(m, Params()).recognize(q)
    assert result.site is None and result.reason.startswith("contested: a")
