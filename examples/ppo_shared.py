"""Parameter-sharing PPO for the asynchronous UAV swarm, in one file (CleanRL style).

    python examples/ppo_shared.py --total-steps 4096
    tensorboard --logdir runs/ppo

One actor-critic (a small MLP over the flattened observation, a diagonal Gaussian policy) is
shared by every drone. The swarm is asynchronous: a drone's action is only used when the drone is
*decision-due* (``info["decision_due"] == 1``); otherwise it keeps flying its last plan. So the
learner takes a semi-Markov view:

* a transition starts when a drone is due: the observation, the action it sends, its log-prob
  and value;
* the env rewards of that drone are summed, discounted per step, until it is due again (or the
  episode ends): ``R = r_t + g r_{t+1} + ... + g^{k-1} r_{t+k-1}``, and the transition
  bootstraps with ``g^k V(next decision)``;
* GAE runs over each drone's chain of decisions with those per-transition discounts.

Transitions still in flight when a rollout ends are carried over to the next one (their log-prob
is the behaviour policy's, which PPO's ratio needs). Episodes end by truncation at ``max_time``
(bootstrapped with the value of the final observation) or by termination (no bootstrap).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn
from torch.distributions import Normal
from torch.utils.tensorboard import SummaryWriter

import primer_env
from primer_env.wrappers.flatten import FlattenObservation


@dataclass
class Args:
    total_steps: int = 4096
    """env steps (``step()`` calls of the parallel env, each moves every drone 0.1 s)"""
    num_steps: int = 512
    """env steps per rollout"""
    seed: int = 0
    scenario: str = "position_exchange"
    num_drones: int = 3
    num_obstacles: int = 2
    max_time: float = 10.0
    """episode length in simulated seconds"""
    learning_rate: float = 3e-4
    anneal_lr: bool = True
    gamma: float = 0.99
    """discount per env step (0.1 s)"""
    gae_lambda: float = 0.95
    """GAE lambda per decision"""
    update_epochs: int = 4
    num_minibatches: int = 4
    clip_coef: float = 0.2
    ent_coef: float = 0.0
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    reward_scale: float = 0.1
    """rewards are multiplied by this before learning (the logged returns are unscaled)"""
    hidden: int = 64
    logdir: str = ""
    """TensorBoard folder (default: runs/ppo/<run name>)"""


def parse_args() -> Args:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for field in dataclasses.fields(Args):
        flag = "--" + field.name.replace("_", "-")
        if field.type == "bool":
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, default=field.default)
        else:
            parser.add_argument(flag, type=type(field.default), default=field.default)
    return Args(**vars(parser.parse_args()))


def layer_init(layer: nn.Linear, std: float = math.sqrt(2), bias: float = 0.0) -> nn.Linear:
    nn.init.orthogonal_(layer.weight, std)
    nn.init.constant_(layer.bias, bias)
    return layer


class Agent(nn.Module):
    """Separate actor and critic MLPs; a state-independent log-std, as in CleanRL's ppo_continuous."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: int) -> None:
        super().__init__()
        self.critic = nn.Sequential(
            layer_init(nn.Linear(obs_dim, hidden)),
            nn.Tanh(),
            layer_init(nn.Linear(hidden, hidden)),
            nn.Tanh(),
            layer_init(nn.Linear(hidden, 1), std=1.0),
        )
        self.actor_mean = nn.Sequential(
            layer_init(nn.Linear(obs_dim, hidden)),
            nn.Tanh(),
            layer_init(nn.Linear(hidden, hidden)),
            nn.Tanh(),
            layer_init(nn.Linear(hidden, act_dim), std=0.01),
        )
        # A small initial spread: the action is a whole trajectory, and wild ones mostly collide.
        self.actor_logstd = nn.Parameter(torch.full((1, act_dim), -1.0))

    def get_value(self, x: torch.Tensor) -> torch.Tensor:
        return self.critic(x).squeeze(-1)

    def get_action_and_value(
        self, x: torch.Tensor, action: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        mean = self.actor_mean(x)
        dist = Normal(mean, self.actor_logstd.expand_as(mean).exp())
        if action is None:
            action = dist.sample()
        return action, dist.log_prob(action).sum(-1), dist.entropy().sum(-1), self.get_value(x)


@dataclass
class Pending:
    """A drone's decision whose outcome is still accumulating."""

    obs: np.ndarray
    action: np.ndarray
    logprob: float
    value: float
    reward: float = 0.0
    discount: float = 1.0  # gamma ** (steps since the decision)

    def close(self, next_value: float, chain_end: bool) -> Transition:
        """The finished transition, bootstrapped with the value of the state it led to."""
        return Transition(
            self.obs, self.action, self.logprob, self.value, self.reward, self.discount, next_value, chain_end
        )


@dataclass
class Transition:
    obs: np.ndarray
    action: np.ndarray
    logprob: float
    value: float
    reward: float
    discount: float
    next_value: float  # 0 after a termination
    chain_end: bool  # the GAE recursion stops here (episode end, or the last one in the buffer)


def compute_gae(chain: list[Transition], lam: float) -> np.ndarray:
    """Advantages of one drone's chain of decisions (oldest first)."""
    adv = np.zeros(len(chain))
    last = 0.0
    for j in reversed(range(len(chain))):
        tr = chain[j]
        delta = tr.reward + tr.discount * tr.next_value - tr.value
        last = delta + (0.0 if tr.chain_end else tr.discount * lam * last)
        adv[j] = last
    return adv


def main() -> None:
    args = parse_args()
    run_name = f"{args.scenario}__s{args.seed}__{int(time.time())}"
    writer = SummaryWriter(args.logdir or f"runs/ppo/{run_name}")
    table = "\n".join(f"|{k}|{v}|" for k, v in vars(args).items())
    writer.add_text("hyperparameters", f"|param|value|\n|-|-|\n{table}")

    rng = np.random.default_rng(args.seed)
    torch.manual_seed(args.seed)
    torch.set_num_threads(1)  # tiny networks: threads cost more than they bring

    env = FlattenObservation(
        primer_env.parallel_env(
            scenario=args.scenario,
            num_drones=args.num_drones,
            num_obstacles=args.num_obstacles,
            max_time=args.max_time,
        )
    )
    drones = env.possible_agents
    obs_dim = env.observation_space(drones[0]).shape[0]
    act_dim = env.action_space(drones[0]).shape[0]
    agent = Agent(obs_dim, act_dim, args.hidden)
    optimizer = torch.optim.Adam(agent.parameters(), lr=args.learning_rate, eps=1e-5)

    obs, infos = env.reset(seed=args.seed)
    pending: dict[str, Pending] = {}
    chains: dict[str, list[Transition]] = {a: [] for a in drones}
    episode_return = dict.fromkeys(drones, 0.0)
    episode_length = 0
    global_step = 0
    num_iterations = math.ceil(args.total_steps / args.num_steps)
    start = time.time()

    for iteration in range(1, num_iterations + 1):
        if args.anneal_lr:
            frac = 1.0 - (iteration - 1.0) / num_iterations
            optimizer.param_groups[0]["lr"] = frac * args.learning_rate
        for _ in range(min(args.num_steps, args.total_steps - global_step)):
            # Act for the decision-due drones only; the env ignores the others' actions anyway.
            due = [a for a in env.agents if infos[a]["decision_due"] > 0.5]
            actions = {}
            if due:
                x = torch.as_tensor(np.stack([obs[a] for a in due]))
                with torch.no_grad():
                    action, logprob, _, value = agent.get_action_and_value(x)
                for i, a in enumerate(due):
                    if a in pending:  # its previous decision ends here: bootstrap with this value
                        chains[a].append(pending.pop(a).close(float(value[i]), chain_end=False))
                    act = action[i].numpy()
                    pending[a] = Pending(obs[a], act, float(logprob[i]), float(value[i]))
                    # The Gaussian sample is what the log-prob describes; the env gets it clipped.
                    actions[a] = np.clip(act, -1.0, 1.0)

            obs, rewards, terms, truncs, infos = env.step(actions)
            global_step += 1
            episode_length += 1
            for a, r in rewards.items():
                episode_return[a] += r
                if a in pending:
                    pending[a].reward += pending[a].discount * r * args.reward_scale
                    pending[a].discount *= args.gamma

            if any(terms.values()) or any(truncs.values()):  # every drone ends together
                terminated = any(terms.values())
                with torch.no_grad():
                    final_values = agent.get_value(torch.as_tensor(np.stack([obs[a] for a in drones])))
                for i, a in enumerate(drones):
                    if a in pending:
                        next_value = 0.0 if terminated else float(final_values[i])
                        chains[a].append(pending.pop(a).close(next_value, chain_end=True))
                ret = float(np.mean(list(episode_return.values())))
                arrived = float(np.mean([infos[a]["arrived"] for a in drones]))
                writer.add_scalar("charts/episodic_return", ret, global_step)
                writer.add_scalar("charts/episodic_length", episode_length, global_step)
                writer.add_scalar("charts/arrived_fraction", arrived, global_step)
                for name, value in env.unwrapped.metrics().items():
                    if math.isfinite(value):
                        writer.add_scalar(f"metrics/{name}", value, global_step)
                print(f"step {global_step}: episodic_return {ret:.2f}, arrived {arrived:.2f}")
                episode_return = dict.fromkeys(drones, 0.0)
                episode_length = 0
                obs, infos = env.reset()

        # -- the batch: every finished decision; GAE stops at each chain's last finished one ----
        batch = []
        for a in drones:
            chain = chains[a]
            if chain:
                chain[-1].chain_end = True
                adv = compute_gae(chain, args.gae_lambda)
                batch += [(tr, adv[j]) for j, tr in enumerate(chain)]
            chains[a] = []
        writer.add_scalar("charts/decisions_per_rollout", len(batch), global_step)
        writer.add_scalar("charts/learning_rate", optimizer.param_groups[0]["lr"], global_step)
        if len(batch) < 2:
            continue  # nothing to learn from yet (tiny budgets)

        b_obs = torch.as_tensor(np.stack([tr.obs for tr, _ in batch]))
        b_actions = torch.as_tensor(np.stack([tr.action for tr, _ in batch]))
        b_logprobs = torch.tensor([tr.logprob for tr, _ in batch])
        b_values = torch.tensor([tr.value for tr, _ in batch])
        b_advantages = torch.tensor([adv for _, adv in batch], dtype=torch.float32)
        b_returns = b_advantages + b_values

        batch_size = len(batch)
        minibatch_size = max(1, batch_size // args.num_minibatches)
        clipfracs = []
        for _epoch in range(args.update_epochs):
            order = rng.permutation(batch_size)
            for begin in range(0, batch_size, minibatch_size):
                mb = order[begin : begin + minibatch_size]
                _, newlogprob, entropy, newvalue = agent.get_action_and_value(b_obs[mb], b_actions[mb])
                logratio = newlogprob - b_logprobs[mb]
                ratio = logratio.exp()
                with torch.no_grad():
                    approx_kl = ((ratio - 1) - logratio).mean()
                    clipfracs.append(((ratio - 1.0).abs() > args.clip_coef).float().mean().item())
                mb_adv = b_advantages[mb]
                if len(mb) > 1:
                    mb_adv = (mb_adv - mb_adv.mean()) / (mb_adv.std() + 1e-8)
                pg_loss = torch.max(
                    -mb_adv * ratio, -mb_adv * torch.clamp(ratio, 1 - args.clip_coef, 1 + args.clip_coef)
                ).mean()
                v_loss = 0.5 * ((newvalue - b_returns[mb]) ** 2).mean()
                entropy_loss = entropy.mean()
                loss = pg_loss - args.ent_coef * entropy_loss + v_loss * args.vf_coef
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
                optimizer.step()

        var_y = b_returns.var().item()
        explained_var = float("nan") if var_y == 0 else 1 - (b_returns - b_values).var().item() / var_y
        writer.add_scalar("losses/value_loss", v_loss.item(), global_step)
        writer.add_scalar("losses/policy_loss", pg_loss.item(), global_step)
        writer.add_scalar("losses/entropy", entropy_loss.item(), global_step)
        writer.add_scalar("losses/approx_kl", approx_kl.item(), global_step)
        writer.add_scalar("losses/clipfrac", float(np.mean(clipfracs)), global_step)
        writer.add_scalar("losses/explained_variance", explained_var, global_step)
        sps = int(global_step / (time.time() - start))
        writer.add_scalar("charts/SPS", sps, global_step)
        print(f"iteration {iteration}/{num_iterations}: {batch_size} decisions, SPS {sps}")

    env.close()
    writer.close()


if __name__ == "__main__":
    main()
