"""Physics shared by design, render and camera: optics, radiometry, sensor
response, sunlight. Nothing here imports a stage above it."""
