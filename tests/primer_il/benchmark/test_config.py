from pathlib import Path

from omegaconf import OmegaConf

from primer_il.benchmark.config import BenchmarkConfig, settings


def test_full_and_quick_settings_of_every_suite_validate():
    for path in sorted(
        Path(__file__).resolve().parents[3].joinpath("configs/benchmark/suite").glob("*.yaml")
    ):
        suite = OmegaConf.to_container(
            OmegaConf.merge(OmegaConf.structured(BenchmarkConfig).suite, OmegaConf.load(path))
        )
        for quick in (False, True):
            s = settings(
                {
                    **OmegaConf.to_container(OmegaConf.structured(BenchmarkConfig)),
                    "suite": suite,
                    "quick": quick,
                }
            )
            assert s.name == path.stem and len(s.seeds) == (suite["quick"].get("seeds", 2) if quick else 20)
