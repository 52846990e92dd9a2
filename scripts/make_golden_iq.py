"""Writes tests/golden/iq_update.npz: IQ-Learn's update on MuJoCo (Div99/IQ-Learn's
train_iq.py `iq_update` and `iq_update_critic`, iq.py's `iq_loss`, agent/sac.py's `getV`,
`get_targetV` and `update_actor_and_alpha`) in PyTorch for several steps, from fixed initial
weights, batches and draws, for both of its MuJoCo losses (`v0` and `value`, each with
`method.regularize=True`, alpha 0.5). `scripts/benchmarks/torch_iq.py` times the same update.

Run with the bench environment's torch: .venv-bench/bin/python scripts/make_golden_iq.py
(./scripts/bench creates .venv-bench with torch). CI only reads the golden file.

The networks are SAC's learner's (CleanRL's SoftQNetwork and Actor, the ones mjil trains; the
authors' SingleQCritic is the same MLP, their DiagGaussianActor the same trunk, heads and log-std
bounds, its log-prob without CleanRL's 1e-6) at small sizes (obs 8, action 3, hidden 32;
action_scale and action_bias not 1 and 0). `rsample` is `mean + eps * std` on stored draws, in
the order the update asks for them: V(obs) (eps_v), V'(next_obs) (eps_next), V(expert obs) for
`v0` (eps_v0), the actor step (eps_pi). A batch is B policy rows then B expert rows
(get_concat_samples); the temperature is fixed (learn_temp false, init_temp 1e-2); the target
critic gives V(s') (train.use_target) and follows by Polyak averaging every step.
"""
import os

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn, optim

OB, AC, H, B, STEPS = 8, 3, 32, 8, 3
GAMMA, TAU, ACTOR_LR, CRITIC_LR, INIT_TEMP, METHOD_ALPHA = 0.99, 0.005, 3e-5, 3e-4, 1e-2, 0.5
LOG_STD_MAX, LOG_STD_MIN = 2, -5
SCALE = np.array([2.0, 0.5, 1.0], dtype=np.float32)
BIAS = np.array([0.0, 0.1, -0.25], dtype=np.float32)


class SoftQNetwork(nn.Module):
    def __init__(self, ob, ac, h):
        super().__init__()
        self.fc1 = nn.Linear(ob + ac, h)
        self.fc2 = nn.Linear(h, h)
        self.fc3 = nn.Linear(h, 1)

    def forward(self, x, a):
        x = torch.cat([x, a], 1)
        x = F.relu(self.fc1(x))
        x = F.relu(self.fc2(x))
        return self.fc3(x)


class Actor(nn.Module):
    def __init__(self, ob, ac, h, scale, bias):
        super().__init__()
        self.fc1 = nn.Linear(ob, h)
        self.fc2 = nn.Linear(h, h)
        self.fc_mean = nn.Linear(h, ac)
        self.fc_logstd = nn.Linear(h, ac)
        self.register_buffer("action_scale", torch.tensor(scale))
        self.register_buffer("action_bias", torch.tensor(bias))

    def sample(self, x, eps):
        x = F.relu(self.fc1(x))
        x = F.relu(self.fc2(x))
        mean = self.fc_mean(x)
        log_std = torch.tanh(self.fc_logstd(x))
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (log_std + 1)
        std = log_std.exp()
        normal = torch.distributions.Normal(mean, std)
        x_t = mean + eps * std
        y_t = torch.tanh(x_t)
        action = y_t * self.action_scale + self.action_bias
        log_prob = normal.log_prob(x_t)
        log_prob -= torch.log(self.action_scale * (1 - y_t.pow(2)) + 1e-6)
        return action, log_prob.sum(1, keepdim=True)


