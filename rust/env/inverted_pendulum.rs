//! InvertedPendulum and InvertedDoublePendulum (v4 and v5), as gymnasium/envs/mujoco/
//! inverted_pendulum_v4.py/_v5.py and inverted_double_pendulum_v4.py/_v5.py: a cart balancing
//! one or two poles, rewarded for staying up.
use mjil_bindings::mujoco::Model;

use super::Version;
use super::facts::{Configurable, Ctor, EnvFacts, MAX_EPISODE_STEPS, ObsLayout};
use super::info::{Info, InfoKind};
use super::mujoco_env::{Sim, Task, config_fields, np_clip, np_scalar_square};
use super::options::Opt;
use super::rng::ResetRng;

/// InvertedPendulum-v4 and -v5 as Gymnasium registers them.
pub const INVERTED_PENDULUM: &[EnvFacts] = &[
    PENDULUM_V4,
    EnvFacts {
        id: "InvertedPendulum-v5",
        version: Version::V5,
        // v5's reward and reward_survive are `int(not terminated)`, Python ints.
        info: &[("reward_survive", InfoKind::PyInt)],
        reward: InfoKind::PyInt,
        ..PENDULUM_V4
    },
];

/// InvertedDoublePendulum-v4 and -v5; v5 observes only the cart's constraint force.
pub const INVERTED_DOUBLE_PENDULUM: &[EnvFacts] = &[
    DOUBLE_V4,
    EnvFacts {
        id: "InvertedDoublePendulum-v5",
        version: Version::V5,
        info: &[
            // healthy_reward * int(not terminated): a Python float.
            ("reward_survive", InfoKind::PyFloat),
            ("distance_penalty", InfoKind::F64),
            ("velocity_penalty", InfoKind::F64),
        ],
        ..DOUBLE_V4
    },
];

const PENDULUM_V4: EnvFacts = EnvFacts {
    id: "InvertedPendulum-v4",
    version: Version::V4,
    xml_file: "inverted_pendulum.xml",
    max_episode_steps: MAX_EPISODE_STEPS,
    // The observation is all of qpos then qvel.
    excluded_positions: 0,
    obs_layout: ObsLayout::State,
    // v4's reward is the Python float 1.0, and its info is empty.
    reward: InfoKind::PyFloat,
    info: &[],
    task: &Ctor(Pendulum::single),
};

const DOUBLE_V4: EnvFacts = EnvFacts {
    id: "InvertedDoublePendulum-v4",
    xml_file: "inverted_double_pendulum.xml",
    // Sines and cosines of the hinges, clipped velocities and constraint forces.
    obs_layout: ObsLayout::Features,
    reward: InfoKind::F64,
    task: &Ctor(Pendulum::double),
    ..PENDULUM_V4
};

/// The constructor arguments with Gymnasium's defaults. v4 takes none (it fixes them to
/// these values); v5 takes `xml_file`, `frame_skip`, `reset_noise_scale` and, for the double
/// pendulum, `healthy_reward`.
#[derive(Debug, Clone, PartialEq)]
pub struct Pendulum {
    facts: &'static EnvFacts,
    pub version: Version,
    /// Two poles (InvertedDoublePendulum) or one.
    pub double: bool,
    pub xml_file: String,
    pub frame_skip: usize,
    pub healthy_reward: f64,
    pub reset_noise_scale: f64,
}

impl Pendulum {
    pub fn single(facts: &'static EnvFacts) -> Pendulum {
        Pendulum {
            facts,
            version: facts.version,
            double: false,
            xml_file: facts.xml_file.into(),
            frame_skip: 2,
            healthy_reward: 1.0,
            reset_noise_scale: 0.01,
        }
    }

    pub fn double(facts: &'static EnvFacts) -> Pendulum {
        Pendulum {
            double: true,
            frame_skip: 5,
            healthy_reward: 10.0,
            reset_noise_scale: 0.1,
            ..Pendulum::single(facts)
        }
    }

