"""The ``pmke`` command. Each subcommand mirrors a function of the Python API.

The top layer: it composes planning (``pmke``) with the artifacts of ``viz``
(figures, replays), and prints the progress the library reports through
callbacks. Exit status: 0 for a valid result, 2 for an error a user can cause
(one line on stderr), 3 when ``pmke run`` planned and wrote a motion that is not
valid (its ``status`` in result.json says why), 130 when interrupted.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path

from pmke.cli.args import positive_int
from pmke.costs import COSTS
from pmke.exceptions import ConfigError, PmkeError
from pmke.io.staging import check_destination

EXIT_INVALID = 3  # pmke run wrote a motion whose status is not ok


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _cmd_run(args: argparse.Namespace) -> int:
    from pmke.api import plan
    from pmke.config.runfile import load_config
    from pmke.io.report import run_summary

    config = load_config(args.config)
    if args.planner:
        config.settings(args.planner)  # an unknown planner, or settings that cannot hold, before any work
    out = Path(args.out) if args.out else Path("runs") / config.name / (args.planner or config.planner)
    check_destination(out)
    result = plan(config, args.planner, progress=lambda msg: _progress(f"{args.planner or config.planner}: {msg}"))
    result.save(out)
    print(run_summary(result))
    print(f"wrote {out}/result.json and {out}/motion.npz")
    if not result.ok:
        print(f"pmke: the motion is not valid ({result.status}): {result.status_reason}", file=sys.stderr)
        return EXIT_INVALID
    return 0


def _cmd_stream(args: argparse.Namespace) -> int:
    from pmke.config.runfile import load_config
    from pmke.online.stream import run_stream

    config = load_config(args.config)
    name = args.planner or config.planner
    config.settings(name)  # an unknown planner, or settings that cannot hold, before any work
    out = Path(args.out) if args.out else Path("runs") / config.name / f"{name}-stream"
    check_destination(out)
    run = run_stream(config, name, realtime=args.realtime, rate=args.rate, at_tick=args.at_tick)
    run.save(out)
    print(run.report())
    print(f"wrote {out}/result.json, {out}/motion.npz and {out}/latency.json")
    if not run.result.ok:
        print(f"pmke: the motion is not valid ({run.result.status}): {run.result.status_reason}", file=sys.stderr)
        return EXIT_INVALID
    return 0


def _cmd_serve(args: argparse.Namespace) -> None:
    from pmke.config.runfile import load_config
    from pmke.online.server import ControllerServer

    config = load_config(args.config)
    config.settings(args.planner)  # a bad config or planner: one line, before listening
    try:
        server = ControllerServer(config, args.planner, args.port)
    except OSError as exc:  # the port taken, or not one to have
        raise ConfigError(f"--port: cannot listen on 127.0.0.1:{args.port}: {exc.strerror or exc}") from None
    with server:
        host, port = server.server_address[:2]
        print(f"pmke: the controller of {args.config} listens on {host}:{port} (JSON lines; docs/online.md)",
              flush=True)
        server.serve_forever()


def _cmd_compare(args: argparse.Namespace) -> None:
    from pmke.studies.compare import default_configs, format_table, planner_names, run_compare
    from pmke_viz.report import write_compare_artifacts

    configs = args.configs or default_configs()
    planners = planner_names(args.planners)
    check_destination(args.out)
    table = run_compare(configs, planners, args.out, progress=_progress, artifacts=write_compare_artifacts,
                        cost=args.cost)
    print(format_table(table))
    for problem in table.get("artifact_problems", []):
        print(f"pmke: warning: {problem}", file=sys.stderr)
    index = Path(args.out) / "index.html"
    page = f"index.html (open {index} in a browser)" if index.is_file() else "every run's result (no index.html)"
    print(f"wrote {args.out}/compare.json, compare.md and {page}")


def _cmd_bench(args: argparse.Namespace) -> None:
    from pmke.studies.bench import bench, format_bench
    from pmke.studies.compare import default_configs

    for config in args.config or default_configs()[:1]:
        print(format_bench(bench(config, repeat=args.repeat, with_global=args.with_global)))


def _cmd_export(args: argparse.Namespace) -> None:
    from pmke.io.export import export

    path = export(args.run_dir, args.format, args.out, args.rate, args.allow_invalid)
    print(f"wrote {path}")


def _rate(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of samples per second, got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a port number, got {text!r}") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"must be 0..65535, got {value}")
    return value


def _cmd_robots(args: argparse.Namespace) -> None:
    from pmke.model.registry import available
    from pmke.model.robot import load_robot

    print(f"{'name':8} {'dof':>3}  ee frame")
    for entry in available():
        robot = load_robot(entry.name)
        print(f"{entry.name:8} {robot.nv:>3}  {entry.ee_frame}")


def _cmd_schema(args: argparse.Namespace) -> None:
    import json

    from pmke.config.schema import run_file_schema
    from pmke.io.staging import write_text_atomic

    text = json.dumps(run_file_schema(), indent=2) + "\n"
    if args.out is None:
        sys.stdout.write(text)
        return
    out = Path(args.out)
    if not out.parent.is_dir():
        raise ConfigError(f"--out: the folder {out.parent} does not exist")
    print(f"wrote {write_text_atomic(out, text)}")  # whole or not at all


def _cmd_inspect(args: argparse.Namespace) -> None:
    from pmke.io.report import describe_robot
    from pmke.model.robot import load_robot

    print(describe_robot(load_robot(args.robot, ee_frame=args.ee_frame, base=Path.cwd())))


class _Parser(argparse.ArgumentParser):
    """argparse with the project's error rule: one line on stderr, exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        print(f"{self.prog}: error: {message} (see {self.prog.split()[0]} --help)", file=sys.stderr)
        sys.exit(2)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="pmke", description="Energy-optimal redundancy resolution (PMKE).")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run one planner on a YAML config")
    r.add_argument("config")
    r.add_argument("--planner", help="planner name (default: the config's)")
    r.add_argument("--out", help="output folder (default: runs/CONFIG/PLANNER)")
    r.set_defaults(func=_cmd_run)

    st = sub.add_parser("stream", help="the streaming controller on a config's path: tick latency, late windows")
    st.add_argument("config")
    st.add_argument("--planner", help="lsv, wpinv, pmke or pmke_paper (default: the config's)")
    st.add_argument("--realtime", action="store_true",
                    help="keep the ticks' wall-clock pace (default: as fast as it can)")
    st.add_argument("--rate", type=_rate, help="ticks per second of the pace (default: 1 / planner.dt)")
    st.add_argument("--at-tick", action="store_true",
                    help="compute each IK step in its tick, not in the gap before it once its target is there")
    st.add_argument("--out", help="output folder (default: runs/CONFIG/PLANNER-stream)")
    st.set_defaults(func=_cmd_stream)

    sv = sub.add_parser("serve-controller", help="the streaming controller on 127.0.0.1 for another process")
    sv.add_argument("config")
    sv.add_argument("--port", type=_port, default=7700, help="TCP port on 127.0.0.1 (0: a free one; default 7700)")
    sv.add_argument("--planner", help="lsv, wpinv, pmke or pmke_paper (default: the config's)")
    sv.set_defaults(func=_cmd_serve)

    c = sub.add_parser("compare", help="run several planners on several configs (paper Table 5)")
    c.add_argument("configs", nargs="*", help="YAML configs (default: the paper's four)")
    c.add_argument("--planners", default="lsv,pmke", help="comma-separated planner names (default: lsv,pmke)")
    c.add_argument("--out", default="runs/compare", help="output folder (default: runs/compare)")
    c.add_argument("--cost", default="kinetic_energy", choices=list(COSTS),
                   help="the cost integral tabulated (default: kinetic_energy; every result reports them all)")
    c.set_defaults(func=_cmd_compare)

    b = sub.add_parser("bench", help="time PMKE per window and per run, and GLOBAL, against LSV (not a test)")
    b.add_argument("config", nargs="*", help="YAML configs (default: the paper's sim 1)")
    b.add_argument("--global", dest="with_global", action="store_true", help="time one GLOBAL run too")
    b.add_argument("--repeat", type=positive_int, default=7, help="runs per planner; medians are reported")
    b.set_defaults(func=_cmd_bench)

    e = sub.add_parser("export", help="a planned motion as a controller trajectory (CSV, or JointTrajectory JSON)")
    e.add_argument("run_dir", help="a result folder (result.json and motion.npz)")
    e.add_argument("--format", choices=("csv", "json"), default="csv", help="csv (default) or json")
    e.add_argument("--out", help="file to write (default: RUN_DIR/trajectory.FORMAT)")
    e.add_argument("--rate", type=_rate, help="resample to this many samples per second (default: the planner's)")
    e.add_argument("--allow-invalid", action="store_true", help="export a motion whose status is not ok")
    e.set_defaults(func=_cmd_export)

    sub.add_parser("robots", help="list the arms loadable by name").set_defaults(func=_cmd_robots)

    s = sub.add_parser("schema", help="the run file's JSON Schema, for editors' YAML language servers")
    s.add_argument("--out", help="write it to this file (default: print it)")
    s.set_defaults(func=_cmd_schema)

    i = sub.add_parser("inspect", help="joints, limits, frames and redundancy of a robot")
    i.add_argument("robot", help="URDF path or example-robot-data name")
    i.add_argument("--ee-frame", help="end-effector frame (default: the last frame)")
    i.set_defaults(func=_cmd_inspect)

    from pmke.cli.sweep import add_parsers as add_sweep_parsers
    from pmke.cli.viz import add_parsers

    add_parsers(sub)
    add_sweep_parsers(sub)
    return p


class Terminated(Exception):
    """SIGTERM arrived: unwind, so that staging folders are removed on the way out."""


def _raise_terminated(signum: int, frame: object) -> None:
    raise Terminated


def handle_sigterm() -> None:
    """Turn SIGTERM into :class:`Terminated` (from the main thread only, where signals arrive)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _raise_terminated)


def main(argv: list[str] | None = None) -> int:
    """Run the ``pmke`` command; returns the exit status (2 for a user error)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    handle_sigterm()
    try:
        code = args.func(args)
    except PmkeError as exc:
        print(f"pmke: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pmke: interrupted", file=sys.stderr)
        return 130
    except Terminated:
        print("pmke: terminated", file=sys.stderr)
        return 143
    except BrokenPipeError:  # output piped into head and the like
        sys.stderr.close()
        return 0
    return code or 0


if __name__ == "__main__":
    sys.exit(main())
