"""``./lgrhp COMMAND``: see ``./lgrhp --help``."""
from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from pathlib import Path

from lgrhp_core.methods import LGRHP, PLANNER_METHODS
from lgrhp_core.terrain_gen import FAMILIES
from lgrhp_ros.env import DomainIdInUse, DomainIdLease
from lgrhp_ros.launch import launch, new_run_name, repo_root, ros_arg_list, ros_args

#: the largest domain id ./lgrhp run takes from the user: ROS 2's safe range on Linux is 0-101
#: (higher ids' DDS ports reach into the kernel's ephemeral port range)
MAX_USER_DOMAIN_ID = 101


def graph_nodes(args: argparse.Namespace, name: str, bag_dir: Path) -> tuple[dict[str, str], int]:
    """The graph's node command lines ({name: command}) and the number of cycles to walk."""
    from lgrhp_core.terrain import Terrain
    from lgrhp_core.terrain_gen import generate_terrain

    if args.terrain:
        terrain_path = Path(args.terrain).resolve()
        terrain = Terrain.load(terrain_path)  # a bad file fails here, with the fault named
        source = {"terrain_file": str(terrain_path)}
    else:
        terrain = generate_terrain(args.family, args.seed)
        source = {"family": args.family, "seed": args.seed}
    cycles = min(args.cycles, terrain.episode_steps) if args.cycles > 0 else terrain.episode_steps
    sim_time = {"use_sim_time": "true"}  # every node on the simulator's /clock
    planner = {"method": args.method, "prediction_steps": args.prediction_steps, "online": "true",
               "loop": "open" if args.no_sim else "closed", "sim_mode": args.sim_mode,
               "max_cycles": cycles, "exit_when_done": "true" if args.no_sim else "false", "wait_for_subscribers_s": 10.0}
    if not args.no_sim:
        planner.update(sim_time)
    nodes = {
        "recorder": f"lgrhp-recorder {ros_args({'output_dir': bag_dir.resolve(), 'bag_name': name})}",
        "terrain": f"lgrhp-terrain {ros_args({**source, **({} if args.no_sim else sim_time)})}",
        "planner": f"lgrhp-planner {ros_args(planner)}",
    }
    if args.method == LGRHP:
        nodes["oracle"] = f"lgrhp-oracle {ros_args({} if args.no_sim else sim_time)}"
    if not args.no_sim:
        sim = {"mode": args.sim_mode, "wait_for_recorder_s": 20.0}
        if args.push_at is not None:
            sim.update({"push_start_s": args.push_at, "push_duration_s": args.push_duration,
                        "push_force_n": "[" + ",".join(f"{float(f)}" for f in args.push_force) + "]"})
        nodes["sim"] = f"lgrhp-sim {ros_args(sim)}"
        nodes["controller"] = f"lgrhp-controller {ros_args({'mode': args.sim_mode, 'expected_cycles': cycles})}"
        view_port = args.view_port if getattr(args, "view", False) else 0
        nodes["scene"] = f"lgrhp-scene {ros_args({**sim_time, 'view_port': view_port})}"
    return nodes, cycles


def run_verdict(args: argparse.Namespace, bag: Path, cycles: int, launcher_code: int,
                run_dir: Path | None = None, outcome: dict | None = None) -> list[str]:
    """Why the run failed (empty: it succeeded): a node failed, the robot fell (the recorded
    tracking, or the controller's log in ``run_dir``), the episode did not walk (or, with
    --no-sim, plan) every step (not asked of a run that --duration stopped). ``outcome``: the
    bag's :func:`lgrhp_offline.analysis.run_outcome` if already read."""
    from lgrhp_bags.reader import BagError
    from lgrhp_core.cycle import FAILED
    from lgrhp_offline.analysis import run_outcome

    problems = []
    if launcher_code != 0:
        problems.append(f"the graph stopped with exit status {launcher_code} (a node failed or was stopped: see above)")
    if not bag.exists():
        return problems + ["no bag was recorded"]
    try:
        outcome = outcome or run_outcome(bag, run_dir, closed_loop=not args.no_sim)
    except BagError as exc:
        return problems + [f"the bag cannot be read: {exc}"]
    if args.no_sim:
        reports = outcome["reports"]
        failed = [r for r in reports if r.status == FAILED]
        if failed:
            problems.append(f"the episode failed: cycle {failed[0].cycle}: {failed[0].message}")
        elif len(reports) < cycles and getattr(args, "duration", None) is None:
            problems.append(f"the episode planned {len(reports)} of {cycles} cycles")
        return problems
    summary = outcome["tracking"]
    if summary["fell"]:
        problems.append("the robot fell")
    if summary["steps_walked"] < cycles and getattr(args, "duration", None) is None:
        problems.append(f"the episode failed: walked {summary['steps_walked']} of {cycles} steps")
    return problems


