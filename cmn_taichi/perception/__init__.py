"""Perception: the local-occupancy dataset (and, to come, the predictor of paper IV-B)."""
