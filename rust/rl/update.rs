//! One SAC update as CleanRL's `sac_continuous_action.py` runs it after `learning_starts`:
//! the twin critics toward the entropy-regularized target of the Polyak-averaged target
//! critics, every `policy_frequency` steps that many actor steps (each followed by the entropy
//! coefficient's step when tuned), and the targets every `target_network_frequency` steps.
use rand::{Rng, RngExt};
use rand_distr::StandardNormal;

use super::absorbing::{PolicyRows, strip};
use super::actor::{Actor, ActorPass};
use super::config::SacConfig;
use super::soft_q::{QPass, SoftQ};
use crate::nn::Adam;

/// A minibatch of transitions, row-major.
pub struct Minibatch<'a> {
    pub rows: usize,
    pub obs: &'a [f32],
    pub next_obs: &'a [f32],
    pub actions: &'a [f32],
    pub rewards: &'a [f32],
    /// 1 where the episode terminated (a truncation is not a termination: it bootstraps).
    pub terminations: &'a [f32],
}

/// What an update measured (the last actor step's values where there were several).
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub struct Losses {
    #[serde(with = "crate::bits::one")]
    pub qf1_loss: f64,
    #[serde(with = "crate::bits::one")]
    pub qf2_loss: f64,
    #[serde(with = "crate::bits::one")]
    pub qf1_values: f64,
    #[serde(with = "crate::bits::one")]
    pub qf2_values: f64,
    #[serde(with = "crate::bits::optional")]
    pub actor_loss: Option<f64>,
    #[serde(with = "crate::bits::optional")]
    pub alpha_loss: Option<f64>,
}

/// Every network, optimizer and the entropy coefficient: the learner's whole state.
#[derive(Debug, Clone)]
pub struct Agent {
    pub actor: Actor,
    pub qf1: SoftQ,
    pub qf2: SoftQ,
    pub qf1_target: SoftQ,
    pub qf2_target: SoftQ,
    pub log_alpha: f32,
    pub alpha: f32,
    pub target_entropy: f32,
    pub actor_optimizer: Adam,
    pub q_optimizer: Adam,
    pub a_optimizer: Adam,
    /// DAC's absorbing states (`rl::absorbing`): the critics' observations end in the
    /// indicator column, the actor's do not; the actor skips absorbing rows, and the next
    /// action at an absorbing state is zero, with no entropy term.
    pub absorbing: bool,
    scratch: Scratch,
}

#[derive(Debug, Clone, Default)]
struct Scratch {
    pass: ActorPass,
    q1: QPass,
    q2: QPass,
    target1: QPass,
    target2: QPass,
    eps: Vec<f32>,
    dq1: Vec<f32>,
    dq2: Vec<f32>,
    da1: Vec<f32>,
    da2: Vec<f32>,
    /// The absorbing case's actor inputs: the next observations, and the rows it learns on.
    next_actor_obs: Vec<f32>,
    policy: PolicyRows,
}

/// Standard normal draws, f32, as many as `n`.
pub fn normals(rng: &mut impl Rng, n: usize, out: &mut Vec<f32>) {
    out.clear();
    out.extend((0..n).map(|_| rng.sample::<f32, _>(StandardNormal)));
}

/// Where an update's standard normal draws come from (the actor's `rsample` noise): a
/// generator in a run, a reference's recorded draws in its test.
pub trait Noise {
    fn normals(&mut self, n: usize, out: &mut Vec<f32>);
}

/// A generator as the noise source.
pub struct RngNoise<'a, R>(pub &'a mut R);

impl<R: Rng> Noise for RngNoise<'_, R> {
    fn normals(&mut self, n: usize, out: &mut Vec<f32>) {
        normals(self.0, n, out);
    }
}

impl Agent {
    /// CleanRL's initialization: the actor, then qf1 and qf2, drawn in that order; the
    /// targets start as copies; log α = 0; Adam for the actor (policy_lr), the two critics
    /// together and log α (q_lr).
    pub fn new(
        cfg: &SacConfig,
        obs_dim: usize,
        low: &[f64],
        high: &[f64],
        rng: &mut impl Rng,
    ) -> Agent {
        Agent::build(cfg, obs_dim, false, low, high, rng)
    }

    /// `new` for DAC's absorbing states: the critics take the indicator column too.
    pub fn new_absorbing(
        cfg: &SacConfig,
        obs_dim: usize,
        low: &[f64],
        high: &[f64],
        rng: &mut impl Rng,
    ) -> Agent {
        Agent::build(cfg, obs_dim, true, low, high, rng)
    }

