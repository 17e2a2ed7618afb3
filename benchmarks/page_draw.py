"""How long headless Chromium takes to open and draw a replay page (a benchmark, not a test).

For each arm it writes the heaviest page ``pmke replay`` makes (PMKE, LSV and WPINV side by side,
default ghosts and stride, paused at t = 0) and a page of the same scene without the arms, and times
Chromium opening each, interleaved, against the paper arm's one-planner page measured in the same
process: the ratios are what compare across machines. Needs Debian's ``chromium``.

    python benchmarks/page_draw.py [REPEATS]
"""

from __future__ import annotations

import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pmke
from pmke_viz.replay import build_replay
from pmke_viz.runs import load_runs

ROOT = Path(__file__).resolve().parents[1]
ARMS = {"sim1 (one planner)": (ROOT / "configs" / "paper" / "sim1.yaml", ["pmke"]),
        "panda_line": (ROOT / "configs" / "arms" / "panda_line.yaml", ["pmke", "lsv", "wpinv"]),
        "ur5_line": (ROOT / "configs" / "arms" / "ur5_line.yaml", ["pmke", "lsv", "wpinv"])}


def draw_time(chromium: str, page: Path) -> float:
    """Seconds from launching headless Chromium on ``page`` to its screenshot (software WebGL, offline)."""
    with tempfile.TemporaryDirectory() as profile:
        cmd = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
               "--proxy-server=127.0.0.1:9", f"--user-data-dir={profile}", "--window-size=900,600",
               "--virtual-time-budget=3000", f"--screenshot={page.with_suffix('.png')}", page.as_uri()]
        start = time.perf_counter()
        subprocess.run(cmd, capture_output=True, timeout=600, check=False)
        return time.perf_counter() - start


def main(repeats: int = 3) -> None:
    chromium = shutil.which("chromium")
    if chromium is None:
        sys.exit("page_draw: chromium is not installed (apt-get install chromium)")
    with tempfile.TemporaryDirectory() as tmp:
        pages = {}
        for name, (config, planners) in ARMS.items():
            cfg = pmke.load_config(config)
            folders = [pmke.plan(cfg, p).save(Path(tmp) / name / p) for p in planners]
            pages[name] = build_replay(load_runs(folders), play=False).write_html(Path(tmp) / f"{name}.html")
        times: dict[str, list[float]] = {name: [] for name in pages}
        for _ in range(repeats):  # interleaved, so a busy spell hits every page alike
            for name, page in pages.items():
                times[name].append(draw_time(chromium, page))
        reference = statistics.median(times["sim1 (one planner)"])
        print(f"| page | size [MB] | draw [s], median of {repeats} | ratio to sim1's one-planner page |")
        print("|---|---|---|---|")
        for name, page in pages.items():
            t = statistics.median(times[name])
            print(f"| {name} | {page.stat().st_size / 1e6:.1f} | {t:.1f} | {t / reference:.2f} |")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
