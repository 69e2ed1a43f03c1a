"""Scoring detections against labels, and the reports built from the scores."""
