import pytest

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


def test_latency_times_the_shipped_pool(capsys):
    bench.main(["latency", "--shipped", "--samples", "40", "--precision", "int8", "--mirror", "on"])
    out = capsys.readouterr().out
    assert "1 companion(s), clearance 0.1 m" in out
    assert "int8/mirror_on/total_ms" in out and "fp32/" not in out and "mirror_off" not in out


def test_latency_refuses_mixed_or_bad_planner_arguments(capsys):
    for argv, word in (
        (["--shipped", "--companion", "x.pt"], "--shipped"),
        (["--clearance", "-0.1"], "--clearance"),
        (["--clearance", "nan"], "--clearance"),
    ):
        with pytest.raises(SystemExit):
            bench.main(["latency", *argv])
        assert word in capsys.readouterr().err
