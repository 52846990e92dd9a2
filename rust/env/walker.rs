//! Hopper and Walker2d (v4 and v5): Gymnasium's two planar walkers, hopper_v4.py/_v5.py and
//! walker2d_v4.py/_v5.py, which share their observation, reward and reset noise and differ
//! in XML, health ranges and Hopper's extra `healthy_state_range`.
use mjil_bindings::mujoco::Model;

use super::Version;
use super::facts::{Configurable, Ctor, EnvFacts, MAX_EPISODE_STEPS, ObsLayout};
use super::info::{Info, InfoKind};
use super::mujoco_env::{Sim, Task, config_fields, np_clip};
use super::options::Opt;
use super::rng::ResetRng;

/// Hopper-v4 and -v5 as Gymnasium registers them.
pub const HOPPER: &[EnvFacts] = &[
    HOPPER_V4,
    EnvFacts {
        id: "Hopper-v5",
        version: Version::V5,
        // Hopper-v5's healthy_reward multiplies a Python bool (Walker2d-v5's a numpy one).
        info: &v5_info(InfoKind::PyFloat),
        ..HOPPER_V4
    },
];

/// Walker2d-v4 and -v5; v5 loads its own `walker2d_v5.xml` (both feet with the same friction).
pub const WALKER2D: &[EnvFacts] = &[
    WALKER2D_V4,
    EnvFacts {
        id: "Walker2d-v5",
        version: Version::V5,
        xml_file: "walker2d_v5.xml",
        info: &v5_info(InfoKind::F64),
        ..WALKER2D_V4
    },
];

const HOPPER_V4: EnvFacts = EnvFacts {
    id: "Hopper-v4",
    version: Version::V4,
    xml_file: "hopper.xml",
    max_episode_steps: MAX_EPISODE_STEPS,
    excluded_positions: 1,
    obs_layout: ObsLayout::State,
    reward: InfoKind::F64,
    // v4's info holds only the position and velocity; v5 adds the reward terms.
    info: &[("x_position", InfoKind::F64), ("x_velocity", InfoKind::F64)],
    task: &Ctor(Walker::hopper),
};

const WALKER2D_V4: EnvFacts = EnvFacts {
    id: "Walker2d-v4",
    xml_file: "walker2d.xml",
    task: &Ctor(Walker::walker2d),
    ..HOPPER_V4
};

