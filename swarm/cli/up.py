"""``swarm up``: start and supervise daemons, each its own process.

    swarm up FILE --host NAME     what a deployment file puts on host NAME: its routers, the sim, navigators,
                                  observers and robots, each with the zenoh config `swarm deploy render` writes
    swarm up                      the simulated demo, all on this machine

With a deployment file: the rendered configs are in LOG_DIR/config, a log per daemon in LOG_DIR, and
a daemon that exits is restarted with backoff (a crash loop is reported and left down). Without one,
it starts a zenoh router, the simulator, a navigator, the observer (LED tracking on the sim's
overhead camera) and N robots that wander near the beacon, but one (the explorer) that tours
sites beyond the beacon's area, where it recognizes the place from the ceiling instead (a sites map of
the sim's eight sites is learned from the sim's own renders at start-up, docs/sites.md);
prints how to look at them, and on Ctrl-C or SIGTERM stops them all cleanly (exit 0).
Each daemon's log is in the log directory printed at start.
"""

from __future__ import annotations

import argparse
import contextlib
import multiprocessing
import os
import socket
import sys
import tempfile
import threading
import time
from pathlib import Path

import yaml

from navigator.config import MotionConfig, NavigatorConfig, ProjectorConfig
from observer.blink_codes import dump_blink_codes, generate_blink_codes
from observer.homography import save_homography
from observer.web.auth import ensure_token_file
from swarm.cli import up_experiment
from swarm.cli.supervision import report_on_zenoh, shut_down, supervise
from swarm.cli.up_deployment import run_deployment
from swarm.core.camera import dump_camera_info
from swarm.core.config import layer_config, to_dict
from swarm.core.errors import ConfigError, SupervisionError
from swarm.core.geometry import Pose2
from swarm.core.runtime import host_name
from swarm.core.session import DEFAULT_ENDPOINT, ZenohOptions
from swarm.core.supervisor import ChildSpec, Supervisor
from swarm.recording.experiments import EXPERIMENTS
from swarm.sim.ceilings import SPOTS
from swarm.sim.config import SimConfig
from swarm.sim.demo_sites import learn_demo_sites
from swarm.sim.overhead_camera import sim_overhead_camera
from swarm.sim.profiles import layer_sim_config


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("deployment", nargs="?", metavar="DEPLOY.yaml",
                   help="a deployment file (docs/deployment.md): start what it puts on --host; "
                        "without one, the simulated demo")
    p.add_argument("--host", metavar="NAME", help="with a deployment file: which of its hosts this machine is")
    p.add_argument("--robots", type=int, default=4, metavar="N", help="number of simulated robots (default: 4)")
    p.add_argument("--listen", default=DEFAULT_ENDPOINT, metavar="ENDPOINT",
                   help=f"the router's endpoint; every daemon connects there (default: {DEFAULT_ENDPOINT})")
    p.add_argument("--prefix", default="swarm", help="key prefix (default: swarm)")
    p.add_argument("--seed", type=int, default=0, help="seed of the simulated world (default: 0)")
    p.add_argument("--profile", choices=["realistic", "ideal"], default="realistic",
                   help="the simulated world: realistic (default: LEDs on their own clocks, dropped frames, lens "
                        "distortion, JPEG, moving glare...) or ideal (all of that off, for debugging)")
    p.add_argument("--log-dir", type=Path, help="where each daemon's log goes (default: a new temporary folder)")
    p.add_argument("--quiet", action="store_true", help="do not echo the daemons' output to the console")
    p.add_argument("--restart", choices=["on-failure", "always", "never"], default="on-failure",
                   help="restart policy for daemons that exit (default: on-failure)")
    p.add_argument("--sim-arg", action="append", default=[], metavar="KEY=VALUE",
                   help="config override passed to the simulator, repeatable (e.g. camera_hz=5)")
    p.add_argument("--robot-arg", action="append", default=[], metavar="KEY=VALUE",
                   help="config override passed to every robot, repeatable (e.g. behaviour=idle)")
    p.add_argument("--motors", choices=["serial", "zenoh"], default="serial",
                   help="serial (default): each robot drives its simulated motor controller through the serial "
                        "protocol on socket://127.0.0.1:PORT, as a real robot would; zenoh: sim/wheels keys")
    p.add_argument("--http", default="127.0.0.1:8080", metavar="HOST:PORT",
                   help="the observer's live web page (default: 127.0.0.1:8080; 'off' for none)")
    p.add_argument("--explorer", metavar="ID",
                   help="the robot that tours sites beyond the beacon's area (s1, s7, back to the beacon) and "
                        "publishes robot/ID/site there (default: r2, r1 alone; 'none' for none)")
    p.add_argument("--navigator-plan", type=Path, metavar="PLAN.yaml", action="append", default=[],
                   help="make the navigator mobile: a body in the sim that projects the beacon above itself and "
                        "relocates along the plan (keys of the navigator's motion.*: 'plan: [[X, Y, PHI, DWELL], ...]' "
                        "beacon poses in G and seconds at each; loop, notice, settle, speed, fix); repeat it for "
                        f"more navigators (n2, n3: beacons b2, b3 of other shapes, at most {len(BEACON_SHAPES)}); "
                        "docs/navigator.md")
    p.add_argument("--navigator-arg", action="append", default=[], metavar="KEY=VALUE",
                   help="config override passed to every navigator, repeatable (e.g. adaptive.far=0.9)")
    p.add_argument("--experiment", choices=tuple(EXPERIMENTS), metavar="NAME",
                   help="run one of the source paper's experiments (" + ", ".join(EXPERIMENTS) + "), record it "
                        "(--record) and stop; then `swarm eval` it")
    p.add_argument("--record", metavar="RUN.mcap",
                   help="with --experiment: where the run goes (default: NAME.mcap in the log folder)")
    p.add_argument("--no-observer", action="store_true",
                   help="do not start the observer (and do not render the sim's overhead camera)")


