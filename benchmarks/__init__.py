"""slsim benchmarks: ``python -m benchmarks`` (or ``make bench``).

Each case times slsim doing a job and a baseline doing the same job
directly, in the same run, and prints the figure and the ratio. The
machine is shared and noisy: read ratios, not absolute times, and never
assert on them in tests.
"""
