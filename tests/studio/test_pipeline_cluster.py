"""studio process --scheduler local:2: the per-frame stages on a Dask LocalCluster (studio.pipeline.cluster)."""

import pytest

from calib.errors import InputError
from studio.bench.compare_runs import differences
from studio.cli import main
from studio.pipeline.cluster import cluster_client, map_on_cluster, parse_scheduler
from tests.studio.conftest import tiny_process_args


def test_a_local_cluster_gives_the_serial_results(tiny_run, tmp_path, capsys):
    seq, ckpt, serial = tiny_run
    out = tmp_path / "out"
    assert main(tiny_process_args(seq, ckpt, out, "--scheduler", "local:2")) == 0
    assert "a local cluster of 2 worker processes" in capsys.readouterr().err
    assert differences(serial, out) == []  # scores, meshes, textures, renders and videos alike


def _fails_on_2(f):
    if f == 2:
        raise InputError(f"frame {f}: a corrupt mask")
    return f * 10


def test_a_worker_error_comes_back_as_the_same_one_line_error():
    with cluster_client("local:2") as client:
        assert sorted(map_on_cluster(client, _fails_on_2, [0, 1])) == [(0, 0), (1, 10)]
        with pytest.raises(InputError, match="frame 2: a corrupt mask"):
            list(map_on_cluster(client, _fails_on_2, [0, 1, 2, 3]))


def test_scheduler_specs(monkeypatch):
    from studio.pipeline import cluster

    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT_S", 1)
    assert parse_scheduler("local") == ("local", 0) and parse_scheduler("local:3") == ("local", 3)
    assert parse_scheduler("tcp://10.0.0.1:8786") == ("tcp://10.0.0.1:8786", 0)
    with pytest.raises(InputError, match="local:N needs a worker count"):
        parse_scheduler("local:x")
    with pytest.raises(InputError, match="cannot reach a Dask scheduler"):
        with cluster_client("tcp://127.0.0.1:9"):  # nothing listens on the discard port
            pass


def test_workers_get_a_heap_that_reuses_hull_arrays():
    """Dask's nannies fix glibc's mmap threshold at 128 KiB (MALLOC_TRIM_THRESHOLD_); tune_malloc
    raises it, on every worker, before any frame (2.4x faster hulls measured)."""
    from studio.pipeline.cluster import tune_malloc

    with cluster_client("local:1") as client:
        assert list(client.run(tune_malloc).values()) == [True]
