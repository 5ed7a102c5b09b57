"""Physical and astronomical constants used across slsim (SI units).

Planck, light-speed and Boltzmann constants are CODATA 2018 exact values
[CODATA2018] (via :mod:`scipy.constants`). Solar values are the IAU 2015 Resolution B3
[IAU2015B3]
nominal values; the Mars orbit is from the JPL approximate Keplerian
elements (Standish & Williams) [STANDISH], epoch J2000.
"""

from scipy import constants as _c

PLANCK_J_S: float = _c.h
SPEED_OF_LIGHT_M_PER_S: float = _c.c
BOLTZMANN_J_PER_K: float = _c.k
STEFAN_BOLTZMANN_W_PER_M2_K4: float = _c.Stefan_Boltzmann

ASTRONOMICAL_UNIT_M: float = _c.astronomical_unit
#: IAU 2015 B3 nominal solar radius [m].
SOLAR_RADIUS_M: float = 6.957e8
#: IAU 2015 B3 nominal solar effective temperature [K].
SOLAR_EFFECTIVE_TEMPERATURE_K: float = 5772.0

#: Mars semi-major axis [AU] and eccentricity (J2000).
MARS_SEMI_MAJOR_AXIS_AU: float = 1.52371034
MARS_ECCENTRICITY: float = 0.09339410

#: Linear thermal expansion coefficient of aluminium 6061 near room
#: temperature [1/K] (ASM Handbook: 23.6e-6; 23.1e-6 for pure Al).
ALUMINIUM_CTE_PER_K: float = 23.1e-6
