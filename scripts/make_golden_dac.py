"""Writes tests/golden/dac_update.npz: DAC's update on SAC's learner in PyTorch for several
global steps, from fixed initial weights, batches and draws, for both of DAC's rewards (airl:
the discriminator's logit; gail: -log(1 - sigmoid(D) + 1e-8)).

Run with the bench environment's torch: .venv-bench/bin/python scripts/make_golden_dac.py
(./scripts/bench creates .venv-bench with torch). CI only reads the golden file.

The discriminator is google-research dac/gail.py's (two tanh layers, a linear logit; here
16 units): per step, GAN's modified discriminator loss (expert rows label 1, policy rows 0,
sigmoid cross-entropy means; DAC's subsampling weights are 1) plus lambd = 10 times
mean((|grad_x D(x_hat)| - 1)^2) at x_hat = mix * policy + (1 - mix) * expert, one Adam step
(lr 1e-3). Then SAC's update (CleanRL's networks and order, as scripts/make_golden_sac.py,
autotuned alpha, policy_frequency 2) on another batch whose rewards are the updated
discriminator's, with dac/ddpg_td3.py's absorbing-state rules: observations carry the
indicator column (1: absorbing) that the critics and the discriminator see and the actor
does not; nothing is masked as done; at an absorbing next state the next action is zero
(a_mask) and, SAC's addition, so is its log-probability; the actor and alpha steps skip the
absorbing rows (their draws are the first n_valid rows of eps_pi and eps_alpha).
"""
import os

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn, optim

from make_golden_iq import Actor, SoftQNetwork

OB, AC, H, DH, B, STEPS = 8, 3, 32, 16, 16, 4
GAMMA, TAU, POLICY_LR, Q_LR, DISC_LR, LAMBD, POLICY_FREQUENCY = 0.99, 0.005, 3e-4, 1e-3, 1e-3, 10.0, 2
SCALE = np.array([2.0, 0.5, 1.0], dtype=np.float32)
BIAS = np.array([0.0, 0.1, -0.25], dtype=np.float32)


class Discriminator(nn.Module):
    def __init__(self, inp, h):
        super().__init__()
        self.fc1, self.fc2, self.fc3 = nn.Linear(inp, h), nn.Linear(h, h), nn.Linear(h, 1)
        for fc in (self.fc1, self.fc2, self.fc3):
            nn.init.orthogonal_(fc.weight)
            nn.init.zeros_(fc.bias)

    def forward(self, x):
        return self.fc3(torch.tanh(self.fc2(torch.tanh(self.fc1(x)))))


def reward(kind, d):
    if kind == "airl":
        return d
    return -torch.log(1 - torch.sigmoid(d) + 1e-8)


def discriminator_step(disc, opt, expert, policy, mix):
    expert_output, policy_output = disc(expert), disc(policy)
    gan_loss = (F.binary_cross_entropy_with_logits(expert_output, torch.ones_like(expert_output))
                + F.binary_cross_entropy_with_logits(policy_output, torch.zeros_like(policy_output)))
    inter = (mix * policy + (1 - mix) * expert).requires_grad_(True)
    grad = torch.autograd.grad(disc(inter).sum(), inter, create_graph=True)[0]
    grad_penalty = ((grad.norm(dim=-1) - 1) ** 2).mean()
    loss = gan_loss + LAMBD * grad_penalty
    opt.zero_grad()
    loss.backward()
    opt.step()
    return {"gan_loss": gan_loss.item(), "grad_penalty": grad_penalty.item(),
            "expert_output": expert_output.mean().item(), "policy_output": policy_output.mean().item()}


def states(rng, n, absorbing_share):
    """n stored observations (indicator last), about absorbing_share of them absorbing."""
    x = rng.normal(size=(n, OB + 1)).astype(np.float32)
    x[:, OB] = 0
    absorbing = rng.random(n) < absorbing_share
    x[absorbing] = 0
    x[absorbing, OB] = 1
    return x, absorbing


def actions(rng, n, absorbing):
    a = (np.clip(rng.normal(size=(n, AC)), -1, 1) * SCALE + BIAS).astype(np.float32)
    a[absorbing] = 0
    return a


def params(prefix, module):
    return {f"{prefix}.{k}": v.detach().numpy().copy() for k, v in module.named_parameters()}


