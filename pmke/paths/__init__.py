"""Layer 2, the paths: end-effector curves and their timing by eq. (5) (``curves``, ``timing``), and paths
read from sample files (``samples``)."""

from pmke.paths.curves import Circle, Geometry, Line, TimedPath, Waypoints, build_geometry

__all__ = ["Circle", "Geometry", "Line", "TimedPath", "Waypoints", "build_geometry"]
