# Typed signatures of mjil._api for type checkers and IDEs. The training functions' blocks are
# written from the settings declarations by ./scripts/docs (`mjil docs --write`); the suite
# checks they are current. The rest follows _api.py by hand.
import os
from pathlib import Path
from typing import Any, Callable, Literal, NamedTuple

import gymnasium as gym
import numpy as np

def make(env_id: str, **kwargs: Any) -> gym.Env: ...

class Expert:
    obs_dim: int
    act_dim: int
    path: Path
    def __init__(self, path: str | os.PathLike[str]) -> None: ...
    def __call__(self, obs: Any) -> np.ndarray: ...
    def get_action(self, obs: Any) -> np.ndarray: ...

def load_expert(path: str | os.PathLike[str]) -> Expert: ...

class Policy:
    history_len: int
    obs_dim: int
    act_dim: int
    loss: str
    path: Path
    def __init__(self, native: Any) -> None: ...
    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Policy: ...
    def __call__(self, obs: Any) -> np.ndarray: ...
    def get_action(self, obs: Any) -> np.ndarray: ...
    def act_history(self, observations: Any) -> np.ndarray: ...

def load_paths(path: str | os.PathLike[str]) -> list[dict[str, np.ndarray]]: ...
def save_paths(path: str | os.PathLike[str], paths: list[dict[str, Any]]) -> None: ...

class RunResult(NamedTuple):
    logdir: Path
    metrics: dict[str, Any]

