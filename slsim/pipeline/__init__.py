"""The pipeline: render -> expose -> label, frame after frame (render jobs
today; datasets and sweeps build on it)."""