/// The v5 step info, whose `reward_survive` is of type `survive`.
const fn v5_info(survive: InfoKind) -> [(&'static str, InfoKind); 6] {
    [
        ("x_position", InfoKind::F64),
        ("z_distance_from_origin", InfoKind::F64),
        ("x_velocity", InfoKind::F64),
        ("reward_forward", InfoKind::F64),
        ("reward_ctrl", InfoKind::ActionDtype),
        ("reward_survive", survive),
    ]
}

/// The constructor arguments with Gymnasium's defaults (`xml_file` and `frame_skip` are
/// arguments from v5 on; v4 fixes them to the same values). `healthy_state_range` is
/// Hopper's only (`None` for Walker2d).
#[derive(Debug, Clone, PartialEq)]
pub struct Walker {
    facts: &'static EnvFacts,
    pub version: Version,
    pub xml_file: String,
    pub frame_skip: usize,
    pub forward_reward_weight: f64,
    pub ctrl_cost_weight: f64,
    pub healthy_reward: f64,
    pub terminate_when_unhealthy: bool,
    pub healthy_state_range: Option<(f64, f64)>,
    pub healthy_z_range: (f64, f64),
    pub healthy_angle_range: (f64, f64),
    pub reset_noise_scale: f64,
    pub exclude_current_positions_from_observation: bool,
}

impl Walker {
    pub fn hopper(facts: &'static EnvFacts) -> Walker {
        Walker {
            facts,
            version: facts.version,
            xml_file: facts.xml_file.into(),
            frame_skip: 4,
            forward_reward_weight: 1.0,
            ctrl_cost_weight: 1e-3,
            healthy_reward: 1.0,
            terminate_when_unhealthy: true,
            healthy_state_range: Some((-100.0, 100.0)),
            healthy_z_range: (0.7, f64::INFINITY),
            healthy_angle_range: (-0.2, 0.2),
            reset_noise_scale: 5e-3,
            exclude_current_positions_from_observation: true,
        }
    }

    pub fn walker2d(facts: &'static EnvFacts) -> Walker {
        Walker {
            healthy_state_range: None,
            healthy_z_range: (0.8, 2.0),
            healthy_angle_range: (-1.0, 1.0),
            ..Walker::hopper(facts)
        }
    }

    fn is_healthy(&self, sim: &Sim) -> bool {
        let qpos = sim.qpos();
        let (z, angle) = (qpos[1], qpos[2]);
        // Hopper: state_vector()[2:], i.e. qpos[2:] then all of qvel, strictly inside.
        let healthy_state = self.healthy_state_range.is_none_or(|(lo, hi)| {
            qpos[2..]
                .iter()
                .chain(sim.qvel())
                .all(|&s| lo < s && s < hi)
        });
        let healthy_z = self.healthy_z_range.0 < z && z < self.healthy_z_range.1;
        let healthy_angle =
            self.healthy_angle_range.0 < angle && angle < self.healthy_angle_range.1;
        healthy_state && healthy_z && healthy_angle
    }

    /// `is_healthy` and Gymnasium's `healthy_reward` property.
    fn healthy(&self, sim: &Sim) -> (bool, f64) {
        let h = self.is_healthy(sim);
        let v = self.version;
        (
            h,
            v.healthy_reward(h, self.terminate_when_unhealthy, self.healthy_reward),
        )
    }
}

impl Configurable for Walker {
    fn options(&mut self) -> Vec<(&'static str, Opt<'_>)> {
        let mut options = vec![
            (
                "forward_reward_weight",
                Opt::F64(&mut self.forward_reward_weight),
            ),
            ("ctrl_cost_weight", Opt::F64(&mut self.ctrl_cost_weight)),
            ("healthy_reward", Opt::F64(&mut self.healthy_reward)),
            (
                "terminate_when_unhealthy",
                Opt::Bool(&mut self.terminate_when_unhealthy),
            ),
            ("healthy_z_range", Opt::Range(&mut self.healthy_z_range)),
            (
                "healthy_angle_range",
                Opt::Range(&mut self.healthy_angle_range),
            ),
            ("reset_noise_scale", Opt::F64(&mut self.reset_noise_scale)),
            (
                "exclude_current_positions_from_observation",
                Opt::Bool(&mut self.exclude_current_positions_from_observation),
            ),
        ];
        if let Some(range) = &mut self.healthy_state_range {
            options.push(("healthy_state_range", Opt::Range(range)));
        }
        if self.version == Version::V5 {
            options.push(("xml_file", Opt::Str(&mut self.xml_file)));
            options.push(("frame_skip", Opt::Usize(&mut self.frame_skip)));
        }
        options
    }
}

impl Task for Walker {
    config_fields!();
    fn obs_dim(&self, model: &Model) -> usize {
        let skip = self
            .facts
            .skipped(self.exclude_current_positions_from_observation);
        model.nq() + model.nv() - skip
    }
    fn observe(&mut self, sim: &Sim, obs: &mut Vec<f64>) {
        obs.clear();
        let skip = self
            .facts
            .skipped(self.exclude_current_positions_from_observation);
        obs.extend_from_slice(&sim.qpos()[skip..]);
        obs.extend(sim.qvel().iter().map(|&v| np_clip(v, -10.0, 10.0)));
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
        let ctrl_cost = sim.ctrl_cost(self.ctrl_cost_weight, action);
        let forward_reward = self.forward_reward_weight * x_velocity;
        let (is_healthy, healthy_reward) = self.healthy(sim);
        let reward = (forward_reward + healthy_reward) - ctrl_cost;
        let terminated = !is_healthy && self.terminate_when_unhealthy;
        info.set("x_position", after[0]);
        if self.version == Version::V5 {
            info.set("z_distance_from_origin", sim.qpos()[1] - sim.init_qpos[1]);
        }
        info.set("x_velocity", x_velocity);
        if self.version == Version::V5 {
            info.set("reward_forward", forward_reward);
            info.set("reward_ctrl", -ctrl_cost);
            info.set("reward_survive", healthy_reward);
        }
        (reward, terminated)
    }
    fn health(&self, sim: &Sim) -> Option<(bool, f64)> {
        Some(self.healthy(sim))
    }
    fn reset_noise(&self, rng: &mut ResetRng, qpos: &mut [f64], qvel: &mut [f64]) {
        let s = self.reset_noise_scale;
        qpos.iter_mut().for_each(|q| *q += rng.uniform(-s, s));
        qvel.iter_mut().for_each(|q| *q += rng.uniform(-s, s));
    }
    fn reset_info(&self, sim: &Sim, info: &mut Info) {
        if self.version == Version::V5 {
            info.set("x_position", sim.qpos()[0]);
            info.set("z_distance_from_origin", sim.qpos()[1] - sim.init_qpos[1]);
        }
    }
}
