"""A random-policy rollout of the UAV swarm through TorchRL's PettingZoo wrapper.

    python examples/torchrl_random_rollout.py --steps 100 --max-time 5

TorchRL stacks ``drone_0 .. drone_{n-1}`` into one group, ``"drone"``: observations, actions,
rewards, dones and the numeric infos all get a leading drone dimension.
"""

from __future__ import annotations

import argparse
import warnings

from torchrl.envs.libs.pettingzoo import PettingZooWrapper
from torchrl.envs.utils import check_env_specs

import primer_env


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100, help="rollout length (env steps)")
    parser.add_argument("--max-time", type=float, default=5.0, help="episode length in simulated s")
    parser.add_argument("--num-drones", type=int, default=3)
    parser.add_argument("--num-obstacles", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    par_env = primer_env.parallel_env(
        scenario="position_exchange",
        num_drones=args.num_drones,
        num_obstacles=args.num_obstacles,
        max_time=args.max_time,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # TorchRL warns that it was tested with pettingzoo 1.24.3 only
        env = PettingZooWrapper(par_env, seed=args.seed)
    check_env_specs(env)

    # No policy: TorchRL samples uniform actions from the action spec. The episode ends every
    # max_time seconds and TorchRL resets it inside the rollout.
    td = env.rollout(max_steps=args.steps, break_when_any_done=False)
    nxt = td["next"]
    reward = nxt["drone", "reward"].squeeze(-1)  # (steps, drones)
    done = nxt["done"].squeeze(-1)
    due = nxt["drone", "info", "decision_due"]

    print(f"group map: {env.group_map}")
    print(f"observation keys: {sorted(nxt['drone', 'observation'].keys())}")
    print(f"steps: {td.batch_size[0]}  episodes ended: {int(done.sum())}")
    for i, agent in enumerate(env.group_map["drone"]):
        print(
            f"{agent}: reward {reward[:, i].sum().item():9.3f}  "
            f"decisions {int(due[:, i].sum())}  arrived {bool(nxt['drone', 'info', 'arrived'][-1, i])}"
        )
    print(f"done at the last step: {bool(done[-1])}  (truncated {bool(nxt['truncated'][-1])})")


if __name__ == "__main__":
    main()
