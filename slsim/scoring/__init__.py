"""Scoring: detections against rendered truth -> tables, curves, verdicts."""
