"""Scene configuration: typed models (:mod:`.models`), the YAML loader, the
checks, and the adapters (:mod:`.adapters`) that turn a scene into the
physics' own inputs."""

from slsim.config.checks import render_memory_bytes
from slsim.config.loader import ConfigError, ConfigWarning, load_scene
from slsim.config.models import Scene

__all__ = ["ConfigError", "ConfigWarning", "Scene", "load_scene", "render_memory_bytes"]
