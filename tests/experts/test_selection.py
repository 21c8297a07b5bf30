import numpy as np
import pytest

import primer_env
from experts.config import ExpertConfig
from experts.expert import Expert
from experts.selection import PENALTY, evaluate, select, stretched

CFG = ExpertConfig(variant="parm_star", num_trajs=2)


@pytest.fixture(scope="module")
def scene():
    env = primer_env.parallel_env(scenario="random", num_drones=2, num_obstacles=2)
    obs, _ = env.reset(seed=3)
    return obs["drone_0"], Expert(CFG).solve(obs["drone_0"])


def test_cost_matches_the_experts_objective(scene):
    obs, label = scene
    assert label.ok
    scores = evaluate(obs, label.actions, CFG)
    np.testing.assert_allclose(scores.cost, label.costs, rtol=0.02)
    assert np.all(scores.collision == 0) and np.all(scores.violation == 0)


def test_the_expert_beats_noise_and_the_best_is_chosen(scene):
    obs, label = scene
    noise = np.random.default_rng(0).uniform(-0.3, 0.3, (4, 22))
    candidates = np.vstack([noise[:2], label.actions[:1], noise[2:]])
    assert evaluate(obs, candidates, CFG).best == 2
    np.testing.assert_array_equal(select(obs, candidates, CFG), label.actions[0])


def test_a_colliding_candidate_is_penalized():
    env = primer_env.parallel_env(scenario="single_trefoil", perception="oracle")
    obs, _ = env.reset(seed=0)
    obs = obs["drone_0"]
    # Hold every free control point at the (known) obstacle's current centre: a collision.
    ctrl = obs["obstacles"][0, :3] * 25.0  # the obstacle's centre now, frame f
    into = np.zeros(22)
    into[:15] = np.tile(ctrl, 5) / 25.0
    into[21] = -0.5
    hit = evaluate(obs, into[None], CFG)
    assert hit.collision[0] > 0 and hit.score[0] >= PENALTY * hit.collision[0]
    away = into.copy()
    away[:15] = np.tile(-ctrl / np.linalg.norm(ctrl), 5) / 25.0  # 1 m the other way
    assert evaluate(obs, away[None], CFG).collision[0] == 0


def test_bad_actions(scene):
    obs, _ = scene
    with pytest.raises(ValueError, match="shape"):
        evaluate(obs, np.zeros((0, 22)))
    with pytest.raises(ValueError, match="within"):
        evaluate(obs, np.full((1, 22), 2.0))


def test_a_too_fast_candidate_is_offered_slowed_down(scene):
    obs, label = scene
    fast = stretched(label.actions[:1], np.array([0.6]))  # 40 % less time: over the limits
    assert evaluate(obs, fast, CFG).violation[0] > 0
    chosen = select(obs, fast, CFG)
    assert chosen[21] > fast[0, 21]  # more time than proposed
    assert evaluate(obs, chosen[None], CFG).violation[0] < evaluate(obs, fast, CFG).violation[0]
    np.testing.assert_array_equal(chosen[:21], fast[0, :21])
