"""Meshes and masks from cameras: silhouette rasterisation, visual hulls, meshing, the subject's root."""
