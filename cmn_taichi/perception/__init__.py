"""Perception (paper IV-B): the local-occupancy dataset, the predictor, its training and
checkpoints."""
