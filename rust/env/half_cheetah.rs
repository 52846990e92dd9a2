//! HalfCheetah-v4 and HalfCheetah-v5, as gymnasium/envs/mujoco/half_cheetah_v4.py and _v5.py.
use mjil_bindings::mujoco::Model;

use super::Version;
use super::facts::{Configurable, Ctor, EnvFacts, MAX_EPISODE_STEPS, ObsLayout};
use super::info::{Info, InfoKind};
use super::mujoco_env::{Sim, Task, config_fields};
use super::options::Opt;
use super::rng::ResetRng;

/// HalfCheetah-v4 and -v5 as Gymnasium registers them.
pub const HALF_CHEETAH: &[EnvFacts] = &[
    V4,
    EnvFacts {
        id: "HalfCheetah-v5",
        version: Version::V5,
        info: &[
            ("x_position", InfoKind::F64),
            ("x_velocity", InfoKind::F64),
            ("reward_forward", InfoKind::F64),
            ("reward_ctrl", InfoKind::ActionDtype),
        ],
        ..V4
    },
];

const V4: EnvFacts = EnvFacts {
    id: "HalfCheetah-v4",
    version: Version::V4,
    xml_file: "half_cheetah.xml",
    max_episode_steps: MAX_EPISODE_STEPS,
    excluded_positions: 1,
    obs_layout: ObsLayout::State,
    reward: InfoKind::F64,
    info: &[
        ("x_position", InfoKind::F64),
        ("x_velocity", InfoKind::F64),
        ("reward_run", InfoKind::F64),
        ("reward_ctrl", InfoKind::ActionDtype),
    ],
    task: &Ctor(HalfCheetah::new),
};

/// The arguments HalfCheetah and Swimmer both take (all they take but v5's `xml_file` and
/// `frame_skip`), by Gymnasium's names.
#[derive(Debug, Clone, PartialEq)]
pub struct ForwardArgs {
    pub forward_reward_weight: f64,
    pub ctrl_cost_weight: f64,
    pub reset_noise_scale: f64,
    pub exclude_current_positions_from_observation: bool,
}

impl ForwardArgs {
    /// Each argument bound to its field, then v5's `xml_file` and `frame_skip`.
    pub fn options<'a>(
        &'a mut self,
        version: Version,
        xml_file: &'a mut String,
        frame_skip: &'a mut usize,
    ) -> Vec<(&'static str, Opt<'a>)> {
        let mut options = vec![
            (
                "forward_reward_weight",
                Opt::F64(&mut self.forward_reward_weight),
            ),
            ("ctrl_cost_weight", Opt::F64(&mut self.ctrl_cost_weight)),
            ("reset_noise_scale", Opt::F64(&mut self.reset_noise_scale)),
            (
                "exclude_current_positions_from_observation",
                Opt::Bool(&mut self.exclude_current_positions_from_observation),
            ),
        ];
        if version == Version::V5 {
            options.push(("xml_file", Opt::Str(xml_file)));
            options.push(("frame_skip", Opt::Usize(frame_skip)));
        }
        options
    }
}

/// HalfCheetah's constructor arguments with Gymnasium's defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct HalfCheetah {
    facts: &'static EnvFacts,
    pub version: Version,
    pub xml_file: String,
    pub frame_skip: usize,
    pub args: ForwardArgs,
}

impl HalfCheetah {
    pub fn new(facts: &'static EnvFacts) -> HalfCheetah {
        HalfCheetah {
            facts,
            version: facts.version,
            xml_file: facts.xml_file.into(),
            frame_skip: 5,
            args: ForwardArgs {
                forward_reward_weight: 1.0,
                ctrl_cost_weight: 0.1,
                reset_noise_scale: 0.1,
                exclude_current_positions_from_observation: true,
            },
        }
    }
}

impl Configurable for HalfCheetah {
    fn options(&mut self) -> Vec<(&'static str, Opt<'_>)> {
        self.args
            .options(self.version, &mut self.xml_file, &mut self.frame_skip)
    }
}

impl Task for HalfCheetah {
    config_fields!();
    fn obs_dim(&self, model: &Model) -> usize {
        let skip = self
            .facts
            .skipped(self.args.exclude_current_positions_from_observation);
        model.nq() + model.nv() - skip
    }
    fn observe(&mut self, sim: &Sim, obs: &mut Vec<f64>) {
        obs.clear();
        let skip = self
            .facts
            .skipped(self.args.exclude_current_positions_from_observation);
        obs.extend_from_slice(&sim.qpos()[skip..]);
        obs.extend_from_slice(sim.qvel());
    }
    fn position(&self, sim: &Sim) -> [f64; 2] {
        [sim.qpos()[0], 0.0]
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
        let ctrl_cost = sim.ctrl_cost(self.args.ctrl_cost_weight, action);
        let forward_reward = self.args.forward_reward_weight * x_velocity;
        let reward = forward_reward - ctrl_cost;
        info.set("x_position", after[0]);
        info.set("x_velocity", x_velocity);
        match self.version {
            Version::V4 => info.set("reward_run", forward_reward),
            Version::V5 => info.set("reward_forward", forward_reward),
        }
        info.set("reward_ctrl", -ctrl_cost);
        (reward, false)
    }
    fn reset_noise(&self, rng: &mut ResetRng, qpos: &mut [f64], qvel: &mut [f64]) {
        let s = self.args.reset_noise_scale;
        qpos.iter_mut().for_each(|q| *q += rng.uniform(-s, s));
        qvel.iter_mut()
            .for_each(|q| *q += s * rng.standard_normal());
    }
    fn reset_info(&self, sim: &Sim, info: &mut Info) {
        if self.version == Version::V5 {
            info.set("x_position", sim.qpos()[0]);
        }
    }
}