# <!-- gen:stub:hw1 -->
def run_hw1(
    args: list[str] | None = None,
    *,
    on_iteration: Callable[[int, dict[str, Any]], Any] | None = None,
    expert_policy_file: str | os.PathLike[str] | None = ...,
    expert_data: str | os.PathLike[str] | None = ...,
    env_name: str | None = ...,
    exp_name: str | None = ...,
    do_dagger: bool | None = ...,
    ep_len: int | None = ...,
    num_agent_train_steps_per_iter: int | None = ...,
    n_iter: int | None = ...,
    batch_size: int | None = ...,
    eval_batch_size: int | None = ...,
    train_batch_size: int | None = ...,
    n_layers: int | None = ...,
    size: int | None = ...,
    learning_rate: float | None = ...,
    video_log_freq: int | None = ...,
    scalar_log_freq: int | None = ...,
    no_gpu: bool | None = ...,
    which_gpu: int | None = ...,
    max_replay_buffer_size: int | None = ...,
    save_params: bool | None = ...,
    seed: int | None = ...,
    loss: Literal["l1", "mse", "nll"] | None = ...,
    dagger_beta_schedule: str | None = ...,
    dagger_beta: float | None = ...,
    dagger_beta_decay: float | None = ...,
    validation_fraction: float | None = ...,
    history_len: int | None = ...,
    num_expert_trajs: int | None = ...,
    dropout: float | None = ...,
    weight_decay: float | None = ...,
    init_policy: str | os.PathLike[str] | None = ...,
    resume: str | os.PathLike[str] | None = ...,
    allow_env_mismatch: bool | None = ...,
    num_threads: int | None = ...,
    video_shadowsize: int | None = ...,
    video_track: bool | None = ...,
    video_free_camera: bool | None = ...,
    no_tb_video: bool | None = ...,
    save_dagger_data: bool | None = ...,
    output_dir: str | os.PathLike[str] | None = ...,
    logdir: str | os.PathLike[str] | None = ...,
) -> RunResult:
    """Settings (by name; the command line's, with the same defaults):

        expert_policy_file (default: required): The expert policy pickle.
        expert_data (default: required): The expert data pickle (or a local Minari dataset: minari:<dataset_id>).
        env_name (default: required): Env id, e.g. Ant-v4.
        exp_name (default: required): Experiment name, used in the log folder's name.
        do_dagger (default: off): DAgger instead of behaviour cloning (which is n_iter 1; DAgger needs n_iter > 1).
        ep_len (default: max_episode_steps): Episode length limit (default: the env's max_episode_steps, 1000).
        num_agent_train_steps_per_iter (default: 1000): Gradient steps per iteration.
        n_iter (default: 1): Iterations: 1 for behaviour cloning, more than 1 for DAgger.
        batch_size (default: 1000): Env steps collected per DAgger iteration.
        eval_batch_size (default: 1000): Env steps of evaluation per logged iteration.
        train_batch_size (default: 100): Transitions per gradient step.
        n_layers (default: 2): Hidden layers of the policy MLP.
        size (default: 64): Units per hidden layer.
        learning_rate (default: 0.005): Adam's learning rate.
        video_log_freq (default: 5): Record MAX_NVIDEO = 2 eval rollouts as videos every N iterations (-1: never).
        scalar_log_freq (default: 1): Log metrics every N iterations.
        no_gpu (default: off): Accepted for CS285 compatibility; mjil runs on the CPU.
        which_gpu (default: 0): Accepted for CS285 compatibility; unused.
        max_replay_buffer_size (default: 1000000): Transitions the replay buffer keeps (the oldest go first).
        save_params (default: off): Save the policy after every iteration (policy_itr_<N>.safetensors).
        seed (default: 1): The run's one seed: every random number derives from it.
        loss (default: l1): mjil: training loss, l1 (CS285's default), mse or nll.
        dagger_beta_schedule (default: constant:0): mjil: DAgger's β, the chance per step that the expert acts while data is collected (the expert's action is always the label), by the iteration i = itr − 1 (i = 0 is iteration 1, the first that collects): constant:B, exponential:B,D (β = B·Dⁱ) or linear:N (β = min(1, max(0, (N − i)/N))). Default constant:0, CS285's pure DAgger.
        dagger_beta (default: 0): mjil: --dagger_beta B --dagger_beta_decay D is --dagger_beta_schedule exponential:B,D (B defaults to 0).
        dagger_beta_decay (default: 1): mjil: β's decay per iteration (with --dagger_beta; D defaults to 1).
        validation_fraction (default: 0.0): mjil: hold out this share of the trajectories (whole ones) of the expert data and of each DAgger batch, and log Validation_Loss; round(F·n), at least 1, at most n − 1.
        history_len (default: 1): mjil: the policy reads the last K observations, concatenated (an episode's first observation repeats before its start); the expert labels from the current one.
        num_expert_trajs (default: all): mjil: train on the first N trajectories of the expert data.
        dropout (default: 0.0): mjil: dropout probability after each hidden layer, in training only (PyTorch's inverted dropout).
        weight_decay (default: 0.0): mjil: Adam's weight decay (PyTorch's: added to the gradient).
        init_policy (default: none): mjil: start from this saved policy (policy_itr_<N>.safetensors of the same architecture) instead of a fresh one.
        resume (default: none): mjil: continue the stopped run in this log folder from its last completed iteration, with the flags its params.json records (a flag given as well must equal the recorded one).
        allow_env_mismatch (default: off): mjil: use the expert data even when its transitions do not follow the env's physics (checked by replaying them; another env's data of the same widths is refused).
        num_threads (default: all cores): mjil: threads for rollouts (default: all cores). Results do not depend on it.
        video_shadowsize (default: 1024): mjil: shadow-map size of video frames; 0 keeps the model's own 4096 (twice the cost).
        video_track (default: off): mjil: videos through the model's `track` camera, which follows the body: the default now; the flag stays for earlier command lines.
        video_free_camera (default: off): mjil: videos through Gymnasium 1.x's own default camera, a free camera that stays where the first frame was (the robot walks out of the picture); default: `track`.
        no_tb_video (default: off): mjil: no rollout GIF in the TensorBoard event file (the MP4s are still written).
        save_dagger_data (default: off): mjil: write the aggregated DAgger dataset (dagger_data.pkl) every iteration; off by default, as it is most of a submission's size.
        output_dir (default: data): mjil: where log folders go.
        logdir (default: none): mjil: write into exactly this new folder instead of a timestamped one in --output_dir (for scripts and schedulers that name their runs); it must not exist.
    """

# <!-- /gen:stub:hw1 -->

