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


def test_labels_batched_across_steps_when_the_student_flies_give_the_same_data(monkeypatch):
    import torch

    import primer_il.collect as collect_module
    from primer_il.planner import StudentPlanner
    from primer_il.policy import StudentPolicy

    torch.manual_seed(0)
    student = StudentPlanner(StudentPolicy().eval())
    env = dataclasses.asdict(EnvConfig(scenario="position_exchange", num_drones=2, max_time=1.5))
    runs = {}
    for batch in (1, 64):  # 1: each step's states labeled at that step, as with beta > 0
        monkeypatch.setattr(collect_module, "LABEL_BATCH", batch)
        steps = []
        arrays, stats = collect(env, [5, 6, 7], StraightExecutor(), student, 0.0, np.random.default_rng(3),
                                num_trajs=1, parallel_envs=2, on_step=steps.append)  # fmt: skip
        runs[batch] = arrays, stats, steps
    (each_step, each_stats, each_counts), (batched, batched_stats, batched_counts) = runs[1], runs[64]
    assert each_stats.labels == batched_stats.labels == len(each_step["own"]) > 64
    assert sum(each_counts) == sum(batched_counts) == each_stats.labels
    assert each_step.keys() == batched.keys() and all(
        np.array_equal(each_step[k], batched[k]) for k in batched
    )
    assert each_stats.episodes == batched_stats.episodes
    assert each_stats.student_decisions == batched_stats.student_decisions
    assert max(batched_counts) >= 64 > max(each_counts)  # labels came in batches
