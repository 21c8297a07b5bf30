"""The default run's file and the settings dataclass say the same: one source for each default."""

import dataclasses

from omegaconf import OmegaConf

from primer_il.dagger import DaggerConfig
from primer_il.paths import config_dir


def test_the_default_dagger_file_lists_every_field_at_its_dataclass_default():
    from_file = OmegaConf.to_container(OmegaConf.load(config_dir() / "dagger" / "default.yaml"))
    assert from_file == dataclasses.asdict(DaggerConfig())