def tcp_address(endpoint: str) -> tuple[str, int]:
    proto, _, rest = endpoint.partition("/")
    host, _, port = rest.rpartition(":")
    if proto != "tcp" or not host or not port.isdigit():
        raise ConfigError(f"--listen {endpoint!r}: swarm up needs a tcp/HOST:PORT endpoint")
    return host.strip("[]"), int(port)


def observer_files(log_dir: Path, robots: int, profile: str = "realistic",
                   sim_args: list[str] | None = None) -> tuple[Path, Path, Path]:
    """The keys file (LED blink codes) of the simulated robots, the overhead camera's H_IW (on
    undistorted pixels) and its camera file (camera_info YAML: K and the lens' distortion), written
    for the sim and the observer to share (what a lab would calibrate with `swarm calibrate camera` and
    `swarm observer calibrate`): keys.yaml, homography.yaml, overhead_camera.yaml."""

    config = layer_sim_config(flags={"profile": profile}, overrides=sim_args or [])
    keys_path, h_path, cam_path = log_dir / "keys.yaml", log_dir / "homography.yaml", log_dir / "overhead_camera.yaml"
    keys_path.write_text(dump_blink_codes(generate_blink_codes(robots)))
    camera = sim_overhead_camera(config)
    save_homography(h_path, camera.H_image_to_world)
    cam_path.write_text(dump_camera_info(camera.camera_info(f"sim overhead ({config.profile})")))
    return keys_path, h_path, cam_path


def free_ports(n: int) -> list[int]:
    """``n`` distinct free loopback TCP ports (held open together while chosen)."""
    socks = []
    try:
        for _ in range(n):
            s = socket.socket()
            s.bind(("127.0.0.1", 0))
            socks.append(s)
        return [int(s.getsockname()[1]) for s in socks]
    finally:
        for s in socks:
            s.close()


EXPLORER_STOPS = ("s1", "s7")  # sites the explorer self-positions at, then back at the beacon
EXPLORER_DWELL = 10.0  # s at each stop


def explorer_id(args: argparse.Namespace) -> str | None:
    if args.explorer == "none" or (args.explorer is None and args.navigator_plan):
        return None  # its tour is in B, which a mobile navigator moves: no explorer unless asked for
    if args.explorer is not None:
        return str(args.explorer)
    return "r2" if args.robots >= 2 else "r1"


def learn_demo_sites_niced(folder: Path, seed: int) -> None:
    """The demo's sites map (``swarm.sim.demo_sites``: cached, else learned) at a lower CPU priority
    (a spawned process's target); a failure is one line on stderr: the robots then know no site."""
    with contextlib.suppress(OSError):
        os.nice(5)  # below the daemons, but not so far that a busy machine starves it for minutes
    try:
        learn_demo_sites(folder, seed)
    except Exception as exc:
        print(f"swarm up: warning: could not learn the demo's sites map: {exc}", file=sys.stderr, flush=True)