# <!-- gen:stub:sac -->
def sac(
    args: list[str] | None = None,
    *,
    on_iteration: Callable[[int, dict[str, Any]], Any] | None = None,
    env_name: str | None = ...,
    total_timesteps: int | None = ...,
    buffer_size: int | None = ...,
    batch_size: int | None = ...,
    learning_starts: int | None = ...,
    policy_lr: float | None = ...,
    q_lr: float | None = ...,
    policy_frequency: int | None = ...,
    target_network_frequency: int | None = ...,
    alpha: float | None = ...,
    autotune: bool | None = ...,
    gamma: float | None = ...,
    tau: float | None = ...,
    hidden_size: int | None = ...,
    init_policy: str | os.PathLike[str] | None = ...,
    bc_data: str | os.PathLike[str] | None = ...,
    bc_steps: int | None = ...,
    critic_warmup_steps: int | None = ...,
    bc_data_ratio: float | None = ...,
    bc_weight: float | None = ...,
    bc_normalize: bool | None = ...,
    init_alpha: float | None = ...,
    actor_warmup: bool | None = ...,
    seed: int | None = ...,
    eval_freq: int | None = ...,
    eval_episodes: int | None = ...,
    save_params: bool | None = ...,
    video_log_freq: int | None = ...,
    video_shadowsize: int | None = ...,
    video_track: bool | None = ...,
    video_free_camera: bool | None = ...,
    no_tb_video: bool | None = ...,
    num_threads: int | None = ...,
    resume: str | os.PathLike[str] | None = ...,
    output_dir: str | os.PathLike[str] | None = ...,
    logdir: str | os.PathLike[str] | None = ...,
) -> RunResult:
    """Settings (by name; the command line's, with the same defaults):

        env_name (default: required): Env id, e.g. HalfCheetah-v4.
        total_timesteps (default: 1000000): Env steps of the whole run.
        buffer_size (default: 1000000): Transitions the replay buffer keeps (the oldest go first).
        batch_size (default: 256): Transitions per gradient step.
        learning_starts (default: 5000): Env steps of uniform random actions before learning starts.
        policy_lr (default: 0.0003): The actor's Adam learning rate.
        q_lr (default: 0.001): The critics' (and the entropy coefficient's) Adam learning rate.
        policy_frequency (default: 2): Update the actor every N steps, N times (delayed, as TD3 does).
        target_network_frequency (default: 1): Update the target networks every N steps.
        alpha (default: 0.2): The entropy coefficient when it is not tuned.
        autotune (default: true): Tune the entropy coefficient toward the target entropy -|A|.
        gamma (default: 0.99): The discount factor.
        tau (default: 0.005): The target networks' smoothing coefficient (Polyak averaging).
        hidden_size (default: 256): mjil: units per hidden layer of the actor and the critics (CleanRL's 256).
        init_policy (default: none): mjil: start the actor from this SAC actor file (mjil sac --save_params) of the env's widths and this --hidden_size; the critics start fresh. run_hw1's policies are refused: a tanh MLP is not SAC's squashed-Gaussian ReLU actor.
        bc_data (default: none): mjil: before RL, clone the expert into the actor: expert paths (CS285's format or minari:<dataset_id>, checked against this env's physics) for --bc_steps minibatches of --batch_size (MSE of the deterministic action, a fresh Adam at --policy_lr).
        bc_steps (default: 10000): mjil: the minibatch steps of --bc_data's cloning.
        critic_warmup_steps (default: 0): mjil: the first N learning steps (after learning_starts) update only the critics, the actor and α held: a critic warm-up for a cloned or loaded actor.
        bc_data_ratio (default: 0.0): mjil: the share of every batch drawn from --bc_data's transitions, with their rewards (RLPD's symmetric sampling: 0.5); 0: the run's own buffer only.
        bc_weight (default: 0.0): mjil: λ of a behaviour-cloning term in the actor's loss, λ·E[‖ā − a_demo‖²] of its deterministic action on the batch's --bc_data rows (TD3+BC's; needs --bc_data_ratio); 0: SAC's loss alone.
        bc_normalize (default: off): mjil: with --bc_weight, divide the actor's Q term by the batch's mean |min Q| (held constant), as TD3+BC's λ = 2.5/mean|Q| does, so the critics' scale cannot outgrow the cloning term: --bc_weight 0.4 is TD3+BC's α = 2.5.
        init_alpha (default: 1): mjil: the entropy coefficient's start when it is tuned (default: 1, CleanRL's log α = 0); a cloned actor keeps its precision under a small one.
        actor_warmup (default: off): mjil: the steps before learning_starts act with the actor's samples instead of uniform random actions (a cloned or loaded actor collects from the first step).
        seed (default: 1): The run's one seed: every random number derives from it.
        eval_freq (default: 5000): Evaluate the deterministic policy every N env steps (one metrics.csv row each).
        eval_episodes (default: 10): Episodes per evaluation.
        save_params (default: off): Save the actor as a policy file at every evaluation (policy_step_<N>.safetensors).
        video_log_freq (default: -1): Record MAX_NVIDEO = 2 rollouts of the deterministic policy as videos every N evaluations (-1: never; run_hw1's flag, which counts iterations).
        video_shadowsize (default: 1024): mjil: shadow-map size of video frames; 0 keeps the model's own 4096 (twice the cost).
        video_track (default: off): mjil: videos through the model's `track` camera (the default; run_hw1's flag).
        video_free_camera (default: off): mjil: videos through Gymnasium 1.x's own default camera, a free camera that stays where the first frame was; default: `track`.
        no_tb_video (default: off): mjil: no rollout GIF in the TensorBoard event file (the MP4s are still written).
        num_threads (default: all cores): mjil: threads for the evaluation rollouts (default: all cores). Results do not depend on it.
        resume (default: none): Continue the stopped run in this log folder.
        output_dir (default: data): Where log folders go.
        logdir (default: none): Write into exactly this new folder instead of a timestamped one in --output_dir.
    """

