//! Reacher-v4 and Reacher-v5, as gymnasium/envs/mujoco/reacher_v4.py and _v5.py: a two-joint
//! arm reaching for a target drawn at each reset. v4 rewards the state before the step.
use mjil_bindings::mujoco::Model;

use super::Version;
use super::facts::{Configurable, Ctor, EnvFacts, ObsLayout};
use super::info::{Info, InfoKind};
use super::mujoco_env::{Sim, Task, body_ids, config_fields};
use super::numpy_blas::norm;
use super::options::Opt;
use super::rng::ResetRng;
use crate::error::Result;

/// Reacher-v4 and -v5 as Gymnasium registers them (50 steps an episode).
pub const REACHER: &[EnvFacts] = &[
    V4,
    EnvFacts {
        id: "Reacher-v5",
        version: Version::V5,
        ..V4
    },
];

const V4: EnvFacts = EnvFacts {
    id: "Reacher-v4",
    version: Version::V4,
    xml_file: "reacher.xml",
    max_episode_steps: 50,
    excluded_positions: 0,
    // Cosines and sines of the joints, the target and the fingertip's offset from it.
    obs_layout: ObsLayout::Features,
    reward: InfoKind::F64,
    info: &[
        ("reward_dist", InfoKind::F64),
        ("reward_ctrl", InfoKind::ActionDtype),
    ],
    task: &Ctor(Reacher::new),
};

/// Reacher's constructor arguments with Gymnasium's defaults: v4 takes none (it fixes
/// `reacher.xml`, frame skip 2 and unit weights).
#[derive(Debug, Clone, PartialEq)]
pub struct Reacher {
    facts: &'static EnvFacts,
    pub version: Version,
    pub xml_file: String,
    pub frame_skip: usize,
    pub reward_dist_weight: f64,
    pub reward_control_weight: f64,
    /// The bodies `fingertip` and `target`.
    bodies: [usize; 2],
    /// v4's reward and its terms, computed before the step.
    before: (f64, f64, f64),
}

impl Reacher {
    pub fn new(facts: &'static EnvFacts) -> Reacher {
        Reacher {
            facts,
            version: facts.version,
            xml_file: facts.xml_file.into(),
            frame_skip: 2,
            reward_dist_weight: 1.0,
            reward_control_weight: 1.0,
            bodies: [0; 2],
            before: (0.0, 0.0, 0.0),
        }
    }

    /// `get_body_com("fingertip") - get_body_com("target")`.
    fn offset(&self, sim: &Sim) -> [f64; 3] {
        let (tip, target) = (sim.body_com(self.bodies[0]), sim.body_com(self.bodies[1]));
        std::array::from_fn(|i| tip[i] - target[i])
    }

    /// `_get_rew` (v5; v4's step is the same with unit weights): the reward, `reward_dist`
    /// and `reward_ctrl` (in the action's dtype, numpy's `-np.square(a).sum() * weight`).
    fn rewards(&self, sim: &Sim, action: &[f64]) -> (f64, f64, f64) {
        let reward_dist = -norm(&self.offset(sim)) * self.reward_dist_weight;
        let reward_ctrl = -sim.ctrl_cost(self.reward_control_weight, action);
        (reward_dist + reward_ctrl, reward_dist, reward_ctrl)
    }
}

impl Configurable for Reacher {
    fn options(&mut self) -> Vec<(&'static str, Opt<'_>)> {
        if self.version == Version::V4 {
            return Vec::new();
        }
        vec![
            ("xml_file", Opt::Str(&mut self.xml_file)),
            ("frame_skip", Opt::Usize(&mut self.frame_skip)),
            ("reward_dist_weight", Opt::F64(&mut self.reward_dist_weight)),
            (
                "reward_control_weight",
                Opt::F64(&mut self.reward_control_weight),
            ),
        ]
    }
}

impl Task for Reacher {
    config_fields!();
    fn bind(&mut self, model: &Model) -> Result<()> {
        let expected = "a model with bodies 'fingertip' and 'target'";
        let names = ["fingertip", "target"];
        self.bodies = body_ids(self.facts.id, model, &self.xml_file, names, expected)?;
        Ok(())
    }
    fn obs_dim(&self, model: &Model) -> usize {
        let offset = match self.version {
            Version::V4 => 3,
            Version::V5 => 2,
        };
        4 + (model.nq() - 2) + 2 + offset
    }
    fn observe(&mut self, sim: &Sim, obs: &mut Vec<f64>) {
        obs.clear();
        let (qpos, qvel) = (sim.qpos(), sim.qvel());
        obs.extend(qpos[..2].iter().map(|q| q.cos()));
        obs.extend(qpos[..2].iter().map(|q| q.sin()));
        obs.extend_from_slice(&qpos[2..]);
        obs.extend_from_slice(&qvel[..2]);
        let offset = self.offset(sim);
        match self.version {
            Version::V4 => obs.extend_from_slice(&offset),
            Version::V5 => obs.extend_from_slice(&offset[..2]),
        }
    }
    fn pre_step(&mut self, sim: &Sim, action: &[f64]) {
        if self.version == Version::V4 {
            self.before = self.rewards(sim, action);
        }
    }
    fn reward(
        &mut self,
        sim: &Sim,
        _before: [f64; 2],
        _after: [f64; 2],
        action: &[f64],
        info: &mut Info,
    ) -> (f64, bool) {
        let (reward, reward_dist, reward_ctrl) = match self.version {
            // v4 rewards where the fingertip was before the action moved it.
            Version::V4 => self.before,
            Version::V5 => self.rewards(sim, action),
        };
        info.set("reward_dist", reward_dist);
        info.set("reward_ctrl", reward_ctrl);
        (reward, false)
    }
    fn reset_noise(&self, rng: &mut ResetRng, qpos: &mut [f64], qvel: &mut [f64]) {
        // Noise on every qpos, the target's included, which the goal then overwrites.
        qpos.iter_mut().for_each(|q| *q += rng.uniform(-0.1, 0.1));
        // The goal: drawn in the square until it lies inside the disc of radius 0.2.
        let goal = loop {
            let goal = [rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2)];
            if norm(&goal) < 0.2 {
                break goal;
            }
        };
        let n = qpos.len();
        qpos[n - 2..].copy_from_slice(&goal);
        qvel.iter_mut()
            .for_each(|q| *q += rng.uniform(-0.005, 0.005));
        let n = qvel.len();
        qvel[n - 2..].fill(0.0);
    }
}
