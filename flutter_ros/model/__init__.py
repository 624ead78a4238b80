"""The fin model: configuration, geometry, cross-flow, aerodynamics, structure, freeplay and the region system
(numpy/scipy only)."""
