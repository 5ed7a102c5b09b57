"""slsim: a physically based simulator of laser-dot structured-light sensors.

The package follows one physical chain::

    scene YAML -> slsim.config -> slsim.design (closed-form seed equations)
                               -> world -> render -> camera -> perception -> scoring

``slsim.physics`` holds the physics several stages share (camera model,
radiometry, sensor figures, sunlight), ``slsim.products`` the data
contract between stages (pass names, dot truth, atomic output sets) and
``slsim.pipeline`` the runs that chain them (render -> expose -> label).

Importing :mod:`slsim` is cheap: no renderer, colour-science or pvlib is
imported until a function that needs it runs.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