    fn build(
        cfg: &SacConfig,
        obs_dim: usize,
        absorbing: bool,
        low: &[f64],
        high: &[f64],
        rng: &mut impl Rng,
    ) -> Agent {
        let act_dim = low.len();
        let h = cfg.hidden_size;
        let actor = Actor::new(obs_dim, act_dim, h, low, high, rng);
        let critic_obs = obs_dim + absorbing as usize;
        let qf1 = SoftQ::new(critic_obs, act_dim, h, rng);
        let qf2 = SoftQ::new(critic_obs, act_dim, h, rng);
        let log_alpha = match (cfg.autotune, cfg.init_alpha) {
            (true, None) => 0.0,
            (true, Some(a)) => (a as f32).ln(),
            (false, _) => (cfg.alpha as f32).ln(),
        };
        Agent {
            qf1_target: qf1.clone(),
            qf2_target: qf2.clone(),
            actor,
            qf1,
            qf2,
            log_alpha,
            // Untuned, α is the setting itself; tuned, exp(log α) as CleanRL computes it.
            alpha: if cfg.autotune {
                log_alpha.exp()
            } else {
                cfg.alpha as f32
            },
            target_entropy: -(act_dim as f32),
            actor_optimizer: Adam::new(cfg.policy_lr),
            q_optimizer: Adam::new(cfg.q_lr),
            a_optimizer: Adam::new(cfg.q_lr),
            absorbing,
            scratch: Scratch::default(),
        }
    }

    /// The update of `global_step` on `batch`; `noise` gives the actor's draws.
    pub fn update(
        &mut self,
        cfg: &SacConfig,
        global_step: usize,
        batch: &Minibatch<'_>,
        noise: &mut (impl Noise + Send),
    ) -> Losses {
        self.update_with_demos(cfg, global_step, batch, batch.rows, noise)
    }

    /// `update` on a batch whose rows from `demo_from` on are demonstrations: with
    /// `--bc_weight` λ, the actor's loss adds λ·E_demos[‖ā − a_demo‖²] of its deterministic
    /// action (a behaviour-cloning term that holds a cloned actor near its data).
    pub fn update_with_demos(
        &mut self,
        cfg: &SacConfig,
        global_step: usize,
        batch: &Minibatch<'_>,
        demo_from: usize,
        noise: &mut (impl Noise + Send),
    ) -> Losses {
        // On a thread of rayon's pool, a join lets the other thread steal its second half; from
        // outside the pool each of the update's joins would be handed to the pool and waited
        // for (about 10% of an update on two cores).
        rayon::scope(|_| self.update_in_pool(cfg, global_step, batch, demo_from, noise))
    }

    fn update_in_pool(
        &mut self,
        cfg: &SacConfig,
        global_step: usize,
        batch: &Minibatch<'_>,
        demo_from: usize,
        noise: &mut impl Noise,
    ) -> Losses {
        let mut losses = self.critic_step(cfg, batch, noise);
        // The loop updates after learning_starts only; without a warm-up nothing is held.
        let warming = cfg.critic_warmup_steps > 0
            && global_step <= cfg.learning_starts + cfg.critic_warmup_steps;
        if global_step.is_multiple_of(cfg.policy_frequency) && !warming {
            let mut policy = std::mem::take(&mut self.scratch.policy);
            let rows = if self.absorbing {
                policy.gather(batch.obs, batch.rows);
                Policy {
                    rows: policy.rows,
                    actor_obs: &policy.actor_obs,
                    critic_obs: &policy.critic_obs,
                }
            } else {
                Policy {
                    rows: batch.rows,
                    actor_obs: batch.obs,
                    critic_obs: batch.obs,
                }
            };
            // DAC skips the actor's step when every row is absorbing.
            for _ in (0..cfg.policy_frequency).filter(|_| rows.rows > 0) {
                let bc = (cfg.bc_weight > 0.0 && !self.absorbing).then_some(Bc {
                    from: demo_from,
                    weight: cfg.bc_weight as f32,
                    normalize: cfg.bc_normalize,
                });
                losses.actor_loss = Some(self.actor_step(&rows, batch, bc, noise));
                if cfg.autotune {
                    losses.alpha_loss = Some(self.alpha_step(&rows, noise));
                }
            }
            self.scratch.policy = policy;
        }
        if global_step.is_multiple_of(cfg.target_network_frequency) {
            let (t1, t2) = (&mut self.qf1_target.net, &mut self.qf2_target.net);
            let (q1, q2) = (&self.qf1.net, &self.qf2.net);
            rayon::join(
                || t1.soft_update_from(q1, cfg.tau),
                || t2.soft_update_from(q2, cfg.tau),
            );
        }
        losses
    }

