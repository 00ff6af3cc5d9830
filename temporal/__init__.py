"""Pure array code on frame sequences: temporal smoothing and flicker (no studio imports).

- :mod:`temporal.flicker`: flicker (1 - IoU of consecutive masks), its excess over a
  reference, and the temporal error (the change the reference does not explain).
- :mod:`temporal.root_track`: a smooth track of the subject's root (g, h) over an offline
  sequence: robust Savitzky-Golay and forward-backward one-euro filters, body-centre tracks.
- :mod:`temporal.textures`: smoothing of canonical textures across frames (EMA, median,
  optical-flow average) after the exact plane homography between frames' shadow planes;
  the ``--temporal NAME[:param=value,...]`` parser and the :data:`SMOOTHERS` registry.
"""
