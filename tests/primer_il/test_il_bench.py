from primer_il import bench


def test_latency_cli_prints_every_figure(capsys):
    bench.main(["latency", "--samples", "40"])
    out = capsys.readouterr().out
    for key in ("network_ms", "selection_ms", "total_ms", "network_per_drone_batch32_ms"):
        assert key in out


def test_labeling_cli_compares_both_executors(capsys):
    bench.main(["labeling", "--workers", "2", "--states", "4"])
    out = capsys.readouterr().out
    assert "serial_s" in out and "process_s" in out and "speedup" in out
