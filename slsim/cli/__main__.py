"""``python -m slsim.cli``."""

from slsim.cli import main

main()
