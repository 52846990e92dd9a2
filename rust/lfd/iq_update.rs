//! One IQ-Learn update as the authors' `train_iq.py` runs it on MuJoCo (`iq_update`,
//! `iq_update_critic`, `iq.py`'s `iq_loss`, with `agent=sac`, a `SingleQCritic`, the target
//! critic for V(s') and a fixed temperature): the inverse soft-Q critic step on a batch of
//! policy rows then expert rows, the SAC actor step on both halves' observations, then the
//! target's Polyak step.
use rand::Rng;

use crate::nn::Adam;
use crate::nn::linear::Rows;
use crate::rl::actor::{Actor, ActorPass};
use crate::rl::soft_q::{QPass, SoftQ};
use crate::rl::update::{Minibatch, Noise};

/// `method.loss`: what the second term of the objective samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IqLoss {
    /// (1 − γ) E_expert[V(s)]: expert states stand for the initial ones.
    V0,
    /// E_(expert and policy)[V(s) − γ V(s')].
    Value,
}

/// The update's settings (IQ-Learn's `method.*` and `agent.*`).
#[derive(Debug, Clone, Copy)]
pub struct IqSettings {
    pub gamma: f64,
    pub tau: f64,
    pub loss: IqLoss,
    /// `method.alpha`: the χ² regularizer's 1/(4α).
    pub method_alpha: f32,
    /// `method.regularize`: the χ² term on expert and policy rows.
    pub regularize: bool,
}

/// What one update measured.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct IqLosses {
    pub softq_loss: f64,
    pub value_loss: Option<f64>,
    pub v0_loss: Option<f64>,
    pub v0: Option<f64>,
    pub regularize_loss: Option<f64>,
    pub total_loss: f64,
    pub actor_loss: f64,
    /// −E[log π] of the actor step's sample.
    pub actor_entropy: f64,
    /// The recovered reward Q(s, a) − γ (1 − done) V'(s') of each row, before the step.
    pub recovered_reward: Vec<f32>,
}

/// The learner's networks and optimizers.
#[derive(Debug, Clone)]
pub struct IqAgent {
    pub actor: Actor,
    pub critic: SoftQ,
    pub critic_target: SoftQ,
    /// The temperature, fixed (`agent.learn_temp: false`).
    pub alpha: f32,
    pub actor_optimizer: Adam,
    pub critic_optimizer: Adam,
    scratch: Scratch,
}

#[derive(Debug, Clone, Default)]
struct Scratch {
    pass: ActorPass,
    next_pass: ActorPass,
    v0_pass: ActorPass,
    q: QPass,
    target: QPass,
    eps: Vec<f32>,
    obs: Vec<f32>,
    actions: Vec<f32>,
    dq: Vec<f32>,
    da: Vec<f32>,
}

