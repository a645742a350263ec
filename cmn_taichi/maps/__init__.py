"""Metric and coarse-grid maps: downsampling, reading and writing."""
