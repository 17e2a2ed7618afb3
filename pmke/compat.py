"""The module paths before the folders showed the layers (pmke 0.1), kept for one release.

``import pmke.robot`` still works and gives :mod:`pmke.model.robot` itself (the same module object, so a
patch through either name is seen by both), with a :class:`DeprecationWarning` naming the new path. Packages
that kept their name (``pmke.model``, ``pmke.paths``, ``pmke.config``, ``pmke.cli``) re-export what they
exported as modules.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

MOVED = {
    "pmke.output": "pmke.io.staging", "pmke.yamlio": "pmke.config.yamlio", "pmke.schema": "pmke.config.fields",
    "pmke.registry": "pmke.model.registry", "pmke.urdf": "pmke.model.urdf", "pmke.motors": "pmke.model.motors",
    "pmke.robot": "pmke.model.robot", "pmke.floating": "pmke.model.floating",
    "pmke.collision": "pmke.model.collision", "pmke.timing": "pmke.paths.timing",
    "pmke.samples": "pmke.paths.samples", "pmke.pathfiles": "pmke.config.path_files",
    "pmke.motion": "pmke.planners.motion", "pmke.spline": "pmke.planners.predictive.spline",
    "pmke.planners.pmke": "pmke.planners.predictive.planner",
    "pmke.planners.window": "pmke.planners.predictive.window",
    "pmke.planners.windowsolve": "pmke.planners.predictive.windowsolve",
    "pmke.planners.splinecost": "pmke.planners.predictive.splinecost",
    "pmke.planners.global_opt": "pmke.planners.wholepath.planner",
    "pmke.planners.trajopt": "pmke.planners.wholepath.trajopt",
    "pmke.planners.floatpath": "pmke.planners.wholepath.floatpath",
    "pmke.planners.selfmotion": "pmke.planners.wholepath.selfmotion",
    "pmke.metrics": "pmke.evaluate.metrics", "pmke.basemetrics": "pmke.evaluate.reactions",
    "pmke.validate": "pmke.evaluate.validate", "pmke.reach": "pmke.evaluate.reach",
    "pmke.result": "pmke.io.result", "pmke.report": "pmke.io.report", "pmke.export": "pmke.io.export",
    "pmke.basesection": "pmke.config.base_section", "pmke.scenesection": "pmke.config.scene_section",
    "pmke.compare": "pmke.studies.compare", "pmke.bench": "pmke.studies.bench",
    "pmke.cli_sweep": "pmke.cli.sweep", "pmke.cliargs": "pmke.cli.args",
}


class _OldPaths(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds an old module path and loads it as the module that now holds its code."""

    def find_spec(self, fullname, path=None, target=None):
        return importlib.util.spec_from_loader(fullname, self) if fullname in MOVED else None

    def create_module(self, spec):
        warnings.warn(f"{spec.name} is now {MOVED[spec.name]}; the old path goes in the next release",
                      DeprecationWarning, stacklevel=2)
        return importlib.import_module(MOVED[spec.name])

    def exec_module(self, module):
        pass  # the module was run once, under its new name


def install() -> None:
    """Put the finder on ``sys.meta_path`` (once); it answers only for the names in :data:`MOVED`."""
    if not any(isinstance(f, _OldPaths) for f in sys.meta_path):
        sys.meta_path.append(_OldPaths())