    /// The double pendulum's step: Gymnasium's penalties on the tip's site and the hinges'
    /// velocities, numpy scalars squared with `**` (libm's `pow`).
    fn double_reward(&self, sim: &Sim, info: &mut Info) -> (f64, bool) {
        let tip = &sim.data.site_xpos()[..3];
        let (x, y) = (tip[0], tip[2]);
        let (v1, v2) = (sim.qvel()[1], sim.qvel()[2]);
        let dist_penalty = 0.01 * np_scalar_square(x) + np_scalar_square(y - 2.0);
        let vel_penalty = 0.001 * np_scalar_square(v1) + 0.005 * np_scalar_square(v2);
        let terminated = y <= 1.0;
        match self.version {
            // alive_bonus = 10, whatever happened.
            Version::V4 => ((10.0 - dist_penalty) - vel_penalty, terminated),
            Version::V5 => {
                let alive_bonus = self.healthy_reward * (!terminated) as u8 as f64;
                info.set("reward_survive", alive_bonus);
                info.set("distance_penalty", -dist_penalty);
                info.set("velocity_penalty", -vel_penalty);
                ((alive_bonus - dist_penalty) - vel_penalty, terminated)
            }
        }
    }
}

impl Configurable for Pendulum {
    fn options(&mut self) -> Vec<(&'static str, Opt<'_>)> {
        if self.version == Version::V4 {
            return Vec::new();
        }
        let mut options = vec![
            ("xml_file", Opt::Str(&mut self.xml_file)),
            ("frame_skip", Opt::Usize(&mut self.frame_skip)),
        ];
        if self.double {
            options.push(("healthy_reward", Opt::F64(&mut self.healthy_reward)));
        }
        options.push(("reset_noise_scale", Opt::F64(&mut self.reset_noise_scale)));
        options
    }
}

impl Task for Pendulum {
    config_fields!();
    fn obs_dim(&self, model: &Model) -> usize {
        if !self.double {
            return model.nq() + model.nv();
        }
        let constraint = match self.version {
            Version::V4 => model.nv(),
            Version::V5 => 1,
        };
        1 + 2 * (model.nq() - 1) + model.nv() + constraint
    }
    fn observe(&mut self, sim: &Sim, obs: &mut Vec<f64>) {
        obs.clear();
        let (qpos, qvel) = (sim.qpos(), sim.qvel());
        if !self.double {
            obs.extend_from_slice(qpos);
            obs.extend_from_slice(qvel);
            return;
        }
        obs.push(qpos[0]);
        obs.extend(qpos[1..].iter().map(|q| q.sin()));
        obs.extend(qpos[1..].iter().map(|q| q.cos()));
        obs.extend(qvel.iter().map(|&v| np_clip(v, -10.0, 10.0)));
        let constraint = sim.data.qfrc_constraint();
        let observed = match self.version {
            Version::V4 => constraint,
            Version::V5 => &constraint[..1],
        };
        obs.extend(observed.iter().map(|&f| np_clip(f, -10.0, 10.0)));
    }
    fn reward(
        &mut self,
        sim: &Sim,
        _before: [f64; 2],
        _after: [f64; 2],
        _action: &[f64],
        info: &mut Info,
    ) -> (f64, bool) {
        if self.double {
            return self.double_reward(sim, info);
        }
        // Terminated on the observation (qpos then qvel) Gymnasium has just made.
        let finite = sim.qpos().iter().chain(sim.qvel()).all(|s| s.is_finite());
        let terminated = !finite || sim.qpos()[1].abs() > 0.2;
        match self.version {
            Version::V4 => (1.0, terminated),
            Version::V5 => {
                let reward = (!terminated) as u8 as f64;
                info.set("reward_survive", reward);
                (reward, terminated)
            }
        }
    }
    fn reset_noise(&self, rng: &mut ResetRng, qpos: &mut [f64], qvel: &mut [f64]) {
        let s = self.reset_noise_scale;
        qpos.iter_mut().for_each(|q| *q += rng.uniform(-s, s));
        if self.double {
            qvel.iter_mut()
                .for_each(|q| *q += rng.standard_normal() * s);
        } else {
            qvel.iter_mut().for_each(|q| *q += rng.uniform(-s, s));
        }
    }
}
