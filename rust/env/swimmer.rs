//! Swimmer-v4 and Swimmer-v5, as gymnasium/envs/mujoco/swimmer_v4.py and _v5.py: a three-link
//! snake in a viscous fluid, rewarded for its x velocity; it never terminates.
use mjil_bindings::mujoco::Model;

use super::Version;
use super::facts::{Configurable, Ctor, EnvFacts, MAX_EPISODE_STEPS, ObsLayout};
use super::half_cheetah::ForwardArgs;
use super::info::{Info, InfoKind};
use super::mujoco_env::{Sim, Task, config_fields};
use super::numpy_blas::norm;
use super::options::Opt;
use super::rng::ResetRng;

/// Swimmer-v4 and -v5 as Gymnasium registers them.
pub const SWIMMER: &[EnvFacts] = &[
    V4,
    EnvFacts {
        id: "Swimmer-v5",
        version: Version::V5,
        info: &[
            ("x_position", InfoKind::F64),
            ("y_position", InfoKind::F64),
            ("distance_from_origin", InfoKind::F64),
            ("x_velocity", InfoKind::F64),
            ("y_velocity", InfoKind::F64),
            ("reward_forward", InfoKind::F64),
            ("reward_ctrl", InfoKind::ActionDtype),
        ],
        ..V4
    },
];

const V4: EnvFacts = EnvFacts {
    id: "Swimmer-v4",
    version: Version::V4,
    xml_file: "swimmer.xml",
    max_episode_steps: MAX_EPISODE_STEPS,
    // x and y of the front tip: the fluid is the same everywhere.
    excluded_positions: 2,
    obs_layout: ObsLayout::State,
    reward: InfoKind::F64,
    info: &[
        ("reward_fwd", InfoKind::F64),
        ("reward_ctrl", InfoKind::ActionDtype),
        ("x_position", InfoKind::F64),
        ("y_position", InfoKind::F64),
        ("distance_from_origin", InfoKind::F64),
        ("x_velocity", InfoKind::F64),
        ("y_velocity", InfoKind::F64),
        ("forward_reward", InfoKind::F64),
    ],
    task: &Ctor(Swimmer::new),
};

/// Swimmer's constructor arguments with Gymnasium's defaults: HalfCheetah's, other values.
#[derive(Debug, Clone, PartialEq)]
pub struct Swimmer {
    facts: &'static EnvFacts,
    pub version: Version,
    pub xml_file: String,
    pub frame_skip: usize,
    pub args: ForwardArgs,
}

impl Swimmer {
    pub fn new(facts: &'static EnvFacts) -> Swimmer {
        Swimmer {
            facts,
            version: facts.version,
            xml_file: facts.xml_file.into(),
            frame_skip: 4,
            args: ForwardArgs {
                forward_reward_weight: 1.0,
                ctrl_cost_weight: 1e-4,
                reset_noise_scale: 0.1,
                exclude_current_positions_from_observation: true,
            },
        }
    }

    fn skipped(&self) -> usize {
        self.facts
            .skipped(self.args.exclude_current_positions_from_observation)
    }
}

impl Configurable for Swimmer {
    fn options(&mut self) -> Vec<(&'static str, Opt<'_>)> {
        self.args
            .options(self.version, &mut self.xml_file, &mut self.frame_skip)
    }
}

impl Task for Swimmer {
    config_fields!();
    fn obs_dim(&self, model: &Model) -> usize {
        model.nq() + model.nv() - self.skipped()
    }
    fn observe(&mut self, sim: &Sim, obs: &mut Vec<f64>) {
        obs.clear();
        obs.extend_from_slice(&sim.qpos()[self.skipped()..]);
        obs.extend_from_slice(sim.qvel());
    }
    fn position(&self, sim: &Sim) -> [f64; 2] {
        [sim.qpos()[0], sim.qpos()[1]]
    }
    fn reward(
        &mut self,
        sim: &Sim,
        before: [f64; 2],
        after: [f64; 2],
        action: &[f64],
        info: &mut Info,
    ) -> (f64, bool) {
        let x_velocity = (after[0] - before[0]) / sim.dt;
        let y_velocity = (after[1] - before[1]) / sim.dt;
        let forward_reward = self.args.forward_reward_weight * x_velocity;
        let ctrl_cost = sim.ctrl_cost(self.args.ctrl_cost_weight, action);
        if self.version == Version::V4 {
            info.set("reward_fwd", forward_reward);
            info.set("reward_ctrl", -ctrl_cost);
        }
        info.set("x_position", after[0]);
        info.set("y_position", after[1]);
        info.set("distance_from_origin", norm(&after));
        info.set("x_velocity", x_velocity);
        info.set("y_velocity", y_velocity);
        match self.version {
            Version::V4 => info.set("forward_reward", forward_reward),
            Version::V5 => {
                info.set("reward_forward", forward_reward);
                info.set("reward_ctrl", -ctrl_cost);
            }
        }
        (forward_reward - ctrl_cost, false)
    }
    fn reset_noise(&self, rng: &mut ResetRng, qpos: &mut [f64], qvel: &mut [f64]) {
        let s = self.args.reset_noise_scale;
        qpos.iter_mut().for_each(|q| *q += rng.uniform(-s, s));
        qvel.iter_mut().for_each(|q| *q += rng.uniform(-s, s));
    }
    fn reset_info(&self, sim: &Sim, info: &mut Info) {
        if self.version == Version::V5 {
            let qpos = sim.qpos();
            info.set("x_position", qpos[0]);
            info.set("y_position", qpos[1]);
            info.set("distance_from_origin", norm(&qpos[..2]));
        }
    }
}
