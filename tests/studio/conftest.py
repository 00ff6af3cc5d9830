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


def tiny_process_args(seq, ckpt, out, *extra) -> list[str]:
    """``studio process`` on the tiny synthetic sequence at test sizes: every stage, the report too."""
    return ["process", str(seq), "--out", str(out), "--checkpoint", str(ckpt), "--resolution", "32",
            "--preset", "tiny", "--samples", "1", "--width", "64", "--temporal", "median:window=3", *extra]


@pytest.fixture(scope="session")
def tiny_run(tiny_synthetic, tmp_path_factory):
    """(sequence, checkpoint, output folder): one complete serial ``studio process`` of ``tiny_synthetic``
    (treat it as read-only: copy it to change it)."""
    from studio.cli import main

    seq, ckpt = tiny_synthetic
    out = tmp_path_factory.mktemp("tiny_run") / "out"
    assert main(tiny_process_args(seq, ckpt, out, "--workers", "1")) == 0
    return seq, ckpt, out
