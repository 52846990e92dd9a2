"""CleanRL's sac_continuous_action.py in PyTorch on Gymnasium's env, timed: the anchor of
`./scripts/bench sac`. The algorithm as CleanRL writes it (its networks, optimizers, update
and defaults; one env, uniform random actions before learning_starts), on the CPU with every
core torch uses by default; prints the env steps per second of the learning phase.

usage: torch_sac.py ENV_ID TOTAL_STEPS LEARNING_STARTS
"""
import sys
import time

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
import torch.optim as optim

LOG_STD_MAX, LOG_STD_MIN = 2, -5


class SoftQNetwork(nn.Module):
    def __init__(self, env):
        super().__init__()
        self.fc1 = nn.Linear(np.prod(env.observation_space.shape) + np.prod(env.action_space.shape), 256)
        self.fc2 = nn.Linear(256, 256)
        self.fc3 = nn.Linear(256, 1)

    def forward(self, x, a):
        x = torch.cat([x, a], 1)
        x = F.relu(self.fc1(x))
        x = F.relu(self.fc2(x))
        return self.fc3(x)


class Actor(nn.Module):
    def __init__(self, env):
        super().__init__()
        self.fc1 = nn.Linear(np.prod(env.observation_space.shape), 256)
        self.fc2 = nn.Linear(256, 256)
        self.fc_mean = nn.Linear(256, np.prod(env.action_space.shape))
        self.fc_logstd = nn.Linear(256, np.prod(env.action_space.shape))
        self.register_buffer("action_scale", torch.tensor(
            (env.action_space.high - env.action_space.low) / 2.0, dtype=torch.float32))
        self.register_buffer("action_bias", torch.tensor(
            (env.action_space.high + env.action_space.low) / 2.0, dtype=torch.float32))

    def forward(self, x):
        x = F.relu(self.fc1(x))
        x = F.relu(self.fc2(x))
        mean = self.fc_mean(x)
        log_std = torch.tanh(self.fc_logstd(x))
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (log_std + 1)
        return mean, log_std

    def get_action(self, x):
        mean, log_std = self(x)
        std = log_std.exp()
        normal = torch.distributions.Normal(mean, std)
        x_t = normal.rsample()
        y_t = torch.tanh(x_t)
        action = y_t * self.action_scale + self.action_bias
        log_prob = normal.log_prob(x_t)
        log_prob -= torch.log(self.action_scale * (1 - y_t.pow(2)) + 1e-6)
        log_prob = log_prob.sum(1, keepdim=True)
        mean = torch.tanh(mean) * self.action_scale + self.action_bias
        return action, log_prob, mean


def main(env_id: str, total: int, learning_starts: int) -> None:
    gamma, tau, batch_size, policy_lr, q_lr, policy_frequency = 0.99, 0.005, 256, 3e-4, 1e-3, 2
    torch.manual_seed(1)
    env = gym.make(env_id)
    env.action_space.seed(1)
    actor, qf1, qf2 = Actor(env), SoftQNetwork(env), SoftQNetwork(env)
    qf1_target, qf2_target = SoftQNetwork(env), SoftQNetwork(env)
    qf1_target.load_state_dict(qf1.state_dict())
    qf2_target.load_state_dict(qf2.state_dict())
    q_optimizer = optim.Adam(list(qf1.parameters()) + list(qf2.parameters()), lr=q_lr)
    actor_optimizer = optim.Adam(list(actor.parameters()), lr=policy_lr)
    target_entropy = -torch.prod(torch.Tensor(env.action_space.shape)).item()
    log_alpha = torch.zeros(1, requires_grad=True)
    alpha = log_alpha.exp().item()
    a_optimizer = optim.Adam([log_alpha], lr=q_lr)
    ob, ac = env.observation_space.shape[0], env.action_space.shape[0]
    # A plain array buffer (Stable-Baselines3's ReplayBuffer, which CleanRL uses, stores the same).
    buf = {k: np.zeros((total, n), dtype=np.float32) for k, n in
           [("obs", ob), ("next_obs", ob), ("actions", ac), ("rewards", 1), ("dones", 1)]}
    obs, _ = env.reset(seed=1)
    start = None
    for global_step in range(total):
        if global_step == learning_starts + 1:
            start = time.perf_counter()
        if global_step < learning_starts:
            action = env.action_space.sample()
        else:
            action, _, _ = actor.get_action(torch.Tensor(obs).unsqueeze(0))
            action = action.detach().numpy()[0]
        next_obs, reward, terminated, truncated, _ = env.step(action)
        for k, v in [("obs", obs), ("next_obs", next_obs), ("actions", action), ("rewards", reward),
                     ("dones", float(terminated))]:
            buf[k][global_step] = v
        obs = env.reset()[0] if terminated or truncated else next_obs
        if global_step > learning_starts:
            idx = np.random.randint(0, global_step + 1, size=batch_size)
            o, no, a, r, d = (torch.tensor(buf[k][idx]) for k in ("obs", "next_obs", "actions", "rewards", "dones"))
            with torch.no_grad():
                next_state_actions, next_state_log_pi, _ = actor.get_action(no)
                qf1_next_target = qf1_target(no, next_state_actions)
                qf2_next_target = qf2_target(no, next_state_actions)
                min_qf_next_target = torch.min(qf1_next_target, qf2_next_target) - alpha * next_state_log_pi
                next_q_value = r.flatten() + (1 - d.flatten()) * gamma * (min_qf_next_target).view(-1)
            qf1_a_values = qf1(o, a).view(-1)
            qf2_a_values = qf2(o, a).view(-1)
            qf_loss = F.mse_loss(qf1_a_values, next_q_value) + F.mse_loss(qf2_a_values, next_q_value)
            q_optimizer.zero_grad()
            qf_loss.backward()
            q_optimizer.step()
            if global_step % policy_frequency == 0:
                for _ in range(policy_frequency):
                    pi, log_pi, _ = actor.get_action(o)
                    min_qf_pi = torch.min(qf1(o, pi), qf2(o, pi))
                    actor_loss = ((alpha * log_pi) - min_qf_pi).mean()
                    actor_optimizer.zero_grad()
                    actor_loss.backward()
                    actor_optimizer.step()
                    with torch.no_grad():
                        _, log_pi, _ = actor.get_action(o)
                    alpha_loss = (-log_alpha.exp() * (log_pi + target_entropy)).mean()
                    a_optimizer.zero_grad()
                    alpha_loss.backward()
                    a_optimizer.step()
                    alpha = log_alpha.exp().item()
            for param, target_param in zip(qf1.parameters(), qf1_target.parameters()):
                target_param.data.copy_(tau * param.data + (1 - tau) * target_param.data)
            for param, target_param in zip(qf2.parameters(), qf2_target.parameters()):
                target_param.data.copy_(tau * param.data + (1 - tau) * target_param.data)
    seconds = time.perf_counter() - start
    steps = total - learning_starts - 1
    print(f"pytorch CleanRL SAC ({torch.get_num_threads()} threads): {steps} learning steps in "
          f"{seconds:.2f} s, {steps / seconds:.1f} steps/s")


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]))
