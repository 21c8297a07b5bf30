import hashlib
from pathlib import Path

import pytest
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
            full = suite["seeds"] or 20
            assert s.name == path.stem and len(s.seeds) == (suite["quick"].get("seeds", 2) if quick else full)


def _data(**changes):
    return {**OmegaConf.to_container(OmegaConf.structured(BenchmarkConfig)), **changes}


def test_a_quick_run_is_not_published_unless_asked_and_takes_no_seed_count():
    assert settings(_data()).publish and not settings(_data(quick=True)).publish
    assert settings(_data(quick=True, publish=True)).publish
    with pytest.raises(ValueError, match="seeds=10 cannot go with quick=true"):
        settings(_data(quick=True, seeds=10))
    assert len(settings(_data(seeds=3)).seeds) == 3


def test_the_suite_file_sets_a_full_runs_seeds_and_the_command_overrides_it():
    suite = {**_data()["suite"], "seeds": 7}
    assert len(settings(_data(suite=suite)).seeds) == 7
    assert len(settings(_data(suite=suite, seeds=3)).seeds) == 3
    assert len(settings(_data(suite=suite, quick=True)).seeds) == 2
    for bad in (0, 2.5, True):
        with pytest.raises(ValueError, match=r"suite\.seeds must be an integer >= 1"):
            settings(_data(suite={**suite, "seeds": bad}))


def test_a_missing_checkpoint_is_refused_before_anything_flies(tmp_path):
    with pytest.raises(ValueError, match=r"checkpoint .*typo\.pt.* does not exist"):
        settings(_data(checkpoint=str(tmp_path / "typo.pt")))


def test_the_students_options_are_checked_before_anything_flies_and_recorded(tmp_path):
    from primer_il.benchmark.episodes import flown_with
    from primer_il.checkpoint import PRETRAINED

    with pytest.raises(ValueError, match=r"companions: .*typo\.pt.* does not exist"):
        settings(_data(companions=[str(tmp_path / "typo.pt")]))
    for bad in (-0.1, float("inf"), float("nan"), True, "0.1"):
        with pytest.raises(ValueError, match="clearance must be a finite number >= 0"):
            settings(_data(clearance=bad))
    plain = settings(_data())
    assert plain.companions is None and plain.clearance is None  # the planner's defaults
    given = settings(_data(companions=[str(PRETRAINED)], clearance=0.1))
    assert given.companions == (str(PRETRAINED),) and given.clearance == 0.1
    record = flown_with(given)
    assert record["settings"]["companions"] == [str(PRETRAINED)] and record["settings"]["clearance"] == 0.1
    assert record["companions_sha256"] == [record["checkpoint_sha256"]]  # the same file, hashed
    # Left to the planner's defaults, what is recorded is what flies: the shipped companion.
    from primer_il.checkpoint import PRETRAINED_COMPANION
    from primer_il.planner import CLEARANCE

    default = flown_with(plain)
    assert default["companions"] == "shipped" and default["clearance"] == CLEARANCE
    assert default["companions_sha256"] == [hashlib.sha256(PRETRAINED_COMPANION.read_bytes()).hexdigest()]


@pytest.mark.parametrize(
    ("override", "field", "expected"),
    [
        ("suite.planners=[{name: parm, trajs: 1}]", "planners", [("parm", 1)]),
        ("suite.drones=[2]", "drones", [2]),
        ("suite.seeds=3", "seeds", 3),
    ],
)
def test_quick_keeps_a_suite_field_given_on_the_command_line(override, field, expected):
    from primer_il.benchmark.__main__ import compose_config
    from primer_il.benchmark.config import settings

    suite = "scale" if field == "drones" else "paper_multi"
    s = settings(compose_config([f"suite={suite}", "quick=true", override]))
    value = getattr(s, field)
    if field == "planners":
        value = [(p.name, p.trajs) for p in value]
    if field == "seeds":
        value = len(value)
    assert value == expected
    untouched = settings(compose_config([f"suite={suite}", "quick=true"]))
    assert getattr(untouched, field) != getattr(s, field)  # quick's own value otherwise


def test_the_experts_solve_processes_are_a_checked_suite_field():
    assert settings(_data()).expert_processes == 1
    assert settings(_data(suite={**_data()["suite"], "expert_processes": 2})).expert_processes == 2
    for bad in (0, 1.5, True):
        with pytest.raises(ValueError, match=r"suite\.expert_processes must be an integer >= 1"):
            settings(_data(suite={**_data()["suite"], "expert_processes": bad}))
