"""A robot's place recognition: its sites map, the newest frame, recognition and learning.

The daemon's edge around the pure ``robot.sites`` core: it reads and writes the map's folder,
reduces camera frames to the map's size (area averaging, same aspect ratio), and is called from
the daemon's loop (recognition while the beacon is lost) and from zenoh queryables (recognition on
request, learning), hence the lock.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Literal

import cv2
import numpy as np
import numpy.typing as npt

from robot.config import SitesConfig
from robot.site_route import RouteParams, SiteRoute
from robot.sites import store
from robot.sites.adapt import AdaptPolicy, adapt, wanted
from robot.sites.homing import Offset, site_offset
from robot.sites.learning import learn
from robot.sites.model import DEFAULT_AGREE, DEFAULT_SHIFT, DEFAULT_SIZE, SitesMap, check_name, scaled_default
from robot.sites.recognition import Params, Recognition, Recognizer
from robot.sites.topology import record_leg
from robot.sites.tour_record import Leg, TourRecorder
from swarm.core.camera import UpwardCamera
from swarm.core.camera_feed import Frame
from swarm.core.errors import SitesError
from swarm.core.geometry import Pose2
from swarm.core.site_messages import PoseSite, SiteLearned, SiteRecognition

U8Image = npt.NDArray[np.uint8]


class SiteService:
    def __init__(self, config: SitesConfig, *, camera_name: str = "") -> None:
        self.config = config
        self.folder = Path(config.map)
        self.camera_name = camera_name
        self._lock = threading.Lock()
        self.map = store.load(self.folder) if store.exists(self.folder) else SitesMap()
        self._recognizer: Recognizer | None = None
        self._frame: tuple[int, U8Image] | None = None  # (t_ns, grey at the map's size)
        self._recognizer = self._recognizer_for(self.map)
        self._adapting: threading.Thread | None = None  # learning a reference on the way, one at a time
        self.tour = TourRecorder() if config.record else None
        self._tour_after: int | None = None  # a tour stop's site wanted from a view at or after this (ns)

    def _shift(self, width: int) -> int:
        return self.config.shift or scaled_default(DEFAULT_SHIFT, width)

    def _recognizer_for(self, m: SitesMap) -> Recognizer | None:
        return None if m.empty else Recognizer(
            m, Params(method=self.config.method, threshold=self.config.threshold, shift=self._shift(m.width),
                      agree=scaled_default(DEFAULT_AGREE, m.width)))

    def _size(self, image: U8Image) -> tuple[int, int]:
        h, w = image.shape[:2]
        if not self.map.empty:
            return self.map.width, self.map.height
        width = min(self.config.width, w)
        return width, max(1, round(h * width / w))

    def keep(self, frame: Frame) -> None:
        """Remember ``frame`` (grey, at the map's size) as the newest view."""
        image: U8Image = frame.image if frame.image.ndim == 2 else np.asarray(
            cv2.cvtColor(frame.image, cv2.COLOR_BGR2GRAY), dtype=np.uint8)
        with self._lock:
            size = self._size(image)
            h, w = image.shape[:2]
            if abs(w / h - size[0] / size[1]) > 0.01:
                self._frame = None  # another camera than the map's: nothing to compare
                return
            grey = image if (w, h) == size else cv2.resize(image, size, interpolation=cv2.INTER_AREA)
            self._frame = (frame.t_ns, np.ascontiguousarray(grey, dtype=np.uint8))

    def recognize(self, *, lost: bool) -> SiteRecognition:
        """The newest view's answer; SitesError when there is no map or no frame yet."""
        with self._lock:
            if self._recognizer is None and self.config.map and store.exists(self.folder):
                self.map = store.load(self.folder)  # a map that appeared since start-up (learned meanwhile)
                self._recognizer = self._recognizer_for(self.map)
            if self._recognizer is None:
                raise SitesError(f"no site learned yet (map {self.folder})")
            if self._frame is None:
                raise SitesError("no camera frame of the map's size and aspect yet")
            t_ns, image = self._frame
            start = time.perf_counter()
            result = self._recognizer.recognize(image)
            ms = (time.perf_counter() - start) * 1e3
            policy = AdaptPolicy(max_references=self.config.max_references)
            if (self.config.max_references > 1 and self.config.map
                    and (self._adapting is None or not self._adapting.is_alive())
                    and wanted(self.map, result, image, policy)):
                self._adapting = threading.Thread(target=self._adapt, args=(self.map, result, image, t_ns, policy),
                                                  name="sites-adapt", daemon=True)
                self._adapting.start()
        return SiteRecognition(t=t_ns, site=result.site, scores=result.scores, method=self.config.method,
                               ms=ms, reason=result.reason, lost=lost)

    def newest_site(self) -> str:
        """The site the newest view shows (the start of a goto-site); SitesError when none or unsure."""
        msg = self.recognize(lost=False)
        if msg.site is None:
            raise SitesError(f"not at a known site ({msg.reason or 'no site'}): goto-site starts at one")
        return msg.site

    def route_to(self, goal: str, now: float, params: RouteParams) -> SiteRoute:
        """A route from the site the newest view shows to ``goal``, begun at ``now`` (monotonic s);
        SitesError when there is no view, no such site or no route."""
        return SiteRoute(self.sites_map, self.newest_site(), goal, now, params)

    def feed_route(self, route: SiteRoute, now: float, now_ns: int, camera: UpwardCamera, ceiling_height: float,
                   odometry: Pose2) -> PoseSite | None:
        """Give ``route`` (at ``now``, monotonic s; ``now_ns`` the wall clock then) the newest view taken
        after the robot stood still, when it wants one, with its recognition and homing; the robot's
        pose in G from the site when this view homed it (else None)."""
        after = route.wants_view(now)
        if after is None:
            return None
        after_ns = now_ns - int((now - after) * 1e9)
        homed = route.homed
        got = self.route_view(route.site, after_ns, camera, ceiling_height)
        if got is None:
            return None
        route.on_view(*got, odometry, now)
        h = route.homed
        if h is None or h is homed or h.in_global is None:
            return None
        p, o = h.in_global, h.offset
        return PoseSite(t=after_ns, site=h.site, x=p.x, y=p.y, theta=p.theta, offset=[o.x, o.y, o.theta])

    def record_tour(self, arrivals: list[float], now: float, now_ns: int, odometry: Pose2) -> Leg | None:
        """With ``sites.record``: each tour stop the robot arrived at (``arrivals``, monotonic s) gets
        the strict rule's site of the first view taken there; a leg from the last stop's site is
        added to the map (robot.sites.topology.record_leg) and written to its folder, and returned."""
        if self.tour is None:
            return None
        if arrivals:
            self._tour_after = now_ns - int((now - arrivals[-1]) * 1e9)
        with self._lock:
            if self._tour_after is None or self._recognizer is None or self._frame is None \
                    or self._frame[0] < self._tour_after:
                return None
            image, recognizer = self._frame[1], self._recognizer
        self._tour_after = None
        leg = self.tour.at_stop(recognizer.recognize(image).site, odometry)
        if leg is None:
            return None
        with self._lock:
            self.map = record_leg(self.map, leg.src, leg.dst, "go-towards", leg.params, leg.distance_m)
            store.save(self.folder, self.map)
        return leg

    def route_view(self, site: str, after_ns: int, camera: UpwardCamera, ceiling_height: float
                   ) -> tuple[Recognition, Offset | None] | None:
        """For a goto-site standing at ``site``: the strict rule's answer for the newest view and the
        homing estimate there (``robot.sites.homing``), once a view taken at or after ``after_ns``
        has come (None before). ``camera``: the robot's, scaled here to the map's size."""
        with self._lock:
            if self._recognizer is None or self._frame is None or self._frame[0] < after_ns:
                return None
            _, image = self._frame
            recognizer = self._recognizer
            h, w = image.shape[:2]
        if (camera.info.width, camera.info.height) != (w, h):
            camera = UpwardCamera(camera.info.scaled(w, h), h_cam=camera.h_cam)
        result = recognizer.recognize(image)
        score = next((d for d in result.details if d.name == site), None)
        offset = None if score is None else site_offset(recognizer, image, site, camera, ceiling_height=ceiling_height,
                                                        score=score)
        return result, offset

    @property
    def sites_map(self) -> SitesMap:
        with self._lock:
            return self.map

    def close(self, timeout_s: float = 5.0) -> None:
        """Wait (at most ``timeout_s``) for a reference being learned: a thread still inside OpenCV
        when the interpreter exits can abort the process ("terminate called without an active
        exception", seen once in 6 shutdowns of `swarm up`)."""
        with self._lock:
            adapting = self._adapting
        if adapting is not None and adapting.is_alive():
            adapting.join(timeout_s)

    def _adapt(self, base: SitesMap, result: Recognition, image: U8Image, t_ns: int, policy: AdaptPolicy) -> None:
        """One more reference of the recognised site when it was confident and the lighting differs
        (robot.sites.adapt), learned in its own thread (a second or so: the daemon's loop does not
        wait); skipped if the map changed meanwhile."""
        w = image.shape[1]
        try:
            learned = adapt(base, result, image, policy,
                            shift=self._shift(w), threshold=self.config.threshold, camera=self.camera_name,
                            source=f"frame {t_ns}")
        except SitesError:  # no usable template in this view: the site keeps the references it has
            return
        if learned is None:
            return
        recognizer = self._recognizer_for(learned.map)
        with self._lock:
            if self.map is not base:
                return
            store.save(self.folder, learned.map)
            self.map, self._recognizer = learned.map, recognizer

    def learn(self, name: str, *, force: bool = False, add: bool = False) -> SiteLearned:
        """Store the newest view as site ``name``'s reference (written to the map's folder).

        The templates are chosen outside the lock (a fraction of a second), so the daemon's loop
        never waits for a learning."""
        check_name(name)
        if not self.config.map:
            raise SitesError("no sites map configured (sites.map=DIR)")
        with self._lock:
            frame, base = self._frame, self.map
        if frame is None:
            raise SitesError("no camera frame yet")
        t_ns, image = frame
        w = image.shape[1]
        mode: Literal["new", "force", "add"] = "force" if force else "add" if add else "new"
        k = self.config.size or scaled_default(DEFAULT_SIZE, w)
        result = learn(base, name, image, n=self.config.templates, k=k,
                       shift=self._shift(w), threshold=self.config.threshold, mode=mode, camera=self.camera_name,
                       source=f"frame {t_ns}")
        recognizer = self._recognizer_for(result.map)
        with self._lock:
            if self.map is not base:
                raise SitesError("the map changed while learning (another learn request): try again")
            store.save(self.folder, result.map)
            self.map, self._recognizer = result.map, recognizer
        return SiteLearned(t=t_ns, site=name, templates=[t.as_list() for t in result.templates],
                           references=len(result.map.sites[name].references), rechosen=list(result.rechosen))
