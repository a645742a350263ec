"""What the local-occupancy predictor takes in, and the names of its networks: importable
without PyTorch, for the command line."""

VIEWS = ("front", "left", "back", "right")
"""The panorama's views, in the order the networks concatenate them."""
INPUT_SIZE = 80
"""Side of each view [pixels] (the authors' 80 x 80 cameras)."""
ARCHITECTURE_NAMES = ("efficientnet-lite0-frozen", "small-cnn")
"""The networks :mod:`cmn_taichi.perception.model` builds, by name."""
