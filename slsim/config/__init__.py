"""Scene configuration: typed models (:mod:`.models`) and the YAML loader."""

from slsim.config.checks import render_memory_bytes
from slsim.config.loader import ConfigError, ConfigWarning, load_scene
from slsim.config.models import Scene

__all__ = ["ConfigError", "ConfigWarning", "Scene", "load_scene", "render_memory_bytes"]