# <!-- /gen:stub:sac -->

# <!-- gen:stub:iqlearn -->
def iqlearn(
    args: list[str] | None = None,
    *,
    on_iteration: Callable[[int, dict[str, Any]], Any] | None = None,
    env_name: str | None = ...,
    expert_data: str | os.PathLike[str] | None = ...,
    num_expert_trajs: int | None = ...,
    total_timesteps: int | None = ...,
    buffer_size: int | None = ...,
    batch_size: int | None = ...,
    learning_starts: int | None = ...,
    num_seed_steps: int | None = ...,
    policy_lr: float | None = ...,
    q_lr: float | None = ...,
    alpha: float | None = ...,
    loss: str | None = ...,
    method_alpha: float | None = ...,
    regularize: bool | None = ...,
    gamma: float | None = ...,
    tau: float | None = ...,
    hidden_size: int | None = ...,
    seed: int | None = ...,
    eval_freq: int | None = ...,
    eval_episodes: int | None = ...,
    save_params: bool | None = ...,
    video_log_freq: int | None = ...,
    video_shadowsize: int | None = ...,
    video_track: bool | None = ...,
    video_free_camera: bool | None = ...,
    no_tb_video: bool | None = ...,
    num_threads: int | None = ...,
    resume: str | os.PathLike[str] | None = ...,
    output_dir: str | os.PathLike[str] | None = ...,
    logdir: str | os.PathLike[str] | None = ...,
) -> RunResult:
    """Settings (by name; the command line's, with the same defaults):

        env_name (default: required): Env id, e.g. HalfCheetah-v4.
        expert_data (default: required): Expert paths to imitate (CS285's format, mjil collect's, or a local Minari dataset as minari:<dataset_id>), checked against the env's physics.
        num_expert_trajs (default: 1): Imitate the first N trajectories of --expert_data (IQ-Learn's expert.demos: 1).
        total_timesteps (default: 500000): Env steps of the whole run (IQ-Learn's learn_steps 5e5).
        buffer_size (default: 500000): Transitions the policy's replay buffer keeps (IQ-Learn's replay_mem // 2).
        batch_size (default: 256): Transitions per gradient step from each of the policy's buffer and the expert's, drawn without replacement (IQ-Learn's train.batch).
        learning_starts (default: 1280): Updates start once the policy's buffer holds more than N transitions (IQ-Learn's initial_mem).
        num_seed_steps (default: 0): Env steps of uniform random actions first (IQ-Learn's num_seed_steps: none, the actor acts from the first step).
        policy_lr (default: 0.00003): The actor's Adam learning rate (run_mujoco.sh's agent.actor_lr).
        q_lr (default: 0.0003): The critic's Adam learning rate (agent.critic_lr).
        alpha (default: the env's): The fixed temperature (agent.init_temp; not learned). Default: the env's, as run_mujoco.sh sets it: 1e-3 for Ant, 1 for Humanoid, 1e-2 for the others.
        loss (default: the env's): The objective's second term (method.loss): v0 (expert states as initial ones) or value (expert and policy states). Default: the env's, as run_mujoco.sh sets it: v0 for Hopper, Walker2d and Humanoid, value for the others.
        method_alpha (default: 0.5): The χ² divergence's α (method.alpha): the regularizer is 1/(4α)·E[r²].
        regularize (default: true): Add the χ² regularizer on expert and policy rows (method.regularize).
        gamma (default: 0.99): The discount factor.
        tau (default: 0.005): The target networks' smoothing coefficient (Polyak averaging).
        hidden_size (default: 256): mjil: units per hidden layer of the actor and the critics (CleanRL's 256).
        seed (default: 1): The run's one seed: every random number derives from it.
        eval_freq (default: 5000): Evaluate the deterministic policy every N env steps (one metrics.csv row each).
        eval_episodes (default: 10): Episodes per evaluation.
        save_params (default: off): Save the actor as a policy file at every evaluation (policy_step_<N>.safetensors).
        video_log_freq (default: -1): Record MAX_NVIDEO = 2 rollouts of the deterministic policy as videos every N evaluations (-1: never; run_hw1's flag, which counts iterations).
        video_shadowsize (default: 1024): mjil: shadow-map size of video frames; 0 keeps the model's own 4096 (twice the cost).
        video_track (default: off): mjil: videos through the model's `track` camera (the default; run_hw1's flag).
        video_free_camera (default: off): mjil: videos through Gymnasium 1.x's own default camera, a free camera that stays where the first frame was; default: `track`.
        no_tb_video (default: off): mjil: no rollout GIF in the TensorBoard event file (the MP4s are still written).
        num_threads (default: all cores): mjil: threads for the evaluation rollouts (default: all cores). Results do not depend on it.
        resume (default: none): Continue the stopped run in this log folder.
        output_dir (default: data): Where log folders go.
        logdir (default: none): Write into exactly this new folder instead of a timestamped one in --output_dir.
    """

