"""Pass (channel) names of ``passes.exr`` and their units.

Every pass is a photo-electron rate per pixel [e-/s], float32, after the
pixel etendue and cos^4 vignetting:

* ``sun``            the Sun's direct beam;
* ``sky``            the diffuse sky (Earth scenes with SPECTRL2 / ASTM global);
* ``laser_<name>``   projector ``<name>`` at its configured power (on or off);
* ``leds``           the LED bank.

A frame for any power or on/off combination is the weighted sum of passes.
"""

from __future__ import annotations

SUN, SKY, LEDS = "sun", "sky", "leds"
LASER_PREFIX = "laser_"
EXR_UNITS = "photo-electrons per second per pixel (e-/s), float32"


def projector_pass_name(projector) -> str:
    """Pass name of a projector (anything with a ``name``)."""
    return f"{LASER_PREFIX}{projector.name}"


def is_laser_pass(name: str) -> bool:
    return name.startswith(LASER_PREFIX)


def scene_pass_names(scene) -> list[str]:
    """Every pass a render of ``scene`` writes, in render order."""
    names = []
    sun = scene.environment.sun
    if sun is not None:
        names.append(SUN)
        if scene.environment.body == "earth" and sun.spectrum in ("spectrl2", "astm_g173_global"):
            names.append(SKY)
    names += [projector_pass_name(p) for p in scene.projectors]
    if scene.leds is not None:
        names.append(LEDS)
    return names


def nominal_weights(scene) -> dict[str, float]:
    """Weights of the scene's nominal frame, one per pass: every light as
    configured (disabled projectors and LEDs at 0)."""
    w = {SUN: 1.0, SKY: 1.0}
    w.update({projector_pass_name(p): float(p.enabled) for p in scene.projectors})
    if scene.leds is not None:
        w[LEDS] = float(scene.leds.enabled)
    return {name: w[name] for name in scene_pass_names(scene)}