class Learner:
    """DAC's networks and optimizers at the given sizes: CleanRL's SAC (autotuned alpha) with
    critics on the indicator column, and the discriminator."""

    def __init__(self, ob, ac, h, dh, scale, bias):
        self.ob = ob
        self.actor = Actor(ob, ac, h, scale, bias)
        self.qf1, self.qf2 = SoftQNetwork(ob + 1, ac, h), SoftQNetwork(ob + 1, ac, h)
        self.qf1_target, self.qf2_target = SoftQNetwork(ob + 1, ac, h), SoftQNetwork(ob + 1, ac, h)
        self.qf1_target.load_state_dict(self.qf1.state_dict())
        self.qf2_target.load_state_dict(self.qf2.state_dict())
        self.disc = Discriminator(ob + 1 + ac, dh)
        self.q_optimizer = optim.Adam(list(self.qf1.parameters()) + list(self.qf2.parameters()), lr=Q_LR)
        self.actor_optimizer = optim.Adam(list(self.actor.parameters()), lr=POLICY_LR)
        self.disc_optimizer = optim.Adam(list(self.disc.parameters()), lr=DISC_LR)
        self.log_alpha = torch.zeros(1, requires_grad=True)
        self.alpha = self.log_alpha.exp().item()
        self.a_optimizer = optim.Adam([self.log_alpha], lr=Q_LR)
        self.target_entropy = -float(ac)

    def update(self, step, kind, t):
        """Global step `step` on the batches and draws `t` (the golden file's names)."""
        ob, actor, qf1, qf2 = self.ob, self.actor, self.qf1, self.qf2
        losses = discriminator_step(self.disc, self.disc_optimizer, t["disc_expert"],
                                    t["disc_policy"], t["mix"])
        obs, next_obs, act = t["obs"], t["next_obs"], t["actions"]
        with torch.no_grad():
            rewards = reward(kind, self.disc(torch.cat([obs, act], 1))).view(-1)
            a_mask = (next_obs[:, ob:] == 0).float()
            next_a, next_log_pi = actor.sample(next_obs[:, :ob], t["eps_next"])
            next_a, next_log_pi = next_a * a_mask, next_log_pi * a_mask
            min_next = (torch.min(self.qf1_target(next_obs, next_a), self.qf2_target(next_obs, next_a))
                        - self.alpha * next_log_pi)
            next_q_value = rewards + GAMMA * min_next.view(-1)
        qf1_loss = F.mse_loss(qf1(obs, act).view(-1), next_q_value)
        qf2_loss = F.mse_loss(qf2(obs, act).view(-1), next_q_value)
        self.q_optimizer.zero_grad()
        (qf1_loss + qf2_loss).backward()
        self.q_optimizer.step()
        losses.update({"qf1_loss": qf1_loss.item(), "qf2_loss": qf2_loss.item(),
                       "rewards": rewards.numpy().copy()})
        valid = obs[:, ob] == 0
        n = int(valid.sum())
        if step % POLICY_FREQUENCY == 0 and n > 0:
            po = obs[valid]
            for k in range(POLICY_FREQUENCY):
                pi, log_pi = actor.sample(po[:, :ob], t["eps_pi"][k, :n])
                actor_loss = (self.alpha * log_pi - torch.min(qf1(po, pi), qf2(po, pi))).mean()
                self.actor_optimizer.zero_grad()
                actor_loss.backward()
                self.actor_optimizer.step()
                with torch.no_grad():
                    _, log_pi = actor.sample(po[:, :ob], t["eps_alpha"][k, :n])
                alpha_loss = (-self.log_alpha.exp() * (log_pi + self.target_entropy)).mean()
                self.a_optimizer.zero_grad()
                alpha_loss.backward()
                self.a_optimizer.step()
                self.alpha = self.log_alpha.exp().item()
            losses.update({"actor_loss": actor_loss.item(), "alpha_loss": alpha_loss.item()})
        for q, target in [(qf1, self.qf1_target), (qf2, self.qf2_target)]:
            for param, target_param in zip(q.parameters(), target.parameters()):
                target_param.data.copy_(TAU * param.data + (1 - TAU) * target_param.data)
        losses["n_valid"] = n
        return losses


def run(kind, seed, out):
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    learner = Learner(OB, AC, H, DH, SCALE, BIAS)
    p = f"{kind}."
    for name, m in [("actor", learner.actor), ("qf1", learner.qf1), ("qf2", learner.qf2),
                    ("disc", learner.disc)]:
        out.update({f"{p}init.{k}": v for k, v in params(name, m).items()})
    f32 = lambda *shape: rng.normal(size=shape).astype(np.float32)
    for step in range(STEPS):
        policy_obs, pa = states(rng, B, 0.2)
        expert_obs, ea = states(rng, B, 0.1)
        obs, absorbing = states(rng, B, 0.25)
        next_obs, next_absorbing = states(rng, B, 0.25)
        next_obs[absorbing] = obs[absorbing]
        batch = {"disc_policy": np.concatenate([policy_obs, actions(rng, B, pa)], 1),
                 "disc_expert": np.concatenate([expert_obs, actions(rng, B, ea)], 1),
                 "mix": rng.random((B, 1)).astype(np.float32),
                 "obs": obs, "next_obs": next_obs, "actions": actions(rng, B, absorbing)}
        noise = {"eps_next": f32(B, AC), "eps_pi": f32(POLICY_FREQUENCY, B, AC),
                 "eps_alpha": f32(POLICY_FREQUENCY, B, AC)}
        out.update({f"{p}step{step}.batch.{k}": v for k, v in batch.items()})
        out.update({f"{p}step{step}.noise.{k}": v for k, v in noise.items()})
        losses = learner.update(step, kind, {k: torch.tensor(v) for k, v in {**batch, **noise}.items()})
        for name, m in [("actor", learner.actor), ("qf1", learner.qf1), ("qf2", learner.qf2),
                        ("qf1_target", learner.qf1_target), ("qf2_target", learner.qf2_target),
                        ("disc", learner.disc)]:
            out.update({f"{p}step{step}.{k}": v for k, v in params(name, m).items()})
        out[f"{p}step{step}.alpha"] = np.array([learner.alpha])
        for k, v in losses.items():
            out[f"{p}step{step}.{k}"] = v if k == "rewards" else np.array([v])


def main():
    out = {}
    run("airl", 0, out)
    run("gail", 1, out)
    path = os.path.join(os.path.dirname(__file__), "..", "tests", "golden", "dac_update.npz")
    np.savez(path, **out)
    print(f"wrote {os.path.normpath(path)} ({len(out)} arrays, torch {torch.__version__})")


if __name__ == "__main__":
    main()
