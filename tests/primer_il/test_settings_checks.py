"""The training CLI's settings are checked against each other before anything runs."""

import pytest
from fault_campaign import BAD_SETTINGS, bad_settings

from primer_env import bounds


def test_every_bad_setting_of_the_published_table_stops_with_one_line():
    rows = bad_settings()
    assert len(rows) == len(BAD_SETTINGS)
    for overrides, message in rows:
        assert message != "(accepted)" and "\n" not in message, (overrides, message)


def test_the_parallel_environments_of_a_round_must_fit_in_memory(monkeypatch):
    from primer_il.config import GROUPS, TrainConfig, settings_from
    from primer_il.overrides import compose_checked
    from primer_il.train import CONFIG_DIR

    monkeypatch.setattr(bounds, "available_memory", lambda: 16 * 2**30)
    args = ["env=random", "env.num_drones=1500", "mix=none", "dagger.parallel_envs=8"]
    cfg = compose_checked(args, CONFIG_DIR, "train", TrainConfig, (*GROUPS, "mix"))
    need = r"env.num_drones: 8 environment\(s\) of 1500 drones need about 38.6 GiB"
    with pytest.raises(ValueError, match=need):
        settings_from(cfg, args)
    args[-1] = "dagger.parallel_envs=1"
    settings_from(compose_checked(args, CONFIG_DIR, "train", TrainConfig, (*GROUPS, "mix")), args)