class Progress:
    """Prints the run as it happens: one line per planned cycle (the planner's) and the steps
    walked (the controller's step starts), read from the nodes' logs."""

    CYCLE = re.compile(r"\]: (cycle \d+: \w+ .*)$")
    STEP = re.compile(r"\]: t = ([0-9.]+) s: (EXECUTING|FALLBACK|STANDING)(?: cycle (\d+))?(.*)$")

    def __init__(self, logs: Path, cycles: int) -> None:
        self.logs, self.cycles, self.offsets, self.walked = logs, cycles, {}, 0

    def _new_lines(self, name: str) -> list[str]:
        path = self.logs / f"{name}.log"
        if not path.exists():
            return []
        with path.open("rb") as f:
            f.seek(self.offsets.get(name, 0))
            data = f.read()
        complete = data[: data.rfind(b"\n") + 1]
        self.offsets[name] = self.offsets.get(name, 0) + len(complete)
        return complete.decode(errors="replace").splitlines()

    def __call__(self) -> None:
        for line in self._new_lines("planner"):
            if m := self.CYCLE.search(line):
                print(f"  planner: {m.group(1)}", flush=True)
        for line in self._new_lines("controller"):
            if (m := self.STEP.search(line)) and m.group(2) == "EXECUTING":
                self.walked += 1
                print(f"  robot: step {self.walked} of {self.cycles} starts at t = {float(m.group(1)):.2f} s", flush=True)
            elif m and m.group(2) == "FALLBACK":
                print(f"  robot: FALLBACK at t = {float(m.group(1)):.2f} s{m.group(4)}", flush=True)


