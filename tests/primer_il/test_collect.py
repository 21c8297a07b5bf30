import dataclasses

import numpy as np

from experts.expert import Label
from primer_env.baseline import straight_to_goal
from primer_env.config import EnvConfig
from primer_il.collect import collect


class StraightExecutor:
    """A stand-in labeler: flies straight to the goal (the real experts are tested elsewhere)."""

    def map(self, observations):
        return [Label(straight_to_goal(o)[None], np.zeros(1), "optimal", 0.0) for o in observations]


def test_variants_are_cycled_over_the_parallel_envs_and_slots_padded():
    base = {"max_time": 1.0}
    variants = [
        dataclasses.asdict(EnvConfig(scenario="single_trefoil", **base)),  # 4 slots each
        dataclasses.asdict(EnvConfig(scenario="position_exchange", num_drones=3, max_agents=6, **base)),
    ]
    arrays, stats = collect(variants, [1, 2, 3, 4], StraightExecutor(), None, 1.0,
                            np.random.default_rng(0), num_trajs=1, parallel_envs=2)  # fmt: skip
    assert len(stats.episodes) == 4 and stats.labels == len(arrays["own"])
    assert arrays["agents"].shape[1:] == (6, 33) and arrays["agents_mask"].shape[1] == 6
    filled = arrays["agents_mask"].sum(axis=1)
    assert filled.max() == 2 and filled.min() == 0  # both variants flew
    single = filled == 0
    assert np.all(arrays["agents"][single] == 0.0)  # the padding is zeros with mask 0
