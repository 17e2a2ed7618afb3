"""Layer 5, configuration: YAML run files (``yamlio``: reading them safely; ``fields``: the field checker) onto
a model, a path and typed planner settings (``runfile``), with a section per module where it is long
(``base_section``: robot.base, ``scene_section``: robot.collision and scene, ``path_files``: paths from
sample files)."""

from pmke.config.runfile import Config, config_from_dict, load_config

__all__ = ["Config", "config_from_dict", "load_config"]
