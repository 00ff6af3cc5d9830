"""Synthetic data: characters (glTF, MakeHuman), motions, studio sequences and training datasets."""