    fn critic_step(
        &mut self,
        cfg: &SacConfig,
        b: &Minibatch<'_>,
        noise: &mut impl Noise,
    ) -> Losses {
        let (rows, act) = (b.rows, self.actor.act_dim());
        let s = &mut self.scratch;
        noise.normals(rows * act, &mut s.eps);
        // The twin networks are independent, and the critics' values of the batch's actions
        // do not wait for the next actions: each pass runs where a core is free, each alone
        // sequential, so the numbers do not depend on the thread count.
        let next_actor_obs = if self.absorbing {
            strip(b.next_obs, rows, &mut s.next_actor_obs);
            &s.next_actor_obs[..]
        } else {
            b.next_obs
        };
        let (actor, pass, eps, absorbing) = (&self.actor, &mut s.pass, &s.eps, self.absorbing);
        let (t1, t2, target1, target2) = (
            &self.qf1_target,
            &self.qf2_target,
            &mut s.target1,
            &mut s.target2,
        );
        let (qf1, qf2, q1, q2) = (&self.qf1, &self.qf2, &mut s.q1, &mut s.q2);
        rayon::join(
            || {
                actor.sample(next_actor_obs, rows, eps, pass);
                if absorbing {
                    zero_at_absorbing(b.next_obs, rows, pass);
                }
                let next = &pass.action;
                rayon::join(
                    || t1.forward(b.next_obs, next, rows, target1),
                    || t2.forward(b.next_obs, next, rows, target2),
                );
            },
            || {
                rayon::join(
                    || qf1.forward(b.obs, b.actions, rows, q1),
                    || qf2.forward(b.obs, b.actions, rows, q2),
                )
            },
        );
        let gamma = cfg.gamma as f32;
        let target: Vec<f32> = (0..rows)
            .map(|i| {
                let min_next = s.target1.values()[i].min(s.target2.values()[i])
                    - self.alpha * s.pass.log_pi[i];
                b.rewards[i] + (1.0 - b.terminations[i]) * gamma * min_next
            })
            .collect();
        let mse = |q: &[f32], d: &mut Vec<f32>| -> f64 {
            d.clear();
            let mut sum = 0.0f64;
            for (&q, &y) in q.iter().zip(&target) {
                let e = q - y;
                sum += (e * e) as f64;
                // torch's mse_loss backward: (q − y) · (2 / n).
                d.push(e * (2.0 / rows as f64) as f32);
            }
            sum / rows as f64
        };
        let mean = |q: &[f32]| q.iter().map(|&v| v as f64).sum::<f64>() / rows as f64;
        let losses = Losses {
            qf1_loss: mse(s.q1.values(), &mut s.dq1),
            qf2_loss: mse(s.q2.values(), &mut s.dq2),
            qf1_values: mean(s.q1.values()),
            qf2_values: mean(s.q2.values()),
            ..Losses::default()
        };
        let (qf1, qf2) = (&mut self.qf1, &mut self.qf2);
        let (q1, q2, dq1, dq2) = (&mut s.q1, &mut s.q2, &s.dq1, &s.dq2);
        rayon::join(|| qf1.backward(q1, dq1), || qf2.backward(q2, dq2));
        self.q_optimizer.begin_step();
        let params = self.qf1.net.params_mut().chain(self.qf2.net.params_mut());
        for (i, (p, g)) in params.enumerate() {
            self.q_optimizer.update(i, p, g);
        }
        losses
    }

