"""Benchmark PMKE against LSV on the paper's sim 1 (same as `pmke bench`)."""

import sys
from pathlib import Path

from pmke.studies.bench import bench, format_bench

config = sys.argv[1] if len(sys.argv) > 1 else Path(__file__).resolve().parents[1] / "configs/paper/sim1.yaml"
print(format_bench(bench(config)))
