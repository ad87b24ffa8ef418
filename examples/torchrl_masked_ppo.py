"""TorchRL MAPPO on a macmarl env, with and without masking busy agent-steps in the actor loss.

Every TorchRL learner trains every agent at every micro-step. In a macro-action env the
action of a busy agent is ignored by the env, so its log-probability term in the PPO loss is
noise. ``MacroReady`` adds ``("agent", "ready")``; ``--mask`` restricts the actor's clipped
objective and entropy to ready agent-steps (the critic still fits every micro-step, and the
micro-level GAE already sums the rewards of the busy steps into the decision's advantage)::

    python examples/torchrl_masked_ppo.py --env bp6 --frames 60000           # unmasked
    python examples/torchrl_masked_ppo.py --env bp6 --frames 60000 --mask    # masked

On bp6 with 30K frames (seeds 0 and 1, one core of a Sapphire Rapids Xeon, ~2 min each) the
mean return of the last 5 batches was 17.7 / 19.0 unmasked and 21.4 / 22.1 masked. Needs
``pip install -e '.[torchrl]'``. Prints one line per batch: frames, mean episode
return of the batch's finished episodes, and the share of agent-steps that are ready.
"""

from __future__ import annotations

import argparse
import warnings

import torch
from tensordict.nn import TensorDictModule
from torch import nn
try:
    from torchrl.collectors import Collector
except ImportError:  # torchrl < 0.12 (BenchMARL's pin)
    from torchrl.collectors import SyncDataCollector as Collector
from torchrl.data import LazyTensorStorage, ReplayBuffer, SamplerWithoutReplacement
from torchrl.modules import MaskedCategorical, MultiAgentMLP, ProbabilisticActor
from torchrl.objectives import ClipPPOLoss, ValueEstimators

from macmarl.integrations.torchrl import make_torchrl_env


def build(env, hidden: int):
    n_agents = env.n_agents if hasattr(env, "n_agents") else len(env.group_map["agent"])
    obs_dim = env.observation_spec["agent", "observation"].shape[-1]
    n_actions = env.full_action_spec["agent", "action"].space.n
    actor_net = MultiAgentMLP(obs_dim, n_actions, n_agents, centralized=False, share_params=True,
                              depth=2, num_cells=hidden, activation_class=nn.Tanh)
    actor = ProbabilisticActor(
        TensorDictModule(actor_net, in_keys=[("agent", "observation")], out_keys=[("agent", "logits")]),
        in_keys={"logits": ("agent", "logits"), "mask": ("agent", "action_mask")},
        out_keys=[("agent", "action")], distribution_class=MaskedCategorical, return_log_prob=True,
        spec=env.full_action_spec["agent", "action"])
    critic_net = MultiAgentMLP(obs_dim, 1, n_agents, centralized=True, share_params=True, depth=2,
                               num_cells=hidden, activation_class=nn.Tanh)
    critic = TensorDictModule(critic_net, in_keys=[("agent", "observation")], out_keys=[("agent", "state_value")])
    return actor, critic


def masked_mean(x: torch.Tensor, ready: torch.Tensor) -> torch.Tensor:
    w = ready.to(x.dtype).reshape(x.shape)
    return (x * w).sum() / w.sum().clamp_min(1.0)


def train(env_name: str, frames: int, mask: bool, seed: int, batch: int = 2000, epochs: int = 4,
          minibatch: int = 500, hidden: int = 64, lr: float = 3e-4, gamma: float = 0.98) -> list[tuple[int, float]]:
    torch.manual_seed(seed)
    env = make_torchrl_env(env_name)
    env.set_seed(seed)
    actor, critic = build(env, hidden)
    loss_module = ClipPPOLoss(actor, critic, clip_epsilon=0.2, entropy_coeff=0.01, normalize_advantage=False,
                              reduction="none")
    loss_module.set_keys(reward=("agent", "reward"), action=("agent", "action"), value=("agent", "state_value"),
                         done=("agent", "done"), terminated=("agent", "terminated"))
    loss_module.make_value_estimator(ValueEstimators.GAE, gamma=gamma, lmbda=0.95)
    optim = torch.optim.Adam(loss_module.parameters(), lr)
    collector = Collector(env, actor, frames_per_batch=batch, total_frames=frames, device="cpu")
    buffer = ReplayBuffer(storage=LazyTensorStorage(batch), sampler=SamplerWithoutReplacement(), batch_size=minibatch)
    curve, seen = [], 0
    for data in collector:
        seen += data.numel()
        with torch.no_grad():
            loss_module.value_estimator(data, params=loss_module.critic_network_params,
                                        target_params=loss_module.target_critic_network_params)
        done = data["next", "done"].reshape(-1)
        team = data["next", "agent", "reward"][..., 0, 0]  # the team reward, the same for every agent
        ends = done.nonzero().reshape(-1).tolist()
        returns, start = [], 0
        for end in ends:
            returns.append(float(team[start:end + 1].sum()))
            start = end + 1
        ready = data["agent", "ready"]
        curve.append((seen, sum(returns) / len(returns) if returns else float("nan")))
        print(f"frames {seen:7d}  return {curve[-1][1]:8.2f}  ready share {ready.float().mean():.3f}", flush=True)
        buffer.extend(data.reshape(-1))
        for _ in range(epochs):
            for _ in range(batch // minibatch):
                sample = buffer.sample()
                out = loss_module(sample)
                ready_mb = sample["agent", "ready"]
                if mask:
                    actor_loss = masked_mean(out["loss_objective"], ready_mb) + masked_mean(out["loss_entropy"], ready_mb)
                else:
                    actor_loss = out["loss_objective"].mean() + out["loss_entropy"].mean()
                loss = actor_loss + out["loss_critic"].mean()
                optim.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(loss_module.parameters(), 1.0)
                optim.step()
        collector.update_policy_weights_()
    return curve


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="bp6")
    parser.add_argument("--frames", type=int, default=60000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--mask", action="store_true", help="drop busy agent-steps from the actor loss")
    parser.add_argument("--threads", type=int, default=1,
                        help="torch threads (default 1, as macmarl-train's train.torch_threads: small networks "
                             "run slower on more threads of a busy machine)")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    warnings.filterwarnings("ignore", message="PettingZoo in TorchRL is tested")
    curve = train(args.env, args.frames, args.mask, args.seed)
    tail = [r for _, r in curve[-5:] if r == r]
    print(f"{'masked' if args.mask else 'unmasked'}: mean return of the last 5 batches "
          f"{sum(tail) / max(len(tail), 1):.2f}")


if __name__ == "__main__":
    main()