    /// The actor toward min(Q1, Q2) − α log π on the batch's observations; with `bc` (the
    /// demonstrations' first row, λ), plus λ·E_demos[‖ā − a_demo‖²] of the deterministic action
    /// ā = tanh(mean)·scale + bias (TD3+BC's term), its rows passed beside the batch's with no
    /// noise so one backward pass sums both gradients.
    fn actor_step(
        &mut self,
        p: &Policy<'_>,
        b: &Minibatch<'_>,
        bc: Option<Bc>,
        noise: &mut impl Noise,
    ) -> f64 {
        let (rows, act) = (p.rows, self.actor.act_dim());
        let bc = bc.filter(|b| b.from < rows);
        let extra = bc.map_or(0, |b| rows - b.from);
        let s = &mut self.scratch;
        noise.normals(rows * act, &mut s.eps);
        let obs: std::borrow::Cow<'_, [f32]> = match bc {
            None => p.actor_obs.into(),
            Some(Bc { from, .. }) => {
                let width = p.actor_obs.len() / rows;
                s.eps.resize((rows + extra) * act, 0.0);
                [p.actor_obs, &p.actor_obs[from * width..]].concat().into()
            }
        };
        self.actor.sample(&obs, rows + extra, &s.eps, &mut s.pass);
        let pi = &s.pass.action[..rows * act];
        let (qf1, qf2) = (&self.qf1, &self.qf2);
        rayon::join(
            || qf1.forward(p.critic_obs, pi, rows, &mut s.q1),
            || qf2.forward(p.critic_obs, pi, rows, &mut s.q2),
        );
        let n = rows as f32;
        let mut loss = 0.0f64;
        // TD3+BC's normalization: the Q term over the batch's mean |min Q|, held constant (the
        // entropy term is SAC's, its α tuned as ever).
        let scale = match bc {
            Some(Bc {
                normalize: true, ..
            }) => {
                let (q1, q2) = (s.q1.values(), s.q2.values());
                let mean = q1.iter().zip(q2).map(|(a, c)| a.min(*c).abs()).sum::<f32>() / n;
                1.0 / mean.max(f32::MIN_POSITIVE)
            }
            _ => 1.0,
        };
        // d loss / d min(Q1, Q2) is −1/n; torch's `min` gives it to the smaller (half each on
        // a tie).
        s.dq1.clear();
        s.dq2.clear();
        for i in 0..rows {
            let (a, c) = (s.q1.values()[i], s.q2.values()[i]);
            loss += (self.alpha * s.pass.log_pi[i] - scale * a.min(c)) as f64;
            let g = -(scale / n);
            let (g1, g2) = if a < c {
                (g, 0.0)
            } else if c < a {
                (0.0, g)
            } else {
                (g / 2.0, g / 2.0)
            };
            s.dq1.push(g1);
            s.dq2.push(g2);
        }
        let (qf1, qf2) = (&mut self.qf1, &mut self.qf2);
        let (q1, q2, dq1, dq2, da1, da2) =
            (&mut s.q1, &mut s.q2, &s.dq1, &s.dq2, &mut s.da1, &mut s.da2);
        rayon::join(
            || qf1.action_gradient(q1, dq1, da1),
            || qf2.action_gradient(q2, dq2, da2),
        );
        let mut d_action: Vec<f32> = s.da1.iter().zip(&s.da2).map(|(a, b)| a + b).collect();
        let mut d_log_pi = vec![(1.0 / n) * self.alpha; rows];
        if let Some(Bc { from, weight, .. }) = bc {
            let det = &s.pass.action[rows * act..];
            let mut bc_loss = 0.0f64;
            for (&a, &demo) in det.iter().zip(&b.actions[from * act..]) {
                let e = a - demo;
                bc_loss += (e * e) as f64;
                d_action.push(weight * 2.0 * e / extra as f32);
            }
            // `loss` is a sum over the batch's rows, divided by their number below.
            loss += weight as f64 * bc_loss / extra as f64 * rows as f64;
            d_log_pi.resize(rows + extra, 0.0);
        }
        self.actor.backward(&mut s.pass, &d_action, &d_log_pi);
        self.actor_optimizer.begin_step();
        for (i, (p, g)) in self.actor.params_mut().into_iter().enumerate() {
            self.actor_optimizer.update(i, p, g);
        }
        loss / rows as f64
    }

    /// log α toward the target entropy, on a fresh sample of the updated actor.
    fn alpha_step(&mut self, p: &Policy<'_>, noise: &mut impl Noise) -> f64 {
        let (rows, act) = (p.rows, self.actor.act_dim());
        let s = &mut self.scratch;
        noise.normals(rows * act, &mut s.eps);
        self.actor.sample(p.actor_obs, rows, &s.eps, &mut s.pass);
        let a = self.log_alpha.exp();
        let n = rows as f32;
        let mut loss = 0.0f64;
        let mut grad_a = 0.0f32;
        for &lp in &s.pass.log_pi {
            let c = lp + self.target_entropy;
            loss += (-a * c) as f64;
            grad_a += -c / n;
        }
        let mut param = vec![self.log_alpha];
        self.a_optimizer.begin_step();
        self.a_optimizer.update(0, &mut param, &[grad_a * a]);
        self.log_alpha = param[0];
        self.alpha = self.log_alpha.exp();
        loss / rows as f64
    }
}

/// The actor's behaviour-cloning term: the batch's demonstration rows from `from` on, its λ,
/// and whether the SAC term is normalized (TD3+BC's).
#[derive(Debug, Clone, Copy)]
struct Bc {
    from: usize,
    weight: f32,
    normalize: bool,
}

/// The rows the actor and α learn on, as the actor and the critics see them (the batch's own,
/// or DAC's non-absorbing rows).
struct Policy<'a> {
    rows: usize,
    actor_obs: &'a [f32],
    critic_obs: &'a [f32],
}

/// DAC's next action at an absorbing state: zero, with no entropy term (`a_mask`).
fn zero_at_absorbing(next_obs: &[f32], rows: usize, pass: &mut ActorPass) {
    let (width, act) = (next_obs.len() / rows, pass.action.len() / rows);
    for (i, row) in next_obs.chunks_exact(width).enumerate() {
        if super::absorbing::is_absorbing(row) {
            pass.action[i * act..(i + 1) * act].fill(0.0);
            pass.log_pi[i] = 0.0;
        }
    }
}
