"""Layer 5, configuration: YAML run files (``yamlio``: reading them safely; ``fields``: the field checker) onto
a model, a path and typed planner settings (``runfile``: the whole file, in order), one module a section:
``robot_section`` (robot), ``base_section`` (robot.base), ``scene_section`` (robot.collision and scene),
``path_section`` (path), ``path_files`` (paths from sample files), ``planner_section`` (planner)."""

from pmke.config.runfile import Config, config_from_dict, load_config

__all__ = ["Config", "config_from_dict", "load_config"]