def port_is_free(port: int) -> bool:
    """Whether a TCP port on 127.0.0.1 can be listened on."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def cmd_run(args: argparse.Namespace) -> int:
    from lgrhp_bags.reader import BagError, bag_info
    from lgrhp_core.terrain import TerrainError
    from lgrhp_offline.analysis import format_loop, format_node_cpu, format_tracking, node_cpu_times, report_summary, run_outcome

    root = repo_root()
    name = args.name or new_run_name()
    bag_dir = (root / "bags" / "runs") if args.output_dir is None else Path(args.output_dir)
    run_dir = Path(args.run_dir) if args.run_dir else root / "build" / "runs" / name
    if (bag_dir / name).exists() and any((bag_dir / name).iterdir()):
        print(f"lgrhp run: the bag {bag_dir / name} exists already (choose another --name, or remove it)", file=sys.stderr)
        return 2
    if args.view and not args.no_sim and not port_is_free(args.view_port):
        print(f"lgrhp run: the live view's port {args.view_port} is in use (another run with --view, or a Foxglove "
              "bridge?): choose another with --view-port", file=sys.stderr)
        return 2
    if args.method == LGRHP:
        from lgrhp_oracle.model import checkpoint_for_terrain

        checkpoint = checkpoint_for_terrain(args.family)
        if not checkpoint.exists():
            print(f"lgrhp run: no oracle checkpoint {checkpoint} (./lgrhp train)", file=sys.stderr)
            return 2
    if args.domain_id is not None and not 0 <= args.domain_id <= MAX_USER_DOMAIN_ID:
        print(f"lgrhp run: --domain-id {args.domain_id} is outside 0-{MAX_USER_DOMAIN_ID} (the ids whose DDS ports "
              "stay clear of Linux's ephemeral ports)", file=sys.stderr)
        return 2
    try:
        nodes, cycles = graph_nodes(args, name, bag_dir)
    except (TerrainError, ValueError, OSError) as exc:
        print(f"lgrhp run: {exc}", file=sys.stderr)
        return 2
    try:
        lease = DomainIdLease(args.domain_id)
    except DomainIdInUse as exc:
        print(f"lgrhp run: {exc}", file=sys.stderr)
        return 2
    with lease:
        print(f"lgrhp run: ROS domain id {lease.domain_id} (ROS_DOMAIN_ID={lease.domain_id}, discovery on loopback "
              f"only: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST)", flush=True)
        print(f"lgrhp run: {', '.join(nodes)}; method {args.method}; {cycles} cycles; logs in {run_dir / 'logs'}",
              flush=True)
        result = launch(nodes, run_dir, duration_s=args.duration, on_poll=Progress(run_dir / "logs", cycles),
                        lease=lease)
    bag = bag_dir / name
    print()
    outcome = None  # the bag read once, for the summary, the verdict and the JSON
    if bag.exists():
        try:
            print(bag_info(bag).format())
            print()
            outcome = run_outcome(bag, run_dir, closed_loop=not args.no_sim)  # the controller's fall verdict
            print(report_summary(outcome["reports"]))
            if outcome["loop"] is not None:
                print(format_loop(outcome["loop"]))
            print(format_tracking(outcome["tracking"]))
            print(format_node_cpu(node_cpu_times(run_dir / "logs"), outcome["tracking"].get("sim_time_s")))
        except BagError as exc:
            print(f"lgrhp run: the bag cannot be read: {exc}", file=sys.stderr)
    problems = run_verdict(args, bag, cycles, result.returncode, run_dir, outcome)
    print(f"\nrun {'succeeded' if not problems else 'FAILED: ' + '; '.join(problems)}; bag: {bag}")
    status = 0 if not problems else (result.returncode or 1)
    if args.summary_json:
        from lgrhp_cli.summary import run_summary, write_summary

        write_summary(args.summary_json,
                      run_summary(args, bag, run_dir, result.domain_id, cycles, problems, status, outcome))
        print(f"summary: {args.summary_json}")
    return status


#: pytest-xdist workers of the whole suite by default (LGRHP_TEST_WORKERS=N for another count):
#: two, one per core, took the suite from 721 s to ~370 s; three made synchronized graphs miss
#: deadlines on two cores
TEST_WORKERS = 2
#: pytest's exit status when a selection holds no test
NO_TESTS_COLLECTED = 5


def cmd_test(args: argparse.Namespace) -> int:
    """The lint (ruff, configured in ruff.toml), then pytest (LGRHP_TEST_WORKERS workers); fails when
    either fails. With pytest arguments (a subset of the tests) the lint is skipped and pytest
    runs in this process (add ``-n 2`` for workers)."""
    root = repo_root()
    lint = 0
    if not args.pytest_args:
        lint = subprocess.call([str(Path(sys.prefix) / "bin" / "ruff"), "check", "--no-cache", "."], cwd=root)
        print(f"lint (ruff): {'passed' if lint == 0 else 'FAILED'}", flush=True)
    # -P: do not put the repository root on sys.path, where the package folders (e.g.
    # lgrhp_core/) would shadow the installed packages as namespace packages
    base = [sys.executable, "-P", "-m", "pytest", "-c", str(root / "pytest.ini"), "--rootdir", str(root)]
    if args.pytest_args:
        return subprocess.call([*base, *args.pytest_args], cwd=root) or lint
    # the whole suite on TEST_WORKERS pytest-xdist workers (work stealing: a worker that is done
    # takes pending tests from the other, not the slow tail last)
    # Then the tests marked "alone" (a deadline's precision in wall time), with the machine to
    # themselves.
    workers = int(os.environ.get("LGRHP_TEST_WORKERS") or TEST_WORKERS)
    parallel = ["-n", str(workers), "--dist", "worksteal"] if workers > 1 else []
    # --durations: the slowest tests, where the suite's time goes
    tests = subprocess.call([*base, *parallel, "--durations=15", "-m", "not alone"], cwd=root)
    # only the files that mark a test "alone" are collected again (collecting them all imports
    # every package's tests, seconds of the run)
    import configparser

    ini = configparser.ConfigParser()
    ini.read(root / "pytest.ini")
    test_files = [path for folder in ini["pytest"]["testpaths"].split() for path in sorted((root / folder).glob("test_*.py"))]
    alone_files = [str(path) for path in test_files if "pytest.mark.alone" in path.read_text()]
    alone = subprocess.call([*base, "-m", "alone", *alone_files], cwd=root) if alone_files else 0
    tests = tests or (0 if alone == NO_TESTS_COLLECTED else alone)
    if lint:
        print("lint (ruff) FAILED: see above (ruff check --fix fixes the import order)", flush=True)
    return tests or lint


def cmd_setup(args: argparse.Namespace) -> int:
    print(f"environment ready: {sys.prefix}")
    return 0


def cmd_bag(args: argparse.Namespace) -> int:
    from lgrhp_bags.reader import BagError, bag_info

    try:
        if args.bag_command == "info":
            info = bag_info(args.bag)
            print(info.format())
            return 0
        if args.bag_command == "play":
            return _bag_play(args)
        if args.bag_command == "report":
            from lgrhp_offline.analysis import bag_report

            out = Path(args.out) if args.out else Path(args.bag).with_name(Path(args.bag).name + "_report")
            print(bag_report(args.bag, out))
            print(f"\nwrote {out}/(report.md, com_tracking.png, steps_and_cycles.png, cop_per_step.png, friction_use.png)")
            return 0
        if args.bag_command == "render":
            return _bag_render(args)
        if args.bag_command == "replay":
            from lgrhp_offline.physics import replay

            result = replay(args.bag, args.until_s, args.from_s, args.every_s)
            if result.fell_at_s is not None:
                print(f"replay: the robot fell at t = {result.fell_at_s:.3f} s, in step {result.steps}")
                return 1
            print(f"replay: no fall up to t = {result.end_s:.3f} s ({result.steps} steps started)")
            return 0
    except BagError as exc:
        print(f"lgrhp bag: {exc}", file=sys.stderr)
        return 2
    return 2


def _bag_render(args: argparse.Namespace) -> int:
    from lgrhp_offline.render import RenderError, render

    bag = Path(args.bag)
    folder = bag.parent if bag.suffix == ".mcap" else bag
    out = Path(args.out) if args.out else folder.with_name(folder.name + ".mp4")
    try:
        r = render(bag, out, fps=args.fps, camera=args.camera, width=args.width, height=args.height,
                   sheet=Path(args.sheet) if args.sheet else None)
    except RenderError as exc:
        print(f"lgrhp bag render: {exc}", file=sys.stderr)
        return 2
    if r["truncated"]:
        print(f"TRUNCATED: {bag} was cut short ({r['truncated']}); rendered what its complete chunks hold")
    print(f"wrote {r['mp4']} ({r['frames']} frames, {r['simulated_s']:.1f} s simulated, rendered in {r['wall_s']:.1f} s: "
          f"{r['wall_s'] / max(r['simulated_s'], 1e-9):.2f} s per simulated second) and the contact sheet {r['sheet']}")
    return 0


def _bag_play(args: argparse.Namespace) -> int:
    """Runs the player node (lgrhp-bag-player) on loopback DDS in the chosen domain."""
    from lgrhp_ros.env import ros_environment

    domain = args.domain_id if args.domain_id is not None else int(os.environ.get("ROS_DOMAIN_ID", "0"))
    log_dir = Path(os.environ.get("ROS_LOG_DIR", repo_root() / "build" / "ros_logs"))
    params = {"bag": Path(args.bag).resolve(), "rate": float(args.rate), "start_delay_s": float(args.start_delay)}
    if args.topics:
        params["topics"] = "[" + ",".join(f"'{t}'" for t in args.topics) + "]"
    cmd = [str(Path(sys.prefix) / "bin" / "lgrhp-bag-player"), *ros_arg_list(params)]
    print(f"playing {args.bag} into ROS domain {domain}", flush=True)
    return subprocess.call(cmd, env=ros_environment(domain, log_dir))


BENCHMARKS = {
    "planner": "the TO's solve time against the budget, every method on the same ground-truth cycles, and solvers",
    "closed-loop": "the receding-horizon loop through real graph runs on held-out terrains (both modes, both methods)",
    "soak": "one graph, many episodes: memory and open descriptors of every node (--sim: with the simulator)",
    "sim": "the simulator's speed: a MuJoCo step, and the node against a trivial controller",
    "bags": "bag info and bag play on bags of 100 MB and 1 GB: time from the summary and by scanning, player memory",
    "oracle": "the oracle's inference time per cycle (features + network), median to p99, per family",
    "controller": "the controller's tick in one process, per contact mode, compiled against interpreted QP function",
    "messaging": "the simulator <-> controller messages alone between two processes: typed against the byte codec",
}
#: the module behind each benchmark (its main(argv))
BENCHMARK_MODULES = {"planner": "bench_planner", "closed-loop": "bench_closed_loop", "soak": "bench_soak",
                     "sim": "bench_sim", "bags": "bench_bags", "oracle": "bench_oracle",
                     "controller": "bench_controller", "messaging": "bench_messaging"}


def cmd_bench(args: argparse.Namespace) -> int:
    if args.what is None:
        print("usage: ./lgrhp bench NAME [options]; ./lgrhp bench NAME --help lists a benchmark's options\n")
        for name, what in BENCHMARKS.items():
            print(f"  {name:<12} {what}")
        print("\nEach writes its table under benchmarks/ and its section of docs/results.md.")
        return 0 if {"-h", "--help"} & set(args.bench_args) else 2
    if args.what not in BENCHMARK_MODULES:
        print(f"./lgrhp bench: unknown benchmark {args.what!r} (one of {', '.join(BENCHMARKS)})", file=sys.stderr)
        return 2
    import importlib

    return importlib.import_module(f"lgrhp_offline.{BENCHMARK_MODULES[args.what]}").main(args.bench_args)


def cmd_datagen(args: argparse.Namespace) -> int:
    from lgrhp_offline.datagen import main as datagen_main

    return datagen_main(args.datagen_args)


def cmd_train(args: argparse.Namespace) -> int:
    from lgrhp_offline.train import main as train_main

    return train_main(args.train_args)


def cmd_incremental(args: argparse.Namespace) -> int:
    from lgrhp_offline.incremental import main as incremental_main

    return incremental_main(args.incremental_args)


def cmd_evaluate(args: argparse.Namespace) -> int:
    from lgrhp_offline.evaluate import main as evaluate_main

    return evaluate_main(args.evaluate_args)


def cmd_binding(args: argparse.Namespace) -> int:
    from lgrhp_offline.binding import main as binding_main

    return binding_main(args.binding_args)


def cmd_frontier(args: argparse.Namespace) -> int:
    from lgrhp_offline.frontier import main as frontier_main

    return frontier_main(args.frontier_args)


def cmd_physics(args: argparse.Namespace) -> int:
    from lgrhp_offline.physics import main as physics_main

    return physics_main(args.physics_args)


def cmd_topic(args: argparse.Namespace) -> int:
    from lgrhp_cli.topic import main as topic_main

    return topic_main(args.topic_args)


def cmd_results(args: argparse.Namespace) -> int:
    from lgrhp_offline.results import main as results_main

    return results_main(args.results_args)


def cmd_polytopes(args: argparse.Namespace) -> int:
    import numpy as np

    from lgrhp_planner.kinematics import POLYTOPE_FILES, generate

    records = generate(args.samples, args.seed)
    for name, record in records.items():
        inset_cm = 100 * np.asarray(record["face_inset_m"])
        print(f"wrote {POLYTOPE_FILES[name].name} ({name}: {len(record['b'])} faces from {args.samples} samples, "
              f"faces {inset_cm.min():.1f}-{inset_cm.max():.1f} cm inside the cloud's extremes)")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="./lgrhp", description="LG-RHP: online multi-contact planning for Talos.")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run the node graph on a terrain, record a bag, print a summary")
    run.add_argument("--terrain", help="terrain JSON file (default: a generated one)")
    run.add_argument("--family", default="CS1", choices=FAMILIES, help="generated terrain family")
    run.add_argument("--seed", type=int, default=0, help="generated terrain seed")
    run.add_argument("--method", default=LGRHP, choices=PLANNER_METHODS, help="planner method")
    run.add_argument("--prediction-steps", type=int, default=1, help="baseline prediction horizon [steps]")
    run.add_argument("--cycles", type=int, default=10, help="steps to plan and walk (0 = every step of the terrain)")
    run.add_argument("--sim-mode", default="synchronized", choices=["synchronized", "realtime"], help="simulator mode")
    run.add_argument("--no-sim", action="store_true", help="plan only (no simulator or controller)")
    run.add_argument("--view", action="store_true",
                     help="serve the 3D scene live to Foxglove (ws://127.0.0.1:PORT, see --view-port)")
    run.add_argument("--view-port", type=int, default=8765, help="the live view's WebSocket port")
    run.add_argument("--duration", type=float, default=None,
                     help="[s] stop the graph after this long (default: when the walk is done)")
    run.add_argument("--push-at", type=float, default=None, help="[s] push the robot's base at this simulated time")
    run.add_argument("--push-force", type=float, nargs=3, default=[0.0, 150.0, 0.0], metavar=("FX", "FY", "FZ"),
                     help="[N] the push's force, world axes (default 0 150 0)")
    run.add_argument("--push-duration", type=float, default=0.1, help="[s] how long the push lasts (default 0.1)")
    run.add_argument("--name", help="run (and bag) name; default run_<UTC time>")
    run.add_argument("--output-dir", help="where bags go (default bags/runs/)")
    run.add_argument("--run-dir", help="where logs go (default build/runs/NAME)")
    run.add_argument("--domain-id", type=int,
                     help=f"the run's ROS domain id, 0-{MAX_USER_DOMAIN_ID} (default: a free one, leased for the run)")
    run.add_argument("--summary-json", help="also write the summary to this JSON file (lgrhp_cli/summary.py: schema)")
    run.set_defaults(func=cmd_run)

    test = sub.add_parser("test", help="run the test suite (pytest; extra arguments go to pytest)", add_help=False)
    test.set_defaults(func=cmd_test, pytest_args=[])

    setup = sub.add_parser("setup", help="set up the environment only")
    setup.set_defaults(func=cmd_setup)

    bag = sub.add_parser("bag", help="inspect and replay bags")
    bag_sub = bag.add_subparsers(dest="bag_command", required=True)
    info = bag_sub.add_parser("info", help="topics, types, counts, duration; says if truncated")
    info.add_argument("bag", help="bag folder or .mcap file")
    report = bag_sub.add_parser("report", help="paper-style tables and plots of a recorded run")
    report.add_argument("bag", help="bag folder or .mcap file")
    report.add_argument("--out", help="output folder (default: <bag>_report next to the bag)")
    play = bag_sub.add_parser("play", help="republish with the original timing")
    play.add_argument("bag", help="bag folder or .mcap file")
    play.add_argument("--rate", type=float, default=1.0, help="time factor (2 = twice as fast)")
    play.add_argument("--topics", nargs="+", help="only these topics")
    play.add_argument("--domain-id", type=int, help="ROS domain id (default: $ROS_DOMAIN_ID or 0)")
    play.add_argument("--start-delay", type=float, default=1.0, help="[s] wait for subscribers before playing")
    render = bag_sub.add_parser("render", help="an MP4 of the robot walking (MuJoCo, offscreen) and a PNG contact sheet")
    render.add_argument("bag", help="bag folder or .mcap file (recorded with the simulator)")
    render.add_argument("--out", help="the MP4 (default: <bag>.mp4 next to the bag folder)")
    render.add_argument("--sheet", help="the contact sheet PNG (default: the MP4's name with .png)")
    render.add_argument("--fps", type=float, default=30.0, help="frames per simulated second")
    render.add_argument("--camera", choices=["follow", "side", "top"], default="follow",
                        help="follow: behind the robot's right; side: fixed, the walk crosses the image; top: from above")
    render.add_argument("--width", type=int, default=960)
    render.add_argument("--height", type=int, default=540)
    replay = bag_sub.add_parser("replay", help="the run's physics again in one process, with what the controller and "
                                "MuJoCo do (joint limits, CoP, friction): to trace a fall")
    replay.add_argument("bag", help="bag folder or .mcap file (recorded with the simulator)")
    replay.add_argument("--from", dest="from_s", type=float, default=0.0, help="[s] print from this simulated time")
    replay.add_argument("--until", dest="until_s", type=float, help="[s] stop here (default: after the last step)")
    replay.add_argument("--every", dest="every_s", type=float, default=0.05, help="[s] print this often")
    bag.set_defaults(func=cmd_bag)

    bench = sub.add_parser("bench", help="benchmarks (print tables, write results under benchmarks/)", add_help=False)
    bench.add_argument("what", nargs="?", choices=list(BENCHMARKS), help="which benchmark; its own options follow (--help)")
    bench.set_defaults(func=cmd_bench, bench_args=[])

    datagen = sub.add_parser("datagen", help="the oracle's data set from 3-step-PH baseline rollouts (resumable)", add_help=False)
    datagen.set_defaults(func=cmd_datagen, datagen_args=[])

    train = sub.add_parser("train", help="train the oracles (one per terrain family) on the data set", add_help=False)
    train.set_defaults(func=cmd_train, train_args=[])

    incremental = sub.add_parser("incremental", help="the incremental training scheme (Table VI; resumable)", add_help=False)
    incremental.set_defaults(func=cmd_incremental, incremental_args=[])
    evaluate = sub.add_parser("evaluate", help="LG-RHP against the baseline on held-out terrains", add_help=False)
    evaluate.set_defaults(func=cmd_evaluate, evaluate_args=[])
    binding = sub.add_parser("binding", help="which bound binds where the ground truth fails an outward large slope",
                             add_help=False)
    binding.set_defaults(func=cmd_binding, binding_args=[])
    frontier = sub.add_parser("frontier", help="LG-RHP with the next-step check: episodes against compute (CS2-any)",
                              add_help=False)
    frontier.set_defaults(func=cmd_frontier, frontier_args=[])
    physics = sub.add_parser("physics", help="held-out terrains walked through planner, controller and MuJoCo in one "
                             "process (no middleware, no budget): the plans judged by physics", add_help=False)
    physics.set_defaults(func=cmd_physics, physics_args=[])
    topic = sub.add_parser("topic", help="a live graph's topics: list | echo TOPIC | hz TOPIC [--domain-id N]",
                           add_help=False)
    topic.set_defaults(func=cmd_topic, topic_args=[])
    results = sub.add_parser("results", help="rebuild docs/results.md from the committed tables", add_help=False)
    results.set_defaults(func=cmd_results, results_args=[])

    poly = sub.add_parser("polytopes", help="regenerate the CoM kinematic polytopes from the Talos model")
    poly.add_argument("--samples", type=int, default=20000)
    poly.add_argument("--seed", type=int, default=0)
    poly.set_defaults(func=cmd_polytopes)

    # options after a pass-through command (test, bench, datagen) belong to that command
    args, extra = parser.parse_known_args(argv)
    passthrough = {"test": "pytest_args", "bench": "bench_args", "datagen": "datagen_args", "train": "train_args",
                   "incremental": "incremental_args", "evaluate": "evaluate_args",
                   "results": "results_args", "binding": "binding_args", "frontier": "frontier_args",
                   "physics": "physics_args", "topic": "topic_args"}.get(args.command)
    if extra:
        if passthrough is None:
            parser.error(f"unrecognized arguments: {' '.join(extra)}")
        setattr(args, passthrough, getattr(args, passthrough) + extra)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
