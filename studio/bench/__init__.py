"""Benchmarks and evaluations: recon speed and accuracy, the open3d reference, the CNN bench,
the split and sequence evals, the render demo and its stand-in subjects.

Nothing below ``studio.bench`` imports it (docs/design.md, "Layering"); the ``studio bench``,
``studio eval`` and ``studio render demo`` commands are thin adapters over it.
"""
