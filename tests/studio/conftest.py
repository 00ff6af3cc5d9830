"""Fixtures shared by the studio tests, made small once per session."""

import pytest


@pytest.fixture(scope="session")
def tiny_synthetic(tmp_path_factory):
    """(sequence folder, checkpoint): a 2-camera, 3-frame, 64x48 CesiumMan sequence with truth/, and an
    untrained N = 32 model (its shadows are arbitrary, but the stages and metrics run as on real ones)."""
    from studio.canonical.checkpoint import save_checkpoint
    from studio.canonical.model import ModelConfig, build_model
    from studio.synth.characters import make_character
    from studio.synth.ring import RingSpec
    from studio.synth.sequence import SequenceSpec, write_sequence

    root = tmp_path_factory.mktemp("tiny_synthetic")
    write_sequence(root / "seq", make_character("CesiumMan"),
                   SequenceSpec(frames=3, ring=RingSpec(n=2, image_size=(64, 48)), rgb_cameras=()))
    cfg = ModelConfig(n=32, n_down=2, latent_kernel=3, base_channels=4, latent_channels=8)
    ckpt = save_checkpoint(root / "m.pt", build_model(cfg), cfg, meta={"pad": 1.3})
    return root / "seq", ckpt
