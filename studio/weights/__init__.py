"""Shipped CNN weights (``shadow_cnn_128.pt``), loaded by :mod:`studio.canonical.predict` with no network."""