def explorer_overrides() -> list[str]:
    """The explorer's config: a tour of sites beyond the beacon's area (driven on odometry where the
    beacon is out of view, so its own behaviour does not stop for a lost fix) and back."""

    beacon_in_world = Pose2(*SimConfig().beacon.pose)
    stops = []
    for name in EXPLORER_STOPS:
        p = beacon_in_world.inverse().compose(SPOTS[name])
        stops.append(f"[{p.x:.4f},{p.y:.4f},{p.theta:.4f}]")
    stops.append("[0,0,0]")  # and back at the beacon, localized again
    return ["behaviour=tour", f"tour.stops=[{','.join(stops)}]", f"tour.dwell={EXPLORER_DWELL}", "goto.speed=0.12",
            "localization.lost_after=300", "sites.record=true"]  # its tour records the map's edges


# the beacons of swarm up's navigators n1, n2, n3 (a, b, r): told apart by their shape (the base
# against the legs, which a change of size keeps), docs/navigator.md "Several beacons"
BEACON_SHAPES = ((0.45, 0.30, 0.04), (0.45, 0.20, 0.04), (0.45, 0.40, 0.04))


def navigator_plans(paths: list[Path], log_dir: Path) -> tuple[list[Path], list[str]]:
    """Each mobile navigator's config (LOG_DIR/navigator-nI.yaml) from its plan file, and the sim's
    overrides that put the bodies at their plans' first stops; ConfigError for a plan that cannot be driven."""
    if len(paths) > len(BEACON_SHAPES):
        raise ConfigError(f"--navigator-plan: at most {len(BEACON_SHAPES)} navigators, got {len(paths)}")
    files, starts = [], []
    for i, path in enumerate(paths, start=1):
        motion = layer_config(MotionConfig(kind="sim", seed=i), file=path)
        if motion.kind != "sim" or len(motion.plan) < 1:
            raise ConfigError(f"{path}: a plan needs kind sim (the default) and at least one stop under 'plan'")
        x, y, phi, _ = motion.plan[0]
        a, b, r = BEACON_SHAPES[i - 1]
        config = NavigatorConfig(id=f"n{i}", beacon_id=f"b{i}", a=a, b=b, r=r, beacon_pose=(x, y, phi), motion=motion,
                                 projector=ProjectorConfig(output="sim"))
        out = log_dir / f"navigator-n{i}.yaml"
        out.write_text(yaml.safe_dump(to_dict(config), sort_keys=False))
        files.append(out)
        starts.append(f"[{x},{y},{phi}]")
    ids = ",".join(f"n{i}" for i in range(1, len(paths) + 1))
    # the starts before the navigators: each override is validated as it comes
    return files, [f"navigator_starts=[{','.join(starts[1:])}]", f"navigators=[{ids}]", f"beacon.pose={starts[0]}"]


def page_token_file(log_dir: Path) -> Path:
    """Where the demo page's login token is kept (made by ``swarm up``, mode 0600)."""
    return log_dir / "page.token"


def specs(args: argparse.Namespace, log_dir: Path) -> list[ChildSpec]:
    base = [sys.executable, "-m", "swarm"]
    zargs = ["--connect", args.listen, "--prefix", args.prefix]
    out = [ChildSpec("router", [*base, "router", "--listen", args.listen, "--prefix", args.prefix], is_router=True)]
    if args.no_observer:
        sim_extra = ["overhead.enabled=false"]
    else:
        # the observer's camera file (overhead_camera.yaml: the lens, H being on undistorted pixels)
        keys_path, h_path, camera_path = observer_files(log_dir, args.robots, args.profile, args.sim_arg)
        sim_extra = [f"overhead.keys_file={keys_path}"]
    sim_extra.append("scene.fixtures=true")
    nav_files: list[Path] = []
    if args.navigator_plan:
        nav_files, sim_nav = navigator_plans(args.navigator_plan, log_dir)
        sim_extra += sim_nav
    ports = free_ports(args.robots) if args.motors == "serial" else []
    if ports:
        sim_extra.append(f"motor_ports=[{','.join(map(str, ports))}]")
    out.append(ChildSpec("sim", [*base, "sim", "--robots", str(args.robots), "--seed", str(args.seed),
                                 "--profile", args.profile, *zargs, *sim_extra, *args.sim_arg], stop_wave=1))
    if not nav_files:
        out.append(ChildSpec("navigator n1", [*base, "navigator", "--id", "n1", *zargs, *args.navigator_arg]))
    for i, nav_file in enumerate(nav_files, start=1):
        out.append(ChildSpec(f"navigator n{i}", [*base, "navigator", "--id", f"n{i}", "--config", str(nav_file),
                                                 *zargs, *args.navigator_arg]))
    if not args.no_observer:
        # the demo's page commands robots, so it has a login (on loopback too): the token in the logs folder
        http = [] if args.http == "off" else ["--http", args.http, "--http-commands", "--http-token-file",
                                              str(page_token_file(log_dir))]
        out.append(ChildSpec("observer o1", [*base, "observer", "run", "--id", "o1", "--keys", str(keys_path),
                                             "--homography", str(h_path), "--camera-file", str(camera_path),
                                             *http, *zargs]))
    explorer = explorer_id(args)
    for i in range(1, args.robots + 1):
        motors = ["--motors", f"socket://127.0.0.1:{ports[i - 1]}"] if ports else []
        explore = explorer_overrides() if f"r{i}" == explorer else []
        out.append(ChildSpec(f"robot r{i}", [*base, "robot", "--id", f"r{i}", *zargs, *motors,
                                              f"seed={args.seed}", f"sites.map={log_dir / 'sites'}", *explore,
                                              *args.robot_arg]))
    return out


