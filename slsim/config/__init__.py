"""Scene configuration: typed models (:mod:`.models`) and the YAML loader."""

from slsim.config.loader import ConfigError, load_scene
from slsim.config.models import Scene

__all__ = ["ConfigError", "Scene", "load_scene"]
