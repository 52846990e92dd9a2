"""Writes tests/golden/sac_update.npz: CleanRL's SAC update (sac_continuous_action.py) in
PyTorch for several global steps, from fixed initial weights, batches and noise.

Run with the bench environment's torch: .venv-bench/bin/python scripts/make_golden_sac.py
(./scripts/bench creates .venv-bench with torch). CI only reads the golden file.

The networks are CleanRL's SoftQNetwork and Actor at small sizes (obs 8, action 3, hidden
32; action_scale and action_bias not 1 and 0, so the squash's scale is exercised), the
optimizers CleanRL's: Adam(qf1 + qf2, q_lr), Adam(actor, policy_lr), Adam([log_alpha], q_lr)
with autotune and target entropy -|A|. `get_action` is CleanRL's with `normal.rsample()`
replaced by `mean + eps * std` for stored draws `eps` (what rsample computes from its own
draws). Per global step t: the critics' step on batch t (next-action draws eps_next[t]); when
t % policy_frequency == 0, policy_frequency actor steps (draws eps_pi[t, k]) each followed by
the α step (draws eps_alpha[t, k]); then the Polyak update of both targets. The file holds
the initial parameters, the batches and draws, and after each step every parameter, α and
the losses.
"""
import math
import os

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn, optim

OB, AC, H, B, STEPS = 8, 3, 32, 16, 4
GAMMA, TAU, POLICY_LR, Q_LR, POLICY_FREQUENCY = 0.99, 0.005, 3e-4, 1e-3, 2
LOG_STD_MAX, LOG_STD_MIN = 2, -5
SCALE = np.array([2.0, 0.5, 1.0], dtype=np.float32)
BIAS = np.array([0.0, 0.1, -0.25], dtype=np.float32)


class SoftQNetwork(nn.Module):
    def __init__(self):
        super().__init__()
        self.fc1 = nn.Linear(OB + AC, H)
        self.fc2 = nn.Linear(H, H)
        self.fc3 = nn.Linear(H, 1)

    def forward(self, x, a):
        x = torch.cat([x, a], 1)
        x = F.relu(self.fc1(x))
        x = F.relu(self.fc2(x))
        return self.fc3(x)


class Actor(nn.Module):
    def __init__(self):
        super().__init__()
        self.fc1 = nn.Linear(OB, H)
        self.fc2 = nn.Linear(H, H)
        self.fc_mean = nn.Linear(H, AC)
        self.fc_logstd = nn.Linear(H, AC)
        self.register_buffer("action_scale", torch.tensor(SCALE))
        self.register_buffer("action_bias", torch.tensor(BIAS))

    def forward(self, x):
        x = F.relu(self.fc1(x))
        x = F.relu(self.fc2(x))
        mean = self.fc_mean(x)
        log_std = self.fc_logstd(x)
        log_std = torch.tanh(log_std)
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (log_std + 1)
        return mean, log_std

    def get_action(self, x, eps):
        mean, log_std = self(x)
        std = log_std.exp()
        normal = torch.distributions.Normal(mean, std)
        x_t = mean + eps * std  # normal.rsample() with the stored draws
        y_t = torch.tanh(x_t)
        action = y_t * self.action_scale + self.action_bias
        log_prob = normal.log_prob(x_t)
        log_prob -= torch.log(self.action_scale * (1 - y_t.pow(2)) + 1e-6)
        log_prob = log_prob.sum(1, keepdim=True)
        return action, log_prob


def params(prefix, module):
    return {f"{prefix}.{k}": v.detach().numpy().copy() for k, v in module.named_parameters()}