# <!-- /gen:stub:iqlearn -->

# <!-- gen:stub:sqil -->
def sqil(
    args: list[str] | None = None,
    *,
    on_iteration: Callable[[int, dict[str, Any]], Any] | None = None,
    env_name: str | None = ...,
    total_timesteps: int | None = ...,
    buffer_size: int | None = ...,
    batch_size: int | None = ...,
    learning_starts: int | None = ...,
    policy_lr: float | None = ...,
    q_lr: float | None = ...,
    policy_frequency: int | None = ...,
    target_network_frequency: int | None = ...,
    alpha: float | None = ...,
    autotune: bool | None = ...,
    gamma: float | None = ...,
    tau: float | None = ...,
    hidden_size: int | None = ...,
    expert_data: str | os.PathLike[str] | None = ...,
    num_expert_trajs: int | None = ...,
    seed: int | None = ...,
    eval_freq: int | None = ...,
    eval_episodes: int | None = ...,
    save_params: bool | None = ...,
    video_log_freq: int | None = ...,
    video_shadowsize: int | None = ...,
    video_track: bool | None = ...,
    video_free_camera: bool | None = ...,
    no_tb_video: bool | None = ...,
    num_threads: int | None = ...,
    resume: str | os.PathLike[str] | None = ...,
    output_dir: str | os.PathLike[str] | None = ...,
    logdir: str | os.PathLike[str] | None = ...,
) -> RunResult:
    """Settings (by name; the command line's, with the same defaults):

        env_name (default: required): Env id, e.g. HalfCheetah-v4.
        total_timesteps (default: 1000000): Env steps of the whole run.
        buffer_size (default: 1000000): Transitions the replay buffer keeps (the oldest go first).
        batch_size (default: 256): Transitions per gradient step.
        learning_starts (default: 5000): Env steps of uniform random actions before learning starts.
        policy_lr (default: 0.0003): The actor's Adam learning rate.
        q_lr (default: 0.001): The critics' (and the entropy coefficient's) Adam learning rate.
        policy_frequency (default: 2): Update the actor every N steps, N times (delayed, as TD3 does).
        target_network_frequency (default: 1): Update the target networks every N steps.
        alpha (default: 0.2): The entropy coefficient when it is not tuned.
        autotune (default: true): Tune the entropy coefficient toward the target entropy -|A|.
        gamma (default: 0.99): The discount factor.
        tau (default: 0.005): The target networks' smoothing coefficient (Polyak averaging).
        hidden_size (default: 256): mjil: units per hidden layer of the actor and the critics (CleanRL's 256).
        expert_data (default: required): Expert paths to imitate (CS285's format, mjil collect's, or a local Minari dataset as minari:<dataset_id>), checked against the env's physics. Each gradient step takes --batch_size of the run's transitions (reward 0) and as many of these (reward 1).
        num_expert_trajs (default: 1): Imitate the first N trajectories of --expert_data.
        seed (default: 1): The run's one seed: every random number derives from it.
        eval_freq (default: 5000): Evaluate the deterministic policy every N env steps (one metrics.csv row each).
        eval_episodes (default: 10): Episodes per evaluation.
        save_params (default: off): Save the actor as a policy file at every evaluation (policy_step_<N>.safetensors).
        video_log_freq (default: -1): Record MAX_NVIDEO = 2 rollouts of the deterministic policy as videos every N evaluations (-1: never; run_hw1's flag, which counts iterations).
        video_shadowsize (default: 1024): mjil: shadow-map size of video frames; 0 keeps the model's own 4096 (twice the cost).
        video_track (default: off): mjil: videos through the model's `track` camera (the default; run_hw1's flag).
        video_free_camera (default: off): mjil: videos through Gymnasium 1.x's own default camera, a free camera that stays where the first frame was; default: `track`.
        no_tb_video (default: off): mjil: no rollout GIF in the TensorBoard event file (the MP4s are still written).
        num_threads (default: all cores): mjil: threads for the evaluation rollouts (default: all cores). Results do not depend on it.
        resume (default: none): Continue the stopped run in this log folder.
        output_dir (default: data): Where log folders go.
        logdir (default: none): Write into exactly this new folder instead of a timestamped one in --output_dir.
    """

