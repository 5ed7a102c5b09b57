"""Closed-form sensor design tools ([SEED000] Eq. 1-10, [SEED001] Eq. 1-8).

Pure functions live in :mod:`.geometry`, :mod:`.noise` and :mod:`.thermal`
(radiometry shared with the renderer is :mod:`slsim.physics.radiometry`);
:mod:`.sources` evaluates them for a scene's lights,
and :mod:`.report` assembles what the ``design`` and ``budget`` commands
print.
"""

from slsim.design.report import Budget, Design, budget, design

__all__ = ["Budget", "Design", "budget", "design"]
