"""Layer 8, many runs in one process: the paper's Table 5 comparison (``compare``) and the speed benchmark
(``bench``). Sweeps over many machines are :mod:`pmke.sweep`."""
