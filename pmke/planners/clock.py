"""The clock every planner's time limit reads: :func:`now`, in s, any origin (``time.perf_counter``).

GLOBAL's ``time_limit``, the deadlines of its starts and of its self-motion sweep all compare against
``clock.now()``, read as an attribute at every use, so a caller (a test, a simulation of a slower
controller) can replace it: a clock that never moves makes a time limit irrelevant, one that advances
a fixed step per read makes it an evaluation budget. Measurements reported as such (PMKE's window
times, GLOBAL's ``optimisation_time_s``, ``wall_time``) read the real clock.
"""

from __future__ import annotations

import time

now = time.perf_counter