def wait_for_port(host: str, port: int, timeout: float, sup: Supervisor) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if not sup.running("router"):
            sup.poll()
            log = sup.children[0].log_path
            tail = log.read_text().strip().splitlines()[-1:] if log.exists() else []
            raise SupervisionError(f"the router exited at start: {tail[0] if tail else '(no output)'}")
        try:
            with socket.create_connection((host, port), timeout=0.2):
                return
        except OSError:
            time.sleep(0.05)
    raise SupervisionError(f"the router did not listen on {host}:{port} within {timeout:.0f} s")


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    if args.deployment is not None:
        if not args.host:
            raise ConfigError("swarm up FILE needs --host NAME (one of the file's hosts)")
        run_deployment(args, stop)
        return
    if args.host:
        raise ConfigError("--host goes with a deployment file: swarm up FILE --host NAME")
    if not 1 <= args.robots <= 64:
        raise ConfigError(f"--robots must be between 1 and 64, got {args.robots}")
    host, port = tcp_address(args.listen)
    log_dir = args.log_dir or Path(tempfile.mkdtemp(prefix=time.strftime("swarm-up-%Y%m%d-%H%M%S-")))
    log_dir.mkdir(parents=True, exist_ok=True)
    if args.experiment:
        up_experiment.set_up(args, log_dir)
    if args.http != "off" and not args.no_observer:
        ensure_token_file(page_token_file(log_dir))  # before the observer starts: one token, made once
    host_id = host_name()
    sup = Supervisor(specs(args, log_dir), log_dir=log_dir, restart=args.restart,
                     console=None if args.quiet else sys.stdout, host=host_id)

    # the demo's sites map comes from the cache, or is learned (about 6 s of a core) in a process of its own
    # the daemons start meanwhile, and the robots take the map when it is there
    learning = multiprocessing.get_context("spawn").Process(target=learn_demo_sites_niced,
                                                           args=(log_dir / "sites", args.seed), daemon=True)
    learning.start()
    sup.start(sup.children[0])
    reporter = None
    try:
        wait_for_port(host, port, 15.0, sup)
        for child in sup.children[1:]:
            sup.start(child)  # robots take the sites map when it is ready (at once when cached)
        reporter = report_on_zenoh(sup, ZenohOptions(connect=(args.listen,), prefix=args.prefix), host_id)
        zflags = f"--connect {args.listen}" + (f" --prefix {args.prefix}" if args.prefix != "swarm" else "")
        p = args.prefix
        # the link logs the browser in: the token after '#' never leaves it (the login page posts it)
        page = ("(off)" if args.http == "off" or args.no_observer else
                f"http://{args.http}/login#{ensure_token_file(page_token_file(log_dir))}   (the link logs you in)")
        names = ", ".join(c.spec.name for c in sup.children)
        print(f"""swarm up: {len(sup.children)} daemons running ({names})
  logs:   {log_dir}
  look:   swarm ls {zflags}
          swarm get {p}/state {zflags}
          swarm echo '{p}/robot/*/pose/global' {zflags}
          swarm send r1 stop {zflags}
  sites:  swarm echo '{p}/robot/*/site' {zflags}     ({explorer_id(args) or 'no robot'} explores beyond the beacon)
          swarm get '{p}/sim/lighting?set=C3' {zflags}     (C1..C5: the paper's lighting; C6..C8 beyond)
          swarm get '{p}/robot/r1/site/learn?name=here' {zflags}
  page:   {page}
  zenoh:  zenoh --mode client --connect {args.listen} --cfg 'scouting/multicast/enabled:false' \\
                get --decoder json -s '{p}/state?format=json'
  stop:   Ctrl-C""", flush=True)
        if args.experiment:
            up_experiment.start(args, log_dir, stop)
        supervise(sup, reporter, stop)
    finally:
        if learning.is_alive():
            learning.terminate()
        shut_down(sup, reporter, log_dir)