def main():
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    actor, qf1, qf2 = Actor(), SoftQNetwork(), SoftQNetwork()
    qf1_target, qf2_target = SoftQNetwork(), SoftQNetwork()
    qf1_target.load_state_dict(qf1.state_dict())
    qf2_target.load_state_dict(qf2.state_dict())
    q_optimizer = optim.Adam(list(qf1.parameters()) + list(qf2.parameters()), lr=Q_LR)
    actor_optimizer = optim.Adam(list(actor.parameters()), lr=POLICY_LR)
    target_entropy = -float(AC)
    log_alpha = torch.zeros(1, requires_grad=True)
    alpha = log_alpha.exp().item()
    a_optimizer = optim.Adam([log_alpha], lr=Q_LR)

    out = {}
    for name, m in [("actor", actor), ("qf1", qf1), ("qf2", qf2)]:
        out.update({f"init.{k}": v for k, v in params(name, m).items()})
    f32 = lambda *shape: rng.normal(size=shape).astype(np.float32)
    batches = {
        "obs": f32(STEPS, B, OB), "next_obs": f32(STEPS, B, OB),
        "actions": np.clip(f32(STEPS, B, AC), -1, 1) * SCALE + BIAS,
        "rewards": f32(STEPS, B), "terminations": (rng.random((STEPS, B)) < 0.2).astype(np.float32),
    }
    noise = {"eps_next": f32(STEPS, B, AC), "eps_pi": f32(STEPS, POLICY_FREQUENCY, B, AC),
             "eps_alpha": f32(STEPS, POLICY_FREQUENCY, B, AC)}
    out.update({f"batch.{k}": v.astype(np.float32) for k, v in batches.items()})
    out.update({f"noise.{k}": v for k, v in noise.items()})
    t = lambda k, s: torch.tensor(batches[k][s])
    for step in range(STEPS):
        obs, next_obs, actions = t("obs", step), t("next_obs", step), t("actions", step)
        rewards, dones = t("rewards", step), t("terminations", step)
        with torch.no_grad():
            next_state_actions, next_state_log_pi = actor.get_action(
                next_obs, torch.tensor(noise["eps_next"][step]))
            qf1_next_target = qf1_target(next_obs, next_state_actions)
            qf2_next_target = qf2_target(next_obs, next_state_actions)
            min_qf_next_target = torch.min(qf1_next_target, qf2_next_target) - alpha * next_state_log_pi
            next_q_value = rewards.flatten() + (1 - dones.flatten()) * GAMMA * (min_qf_next_target).view(-1)
        qf1_a_values = qf1(obs, actions).view(-1)
        qf2_a_values = qf2(obs, actions).view(-1)
        qf1_loss = F.mse_loss(qf1_a_values, next_q_value)
        qf2_loss = F.mse_loss(qf2_a_values, next_q_value)
        qf_loss = qf1_loss + qf2_loss
        q_optimizer.zero_grad()
        qf_loss.backward()
        q_optimizer.step()
        actor_losses, alpha_losses = [], []
        if step % POLICY_FREQUENCY == 0:
            for k in range(POLICY_FREQUENCY):
                pi, log_pi = actor.get_action(obs, torch.tensor(noise["eps_pi"][step, k]))
                qf1_pi = qf1(obs, pi)
                qf2_pi = qf2(obs, pi)
                min_qf_pi = torch.min(qf1_pi, qf2_pi)
                actor_loss = ((alpha * log_pi) - min_qf_pi).mean()
                actor_optimizer.zero_grad()
                actor_loss.backward()
                actor_optimizer.step()
                with torch.no_grad():
                    _, log_pi = actor.get_action(obs, torch.tensor(noise["eps_alpha"][step, k]))
                alpha_loss = (-log_alpha.exp() * (log_pi + target_entropy)).mean()
                a_optimizer.zero_grad()
                alpha_loss.backward()
                a_optimizer.step()
                alpha = log_alpha.exp().item()
                actor_losses.append(actor_loss.item())
                alpha_losses.append(alpha_loss.item())
        for param, target_param in zip(qf1.parameters(), qf1_target.parameters()):
            target_param.data.copy_(TAU * param.data + (1 - TAU) * target_param.data)
        for param, target_param in zip(qf2.parameters(), qf2_target.parameters()):
            target_param.data.copy_(TAU * param.data + (1 - TAU) * target_param.data)
        for name, m in [("actor", actor), ("qf1", qf1), ("qf2", qf2), ("qf1_target", qf1_target),
                        ("qf2_target", qf2_target)]:
            out.update({f"step{step}.{k}": v for k, v in params(name, m).items()})
        out[f"step{step}.alpha"] = np.array([alpha], dtype=np.float64)
        out[f"step{step}.qf1_loss"] = np.array([qf1_loss.item()])
        out[f"step{step}.qf2_loss"] = np.array([qf2_loss.item()])
        out[f"step{step}.actor_loss"] = np.array(actor_losses or [math.nan])
        out[f"step{step}.alpha_loss"] = np.array(alpha_losses or [math.nan])
    path = os.path.join(os.path.dirname(__file__), "..", "tests", "golden", "sac_update.npz")
    np.savez(path, **out)
    print(f"wrote {os.path.normpath(path)} ({len(out)} arrays, torch {torch.__version__})")


if __name__ == "__main__":
    main()
