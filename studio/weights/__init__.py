"""Shipped weights, loaded with no network: the canonical shadow CNN (``shadow_cnn_128.pt``, read by
:mod:`studio.canonical.predict`, with its mask-shape statistics ``shadow_cnn_128.ood.json``) and the
learned root (``root_net_128.pt``, :mod:`studio.canonical.root_net`)."""

from pathlib import Path

WEIGHTS_DIR = Path(__file__).resolve().parent
SHADOW_CNN = WEIGHTS_DIR / "shadow_cnn_128.pt"
ROOT_NET = WEIGHTS_DIR / "root_net_128.pt"