class Learner:
    """The networks and optimizers of IQ-Learn's SAC agent (agent/sac.py) at the given sizes."""

    def __init__(self, ob, ac, h, scale, bias):
        self.actor = Actor(ob, ac, h, scale, bias)
        self.critic, self.critic_target = SoftQNetwork(ob, ac, h), SoftQNetwork(ob, ac, h)
        self.critic_target.load_state_dict(self.critic.state_dict())
        self.alpha = torch.tensor(np.log(INIT_TEMP)).exp()
        self.actor_optimizer = optim.Adam(self.actor.parameters(), lr=ACTOR_LR, betas=(0.9, 0.999))
        self.critic_optimizer = optim.Adam(self.critic.parameters(), lr=CRITIC_LR, betas=(0.9, 0.999))

    def update(self, loss_kind, obs, next_obs, action, done, eps):
        """One `iq_update` on a batch of policy rows then as many expert rows; `eps(name)`
        gives the stored draws. Returns the losses and the recovered reward."""
        actor, critic, critic_target, alpha = self.actor, self.critic, self.critic_target, self.alpha
        n = obs.shape[0]
        is_expert = torch.cat([torch.zeros(n // 2, 1, dtype=torch.bool),
                               torch.ones(n // 2, 1, dtype=torch.bool)])
        # iq_update_critic
        a, lp = actor.sample(obs, eps("eps_v"))
        current_V = critic(obs, a) - alpha.detach() * lp
        with torch.no_grad():
            a2, lp2 = actor.sample(next_obs, eps("eps_next"))
            next_V = critic_target(next_obs, a2) - alpha.detach() * lp2
        current_Q = critic(obs, action)
        # iq_loss (div unset: phi_grad = 1)
        y = (1 - done) * GAMMA * next_V
        reward = (current_Q - y)[is_expert]
        loss = -(1 * reward).mean()
        softq_loss = loss.item()
        if loss_kind == "v0":
            a0, lp0 = actor.sample(obs[is_expert.squeeze(1), ...], eps("eps_v0"))
            v0 = (critic(obs[is_expert.squeeze(1), ...], a0) - alpha.detach() * lp0).mean()
            second = (1 - GAMMA) * v0
        else:
            second = (current_V - y).mean()
        loss += second
        y = (1 - done) * GAMMA * next_V
        reward = current_Q - y
        chi2_loss = 1 / (4 * METHOD_ALPHA) * (reward ** 2).mean()
        loss += chi2_loss
        self.critic_optimizer.zero_grad()
        loss.backward()
        self.critic_optimizer.step()
        # update_actor_and_alpha on the policy and expert observations
        pa, plp = actor.sample(obs, eps("eps_pi"))
        actor_loss = (alpha.detach() * plp - critic(obs, pa)).mean()
        self.actor_optimizer.zero_grad()
        actor_loss.backward()
        self.actor_optimizer.step()
        # soft_update(critic, critic_target, tau)
        for param, target_param in zip(critic.parameters(), critic_target.parameters()):
            target_param.data.copy_(TAU * param.data + (1 - TAU) * target_param.data)
        return {"softq_loss": softq_loss, "second_loss": second.item(),
                "regularize_loss": chi2_loss.item(), "total_loss": loss.item(),
                "actor_loss": actor_loss.item(), "recovered_reward": reward.detach().numpy().reshape(-1)}


def params(prefix, module):
    return {f"{prefix}.{k}": v.detach().numpy().copy() for k, v in module.named_parameters()}


def run(loss_kind, seed, out):
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    learner = Learner(OB, AC, H, SCALE, BIAS)
    p = f"{loss_kind}."
    for name, m in [("actor", learner.actor), ("critic", learner.critic)]:
        out.update({f"{p}init.{k}": v for k, v in params(name, m).items()})
    f32 = lambda *shape: rng.normal(size=shape).astype(np.float32)
    n = 2 * B
    batches = {
        "obs": f32(STEPS, n, OB), "next_obs": f32(STEPS, n, OB),
        "actions": np.clip(f32(STEPS, n, AC), -1, 1) * SCALE + BIAS,
        "terminations": (rng.random((STEPS, n)) < 0.2).astype(np.float32),
    }
    noise = {"eps_v": f32(STEPS, n, AC), "eps_next": f32(STEPS, n, AC),
             "eps_v0": f32(STEPS, B, AC), "eps_pi": f32(STEPS, n, AC)}
    out.update({f"{p}batch.{k}": v.astype(np.float32) for k, v in batches.items()})
    out.update({f"{p}noise.{k}": v for k, v in noise.items()})
    for step in range(STEPS):
        t = lambda k: torch.tensor(batches[k][step])
        losses = learner.update(loss_kind, t("obs"), t("next_obs"), t("actions"),
                                t("terminations").unsqueeze(1), lambda k: torch.tensor(noise[k][step]))
        for name, m in [("actor", learner.actor), ("critic", learner.critic),
                        ("critic_target", learner.critic_target)]:
            out.update({f"{p}step{step}.{k}": v for k, v in params(name, m).items()})
        for k, v in losses.items():
            out[f"{p}step{step}.{k}"] = v.copy() if k == "recovered_reward" else np.array([v])


def main():
    out = {}
    run("v0", 0, out)
    run("value", 1, out)
    path = os.path.join(os.path.dirname(__file__), "..", "tests", "golden", "iq_update.npz")
    np.savez(path, **out)
    print(f"wrote {os.path.normpath(path)} ({len(out)} arrays, torch {torch.__version__})")


if __name__ == "__main__":
    main()