impl IqAgent {
    /// The actor then the critic drawn from `rng` (SAC's initialization), the target a copy,
    /// Adam for each; `alpha` is `agent.init_temp`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        obs_dim: usize,
        low: &[f64],
        high: &[f64],
        hidden: usize,
        alpha: f64,
        policy_lr: f64,
        q_lr: f64,
        rng: &mut impl Rng,
    ) -> IqAgent {
        let act_dim = low.len();
        let actor = Actor::new(obs_dim, act_dim, hidden, low, high, rng);
        let critic = SoftQ::new(obs_dim, act_dim, hidden, rng);
        IqAgent {
            critic_target: critic.clone(),
            actor,
            critic,
            // torch.tensor(np.log(init_temp)).exp(), a float64 the float32 losses round.
            alpha: alpha.ln().exp() as f32,
            actor_optimizer: Adam::new(policy_lr),
            critic_optimizer: Adam::new(q_lr),
            scratch: Scratch::default(),
        }
    }

    /// The update on `batch`, whose rows from `expert_from` on are the expert's; `noise`
    /// gives the actor's draws in torch's order: V(s) for `value` (the authors compute it for
    /// `v0` too and leave it unused), V'(s'), V(s₀) for `v0`, the actor step's.
    pub fn update(
        &mut self,
        s: &IqSettings,
        batch: &Minibatch<'_>,
        expert_from: usize,
        noise: &mut (impl Noise + Send),
    ) -> IqLosses {
        // Inside rayon's pool, as SAC's update: each join's halves run on both cores.
        rayon::scope(|_| self.update_in_pool(s, batch, expert_from, noise))
    }

    fn update_in_pool(
        &mut self,
        s: &IqSettings,
        batch: &Minibatch<'_>,
        expert_from: usize,
        noise: &mut impl Noise,
    ) -> IqLosses {
        let mut losses = self.critic_step(s, batch, expert_from, noise);
        let (loss, entropy) = self.actor_step(batch, noise);
        losses.actor_loss = loss;
        losses.actor_entropy = entropy;
        self.critic_target
            .net
            .soft_update_from(&self.critic.net, s.tau);
        losses
    }

    /// `iq_update_critic`: one Adam step of the critic on IQ-Learn's objective.
    fn critic_step(
        &mut self,
        s: &IqSettings,
        b: &Minibatch<'_>,
        expert_from: usize,
        noise: &mut impl Noise,
    ) -> IqLosses {
        let (n, act, ob) = (b.rows, self.actor.act_dim(), self.critic.obs_dim);
        let ne = n - expert_from;
        let alpha = self.alpha;
        let value = s.loss == IqLoss::Value;
        let v0_rows = if value { 0 } else { ne };
        let sc = &mut self.scratch;
        // The draws first, in torch's order; then the passes, each where a core is free.
        let (mut eps_v, mut eps_next, mut eps_v0) = (Vec::new(), Vec::new(), Vec::new());
        if value {
            noise.normals(n * act, &mut eps_v);
        }
        noise.normals(n * act, &mut eps_next);
        if v0_rows > 0 {
            noise.normals(ne * act, &mut eps_v0);
        }
        let expert_obs = &b.obs[expert_from * ob..];
        let rows = n + if value { n } else { v0_rows };
        let (actor, target, critic) = (&self.actor, &self.critic_target, &self.critic);
        let (pass, next_pass, v0_pass, target_q) = (
            &mut sc.pass,
            &mut sc.next_pass,
            &mut sc.v0_pass,
            &mut sc.target,
        );
        let (stacked_obs, stacked_actions, q_pass) = (&mut sc.obs, &mut sc.actions, &mut sc.q);
        rayon::join(
            || {
                // next_V = get_targetV(next_obs), without gradient.
                actor.sample(b.next_obs, n, &eps_next, next_pass);
                target.forward(b.next_obs, &next_pass.action, n, target_q);
            },
            || {
                // current_V = getV(obs) for `value`; V(s₀) on the expert's states for `v0`.
                let (second_obs, second) = if value {
                    actor.sample(b.obs, n, &eps_v, pass);
                    (b.obs, &pass.action)
                } else {
                    actor.sample(expert_obs, ne, &eps_v0, v0_pass);
                    (expert_obs, &v0_pass.action)
                };
                // One critic pass over Q(s, a) and Q(s, ã) of current_V or Q(s₀, ã₀) of v0:
                // torch's passes, their gradients summed in one backward pass; it does not
                // wait for the target's.
                stacked_obs.clear();
                stacked_actions.clear();
                stacked_obs.extend_from_slice(b.obs);
                stacked_actions.extend_from_slice(b.actions);
                stacked_obs.extend_from_slice(second_obs);
                stacked_actions.extend_from_slice(second);
                critic.forward(stacked_obs, stacked_actions, rows, q_pass);
            },
        );
        let y: Vec<f32> = (0..n)
            .map(|i| {
                let next_v = sc.target.values()[i] - alpha * sc.next_pass.log_pi[i];
                (1.0 - b.terminations[i]) * s.gamma as f32 * next_v
            })
            .collect();
        let q = sc.q.values();
        let reward: Vec<f32> = (0..n).map(|i| q[i] - y[i]).collect();
        let mean = |v: &mut dyn Iterator<Item = f32>, k: usize| -> f64 {
            v.map(|x| x as f64).sum::<f64>() / k as f64
        };
        let mut l = IqLosses {
            softq_loss: -mean(&mut reward[expert_from..].iter().copied(), ne),
            ..IqLosses::default()
        };
        sc.dq.clear();
        sc.dq.resize(rows, 0.0);
        for g in &mut sc.dq[expert_from..n] {
            *g = -1.0 / ne as f32;
        }
        match s.loss {
            IqLoss::Value => {
                let mut v = (0..n).map(|i| q[n + i] - alpha * sc.pass.log_pi[i] - y[i]);
                l.value_loss = Some(mean(&mut v, n));
                sc.dq[n..2 * n].fill(1.0 / n as f32);
            }
            IqLoss::V0 => {
                let mut v = (0..ne).map(|i| q[n + i] - alpha * sc.v0_pass.log_pi[i]);
                let v0 = mean(&mut v, ne);
                l.v0 = Some(v0);
                // Python's (1 - gamma), a float64, then float32 as torch's scalar.
                let c = (1.0 - s.gamma) as f32;
                l.v0_loss = Some(c as f64 * v0);
                sc.dq[n..].fill(c / ne as f32);
            }
        }
        if s.regularize {
            let c = 1.0 / (4.0 * s.method_alpha);
            let mut sq = reward.iter().map(|r| r * r);
            l.regularize_loss = Some(c as f64 * mean(&mut sq, n));
            for (g, r) in sc.dq[..n].iter_mut().zip(&reward) {
                *g += c * 2.0 * r / n as f32;
            }
        }
        l.total_loss = l.softq_loss
            + l.value_loss.unwrap_or(0.0)
            + l.v0_loss.unwrap_or(0.0)
            + l.regularize_loss.unwrap_or(0.0);
        l.recovered_reward = reward;
        self.critic.backward_rows(&mut sc.q, &sc.dq, Rows::Halves);
        self.critic_optimizer.begin_step();
        for (i, (p, g)) in self.critic.net.params_mut().enumerate() {
            self.critic_optimizer.update(i, p, g);
        }
        l
    }

    /// `update_actor_and_alpha` on every row's observation: mean(α log π − Q(s, ã)) through
    /// the stepped critic. Returns the loss and −E[log π].
    fn actor_step(&mut self, b: &Minibatch<'_>, noise: &mut impl Noise) -> (f64, f64) {
        let (n, act) = (b.rows, self.actor.act_dim());
        let sc = &mut self.scratch;
        noise.normals(n * act, &mut sc.eps);
        self.actor.sample(b.obs, n, &sc.eps, &mut sc.pass);
        self.critic.forward(b.obs, &sc.pass.action, n, &mut sc.q);
        let (mut loss, mut log_pi) = (0.0f64, 0.0f64);
        for i in 0..n {
            loss += (self.alpha * sc.pass.log_pi[i] - sc.q.values()[i]) as f64;
            log_pi += sc.pass.log_pi[i] as f64;
        }
        sc.dq.clear();
        sc.dq.resize(n, -1.0 / n as f32);
        self.critic
            .action_gradient_rows(&mut sc.q, &sc.dq, &mut sc.da, Rows::Halves);
        let d_log_pi = vec![self.alpha / n as f32; n];
        self.actor.backward(&mut sc.pass, &sc.da, &d_log_pi);
        self.actor_optimizer.begin_step();
        for (i, (p, g)) in self.actor.params_mut().into_iter().enumerate() {
            self.actor_optimizer.update(i, p, g);
        }
        (loss / n as f64, -log_pi / n as f64)
    }
}
