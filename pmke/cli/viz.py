"""The ``pmke replay`` and ``pmke plot`` subcommands (added to pmke's parser by :func:`add_parsers`).

Bad input (no such folder, no result.json) raises :class:`pmke.exceptions.PmkeError`,
which pmke's ``main`` prints as one line with exit status 2. Every input is read and
checked before anything is written.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pmke.exceptions import PmkeError

# Light imports only: pmke builds this parser for every command.
from pmke_viz.style import DEFAULT_GHOSTS, DEFAULT_STROBES


def _count(minimum: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not a whole number") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be at least {minimum}")
        return value

    return parse


def _writable(path: Path, folder: bool) -> Path:
    """Refuse an output path of the wrong kind before any work is done."""
    if path.exists() and path.is_dir() != folder:
        want, got = ("folder", "file") if folder else ("file", "folder")
        raise PmkeError(f"{path}: exists and is a {got}; give a {want}")
    return path


def _cmd_replay(args: argparse.Namespace) -> None:
    from pmke_viz.replay import build_replay, serve
    from pmke_viz.runs import load_runs

    out = Path(args.html or "replay.html")
    if args.html or not args.serve:
        _writable(out, folder=False)
    runs = load_runs(args.results)
    if args.serve:
        serve(runs, args.ghosts, args.stride, html=args.html)
        return
    replay = build_replay(runs, args.ghosts, args.stride)
    try:
        replay.write_html(out)
    except OSError as exc:
        raise PmkeError(f"{out}: cannot write: {exc.strerror or exc}") from None
    frames = ", ".join(str(n) for n in replay.frames)
    print(f"wrote {out} ({', '.join(r.label for r in runs)}; {frames} keyframes); open it in a browser")


def _cmd_plot(args: argparse.Namespace) -> None:
    from pmke_viz.plots import write_plots
    from pmke_viz.runs import load_runs

    out = _writable(Path(args.out), folder=True)
    runs = load_runs(args.results)
    try:
        written = write_plots(runs, out, args.ghosts)
    except OSError as exc:
        raise PmkeError(f"{out}: cannot write: {exc.strerror or exc}") from None
    print(f"wrote {len(written)} files to {args.out}: {', '.join(sorted({p.stem for p in written}))} (.png, .svg)")


def add_parsers(sub: argparse._SubParsersAction) -> None:
    """Add ``replay`` and ``plot`` to pmke's subcommands."""
    r = sub.add_parser("replay", help="3D browser replay (meshcat) of result folders, side by side")
    r.add_argument("results", nargs="+", metavar="RESULT_DIR", help="result folders (result.json + motion.npz)")
    r.add_argument("--html", metavar="FILE", help="write a self-contained offline page (default: replay.html)")
    r.add_argument("--serve", action="store_true",
                   help="start meshcat's live server on 127.0.0.1, print its address, wait for Ctrl-C")
    r.add_argument("--ghosts", type=_count(0), default=DEFAULT_GHOSTS, metavar="N",
                   help=f"stroboscopic copies of each arm at evenly spaced times (default: {DEFAULT_GHOSTS})")
    r.add_argument("--stride", type=_count(1), default=1, metavar="K",
                   help="one animation keyframe every K IK steps (default: 1, every step)")
    r.set_defaults(func=_cmd_replay)

    p = sub.add_parser("plot", help="the paper's figures (PNG and SVG) for result folders")
    p.add_argument("results", nargs="+", metavar="RESULT_DIR", help="result folders (result.json + motion.npz)")
    p.add_argument("--out", default="plots", metavar="DIR", help="output folder (default: plots)")
    p.add_argument("--ghosts", type=_count(1), default=DEFAULT_STROBES, metavar="N",
                   help=f"arm poses in the planar stroboscopic drawing (default: {DEFAULT_STROBES})")
    p.set_defaults(func=_cmd_plot)
