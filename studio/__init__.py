"""studio: neural cast shadows of filmed performers from silhouettes.

``import studio`` is light: it imports none of bpy, open3d or torch.
"""

__version__ = "0.1.0"
