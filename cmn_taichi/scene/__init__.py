"""The robot's world: house meshes (generated or loaded), navigable space, geodesic distance."""
