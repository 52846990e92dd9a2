//! Pusher-v5, as gymnasium/envs/mujoco/pusher_v5.py: a seven-joint arm pushing a cylinder to
//! a goal. (Pusher-v4 refuses MuJoCo 3, so only v5 is reproduced.)
use mjil_bindings::mujoco::Model;

use super::Version;
use super::facts::{Configurable, Ctor, EnvFacts, ObsLayout};
use super::info::{Info, InfoKind};
use super::mujoco_env::{Sim, Task, body_ids, config_fields};
use super::numpy_blas::norm;
use super::options::Opt;
use super::rng::ResetRng;
use crate::error::Result;

/// Pusher-v5 as Gymnasium registers it (100 steps an episode).
pub const PUSHER: &[EnvFacts] = &[EnvFacts {
    id: "Pusher-v5",
    version: Version::V5,
    xml_file: "pusher_v5.xml",
    max_episode_steps: 100,
    excluded_positions: 0,
    // The arm's qpos and qvel, then three body positions: the object's state is not in it.
    obs_layout: ObsLayout::Features,
    reward: InfoKind::F64,
    info: &[
        ("reward_dist", InfoKind::F64),
        ("reward_ctrl", InfoKind::ActionDtype),
        ("reward_near", InfoKind::F64),
    ],
    task: &Ctor(Pusher::new),
}];

/// The arm's joints: the observation's leading qpos and qvel.
const ARM: usize = 7;

/// Pusher's constructor arguments with Gymnasium's defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct Pusher {
    facts: &'static EnvFacts,
    pub xml_file: String,
    pub frame_skip: usize,
    pub reward_near_weight: f64,
    pub reward_dist_weight: f64,
    pub reward_control_weight: f64,
    /// The bodies `tips_arm`, `object` and `goal`.
    bodies: [usize; 3],
}

impl Pusher {
    pub fn new(facts: &'static EnvFacts) -> Pusher {
        Pusher {
            facts,
            xml_file: facts.xml_file.into(),
            frame_skip: 5,
            reward_near_weight: 0.5,
            reward_dist_weight: 1.0,
            reward_control_weight: 0.1,
            bodies: [0; 3],
        }
    }
}

/// `a - b` of two body positions.
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| a[i] - b[i])
}

impl Configurable for Pusher {
    fn options(&mut self) -> Vec<(&'static str, Opt<'_>)> {
        vec![
            ("xml_file", Opt::Str(&mut self.xml_file)),
            ("frame_skip", Opt::Usize(&mut self.frame_skip)),
            ("reward_near_weight", Opt::F64(&mut self.reward_near_weight)),
            ("reward_dist_weight", Opt::F64(&mut self.reward_dist_weight)),
            (
                "reward_control_weight",
                Opt::F64(&mut self.reward_control_weight),
            ),
        ]
    }
}

impl Task for Pusher {
    config_fields!();
    fn bind(&mut self, model: &Model) -> Result<()> {
        let expected = "a model with bodies 'tips_arm', 'object' and 'goal'";
        let names = ["tips_arm", "object", "goal"];
        self.bodies = body_ids(self.facts.id, model, &self.xml_file, names, expected)?;
        Ok(())
    }
    fn obs_dim(&self, _model: &Model) -> usize {
        2 * ARM + 3 * self.bodies.len()
    }
    fn observe(&mut self, sim: &Sim, obs: &mut Vec<f64>) {
        obs.clear();
        obs.extend_from_slice(&sim.qpos()[..ARM]);
        obs.extend_from_slice(&sim.qvel()[..ARM]);
        for &body in &self.bodies {
            obs.extend_from_slice(&sim.body_com(body));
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
        let [tips_arm, object, goal] = self.bodies.map(|b| sim.body_com(b));
        let reward_near = -norm(&sub(object, tips_arm)) * self.reward_near_weight;
        let reward_dist = -norm(&sub(object, goal)) * self.reward_dist_weight;
        let reward_ctrl = -sim.ctrl_cost(self.reward_control_weight, action);
        info.set("reward_dist", reward_dist);
        info.set("reward_ctrl", reward_ctrl);
        info.set("reward_near", reward_near);
        ((reward_dist + reward_ctrl) + reward_near, false)
    }
    fn reset_noise(&self, rng: &mut ResetRng, qpos: &mut [f64], qvel: &mut [f64]) {
        // No noise on the arm (Gymnasium's qpos is init_qpos itself, which it then edits).
        // The cylinder: drawn in its box until it is more than 0.17 from the goal at (0, 0).
        let cylinder = loop {
            let c = [rng.uniform(-0.3, 0.0), rng.uniform(-0.2, 0.2)];
            if norm(&c) > 0.17 {
                break c;
            }
        };
        let n = qpos.len();
        qpos[n - 4..n - 2].copy_from_slice(&cylinder);
        qpos[n - 2..].fill(0.0);
        qvel.iter_mut()
            .for_each(|q| *q += rng.uniform(-0.005, 0.005));
        let n = qvel.len();
        qvel[n - 4..].fill(0.0);
    }
}
