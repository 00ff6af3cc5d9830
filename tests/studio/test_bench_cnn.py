import pytest

pytest.importorskip("torch")

from studio.bench import cnn  # noqa: E402
from studio.bench.cnn import bench_chart, run_bench  # noqa: E402
from studio.canonical.model import ModelConfig  # noqa: E402


def test_bench_reports_times_flops_and_peak_fraction(tmp_path, monkeypatch):
    peak = cnn.matmul_peak
    # the peak measured on 256x256 matrices: 2048x2048 (the default) took 2 s of the test's 3 s
    monkeypatch.setattr(cnn, "matmul_peak", lambda device="cpu": peak(device, size=256, repeats=2))
    cfg = ModelConfig(n=32, n_down=2, latent_kernel=3, base_channels=4, latent_channels=8)
    r = run_bench({"tiny": cfg}, batches=(1, 2), repeats=1)
    assert r["matmul_peak_gflops"] > 0 and len(r["results"]) == 2
    row = r["results"][1]
    assert row["batch"] == 2 and row["ms_per_frame"] == pytest.approx(row["ms_per_batch"] / 2)
    assert 0 < row["fraction_of_peak"] and row["gflops_per_frame"] > 0
    assert r["prior_cpu"][0]["n"] == 32 and r["prior_cpu"][0]["ms_per_light"] > 0
    bench_chart(r, tmp_path / "b.png")
    assert (tmp_path / "b.png").stat().st_size > 100