# <!-- /gen:stub:sqil -->

# <!-- gen:stub:dac -->
def dac(
    args: list[str] | None = None,
    *,
    on_iteration: Callable[[int, dict[str, Any]], Any] | None = None,
    env_name: str | None = ...,
    total_timesteps: int | None = ...,
    buffer_size: int | None = ...,
    batch_size: int | None = ...,
    learning_starts: int | None = ...,
    policy_lr: float | None = ...,
    q_lr: float | None = ...,
    policy_frequency: int | None = ...,
    target_network_frequency: int | None = ...,
    alpha: float | None = ...,
    autotune: bool | None = ...,
    gamma: float | None = ...,
    tau: float | None = ...,
    hidden_size: int | None = ...,
    expert_data: str | os.PathLike[str] | None = ...,
    num_expert_trajs: int | None = ...,
    gail_loss: str | None = ...,
    lambd: float | None = ...,
    disc_lr: float | None = ...,
    disc_hidden_size: int | None = ...,
    learn_absorbing: bool | None = ...,
    seed: int | None = ...,
    eval_freq: int | None = ...,
    eval_episodes: int | None = ...,
    save_params: bool | None = ...,
    video_log_freq: int | None = ...,
    video_shadowsize: int | None = ...,
    video_track: bool | None = ...,
    video_free_camera: bool | None = ...,
    no_tb_video: bool | None = ...,
    num_threads: int | None = ...,
    resume: str | os.PathLike[str] | None = ...,
    output_dir: str | os.PathLike[str] | None = ...,
    logdir: str | os.PathLike[str] | None = ...,
) -> RunResult:
    """Settings (by name; the command line's, with the same defaults):

        env_name (default: required): Env id, e.g. HalfCheetah-v4.
        total_timesteps (default: 1000000): Env steps of the whole run.
        buffer_size (default: 1000000): Transitions the replay buffer keeps (the oldest go first).
        batch_size (default: 256): Transitions per gradient step.
        learning_starts (default: 5000): Env steps of uniform random actions before learning starts.
        policy_lr (default: 0.0003): The actor's Adam learning rate.
        q_lr (default: 0.001): The critics' (and the entropy coefficient's) Adam learning rate.
        policy_frequency (default: 2): Update the actor every N steps, N times (delayed, as TD3 does).
        target_network_frequency (default: 1): Update the target networks every N steps.
        alpha (default: 0.2): The entropy coefficient when it is not tuned.
        autotune (default: true): Tune the entropy coefficient toward the target entropy -|A|.
        gamma (default: 0.99): The discount factor.
        tau (default: 0.005): The target networks' smoothing coefficient (Polyak averaging).
        hidden_size (default: 256): mjil: units per hidden layer of the actor and the critics (CleanRL's 256).
        expert_data (default: required): Expert paths to imitate (CS285's format, mjil collect's, or a local Minari dataset as minari:<dataset_id>), checked against the env's physics; all their transitions (DAC's 1-in-20 subsampling is not applied).
        num_expert_trajs (default: 1): Imitate the first N trajectories of --expert_data.
        gail_loss (default: airl): The reward from the discriminator's logit D: airl is D itself, gail is −log(1 − σ(D) + 1e-8) (DAC's gail_loss).
        lambd (default: 10.0): The gradient penalty's weight (gail.py's lambd).
        disc_lr (default: 0.001): The discriminator's Adam learning rate (TF's AdamOptimizer default).
        disc_hidden_size (default: 256): Units per hidden layer of the discriminator (two, tanh).
        learn_absorbing (default: true): Terminations lead to an absorbing state the discriminator rewards too (DAC's learn_absorbing); false: they cut the bootstrap, as SAC's.
        seed (default: 1): The run's one seed: every random number derives from it.
        eval_freq (default: 5000): Evaluate the deterministic policy every N env steps (one metrics.csv row each).
        eval_episodes (default: 10): Episodes per evaluation.
        save_params (default: off): Save the actor as a policy file at every evaluation (policy_step_<N>.safetensors).
        video_log_freq (default: -1): Record MAX_NVIDEO = 2 rollouts of the deterministic policy as videos every N evaluations (-1: never; run_hw1's flag, which counts iterations).
        video_shadowsize (default: 1024): mjil: shadow-map size of video frames; 0 keeps the model's own 4096 (twice the cost).
        video_track (default: off): mjil: videos through the model's `track` camera (the default; run_hw1's flag).
        video_free_camera (default: off): mjil: videos through Gymnasium 1.x's own default camera, a free camera that stays where the first frame was; default: `track`.
        no_tb_video (default: off): mjil: no rollout GIF in the TensorBoard event file (the MP4s are still written).
        num_threads (default: all cores): mjil: threads for the evaluation rollouts (default: all cores). Results do not depend on it.
        resume (default: none): Continue the stopped run in this log folder.
        output_dir (default: data): Where log folders go.
        logdir (default: none): Write into exactly this new folder instead of a timestamped one in --output_dir.
    """

# <!-- /gen:stub:dac -->
