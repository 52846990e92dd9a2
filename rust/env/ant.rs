//! Ant-v4 and Ant-v5, as gymnasium/envs/mujoco/ant_v4.py and ant_v5.py (v5 observes the
//! clipped contact forces of every body but the world by default: 105 dims).
use mjil_bindings::mujoco::Model;

use super::Version;
use super::facts::{Configurable, Ctor, EnvFacts, MAX_EPISODE_STEPS, ObsLayout};
use super::info::{Info, InfoKind};
use super::mujoco_env::{Sim, Task, config_fields, np_sum_squares};
use super::options::Opt;
use super::rng::ResetRng;
use crate::error::{Error, Result};

/// Ant-v4 and -v5 as Gymnasium registers them.
pub const ANT: &[EnvFacts] = &[
    ANT_V4,
    EnvFacts {
        id: "Ant-v5",
        version: Version::V5,
        info: &[
            ("x_position", InfoKind::F64),
            ("y_position", InfoKind::F64),
            ("distance_from_origin", InfoKind::F64),
            ("x_velocity", InfoKind::F64),
            ("y_velocity", InfoKind::F64),
            ("reward_forward", InfoKind::F64),
            ("reward_ctrl", InfoKind::ActionDtype),
            ("reward_contact", InfoKind::F64),
            ("reward_survive", InfoKind::F64),
        ],
        ..ANT_V4
    },
];

const ANT_V4: EnvFacts = EnvFacts {
    id: "Ant-v4",
    version: Version::V4,
    xml_file: "ant.xml",
    max_episode_steps: MAX_EPISODE_STEPS,
    // x and y: the ant walks on the plane.
    excluded_positions: 2,
    obs_layout: ObsLayout::State,
    reward: InfoKind::F64,
    info: &[
        ("reward_forward", InfoKind::F64),
        ("reward_ctrl", InfoKind::ActionDtype),
        // v4's healthy_reward multiplies a Python bool.
        ("reward_survive", InfoKind::PyFloat),
        ("x_position", InfoKind::F64),
        ("y_position", InfoKind::F64),
        ("distance_from_origin", InfoKind::F64),
        ("x_velocity", InfoKind::F64),
        ("y_velocity", InfoKind::F64),
        ("forward_reward", InfoKind::F64),
    ],
    task: &Ctor(Ant::new),
};

/// Ant's constructor arguments with Gymnasium's defaults. `use_contact_forces` is v4's
/// switch; `include_cfrc_ext_in_observation`, `main_body` and `forward_reward_weight` are v5's.
#[derive(Debug, Clone, PartialEq)]
pub struct Ant {
    facts: &'static EnvFacts,
    pub version: Version,
    pub xml_file: String,
    pub frame_skip: usize,
    pub forward_reward_weight: f64,
    pub ctrl_cost_weight: f64,
    pub use_contact_forces: bool,
    pub contact_cost_weight: f64,
    pub healthy_reward: f64,
    pub main_body: String,
    pub terminate_when_unhealthy: bool,
    pub healthy_z_range: (f64, f64),
    pub contact_force_range: (f64, f64),
    pub reset_noise_scale: f64,
    pub exclude_current_positions_from_observation: bool,
    pub include_cfrc_ext_in_observation: bool,
    main_body_id: usize,
    contact_forces: Vec<f64>,
}

impl Ant {
    pub fn new(facts: &'static EnvFacts) -> Ant {
        let version = facts.version;
        Ant {
            facts,
            version,
            xml_file: facts.xml_file.into(),
            frame_skip: 5,
            forward_reward_weight: 1.0,
            ctrl_cost_weight: 0.5,
            use_contact_forces: false,
            contact_cost_weight: 5e-4,
            healthy_reward: 1.0,
            main_body: match version {
                Version::V4 => "torso".into(),
                Version::V5 => "1".into(),
            },
            terminate_when_unhealthy: true,
            healthy_z_range: (0.2, 1.0),
            contact_force_range: (-1.0, 1.0),
            reset_noise_scale: 0.1,
            exclude_current_positions_from_observation: true,
            include_cfrc_ext_in_observation: true,
            main_body_id: 1,
            contact_forces: Vec::new(),
        }
    }

    /// Whether the observation holds contact forces, and from which body on.
    fn observed_contacts(&self) -> Option<usize> {
        match self.version {
            Version::V4 => self.use_contact_forces.then_some(0),
            Version::V5 => self.include_cfrc_ext_in_observation.then_some(1),
        }
    }

    fn is_healthy(&self, sim: &Sim) -> bool {
        let finite = sim.qpos().iter().chain(sim.qvel()).all(|s| s.is_finite());
        let z = sim.qpos()[2];
        finite && self.healthy_z_range.0 <= z && z <= self.healthy_z_range.1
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

impl Configurable for Ant {
    fn options(&mut self) -> Vec<(&'static str, Opt<'_>)> {
        let mut options = vec![
            ("xml_file", Opt::Str(&mut self.xml_file)),
            ("ctrl_cost_weight", Opt::F64(&mut self.ctrl_cost_weight)),
            (
                "contact_cost_weight",
                Opt::F64(&mut self.contact_cost_weight),
            ),
            ("healthy_reward", Opt::F64(&mut self.healthy_reward)),
            (
                "terminate_when_unhealthy",
                Opt::Bool(&mut self.terminate_when_unhealthy),
            ),
            ("healthy_z_range", Opt::Range(&mut self.healthy_z_range)),
            (
                "contact_force_range",
                Opt::Range(&mut self.contact_force_range),
            ),
            ("reset_noise_scale", Opt::F64(&mut self.reset_noise_scale)),
            (
                "exclude_current_positions_from_observation",
                Opt::Bool(&mut self.exclude_current_positions_from_observation),
            ),
        ];
        match self.version {
            Version::V5 => options.extend([
                ("frame_skip", Opt::Usize(&mut self.frame_skip)),
                (
                    "forward_reward_weight",
                    Opt::F64(&mut self.forward_reward_weight),
                ),
                ("main_body", Opt::Str(&mut self.main_body)),
                (
                    "include_cfrc_ext_in_observation",
                    Opt::Bool(&mut self.include_cfrc_ext_in_observation),
                ),
            ]),
            Version::V4 => {
                options.push((
                    "use_contact_forces",
                    Opt::Bool(&mut self.use_contact_forces),
                ));
            }
        }
        options
    }
}

impl Task for Ant {
    config_fields!();
    fn bind(&mut self, model: &Model) -> Result<()> {
        // v5's main_body is an int or a body name; v4 tracks the body named 'torso'.
        self.main_body_id = match self.main_body.parse::<usize>() {
            Ok(id) if id < model.nbody() => id,
            _ => model
                .body_id(&self.main_body)
                .ok_or_else(|| Error::BadOption {
                    env: self.facts.id.into(),
                    name: "main_body".into(),
                    expected: "a body id or body name of the model",
                    value: self.main_body.clone(),
                })?,
        };
        Ok(())
    }
    fn obs_dim(&self, model: &Model) -> usize {
        let skip = self
            .facts
            .skipped(self.exclude_current_positions_from_observation);
        let contacts = self
            .observed_contacts()
            .map_or(0, |first| (model.nbody() - first) * 6);
        model.nq() + model.nv() - skip + contacts
    }
    fn observe(&mut self, sim: &Sim, obs: &mut Vec<f64>) {
        obs.clear();
        let skip = self
            .facts
            .skipped(self.exclude_current_positions_from_observation);
        obs.extend_from_slice(&sim.qpos()[skip..]);
        obs.extend_from_slice(sim.qvel());
        if let Some(first) = self.observed_contacts() {
            sim.contact_forces_into(self.contact_force_range, &mut self.contact_forces);
            obs.extend_from_slice(&self.contact_forces[first * 6..]);
        }
    }
    fn position(&self, sim: &Sim) -> [f64; 2] {
        let xpos = sim.data.xpos();
        let b = self.main_body_id;
        [xpos[3 * b], xpos[3 * b + 1]]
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
        let (is_healthy, healthy_reward) = self.healthy(sim);
        let terminated = !is_healthy && self.terminate_when_unhealthy;
        let ctrl_cost = sim.ctrl_cost(self.ctrl_cost_weight, action);
        let mut contact_cost = || {
            sim.contact_forces_into(self.contact_force_range, &mut self.contact_forces);
            self.contact_cost_weight * np_sum_squares(&self.contact_forces)
        };
        match self.version {
            Version::V4 => {
                let forward_reward = x_velocity;
                let rewards = forward_reward + healthy_reward;
                let mut costs = ctrl_cost;
                info.set("reward_forward", forward_reward);
                info.set("reward_ctrl", -ctrl_cost);
                info.set("reward_survive", healthy_reward);
                info.set("x_position", after[0]);
                info.set("y_position", after[1]);
                info.set("distance_from_origin", norm2(after[0], after[1]));
                info.set("x_velocity", x_velocity);
                info.set("y_velocity", y_velocity);
                info.set("forward_reward", forward_reward);
                if self.use_contact_forces {
                    let c = contact_cost();
                    costs += c;
                    // Gymnasium v4 reports the contact cost under reward_ctrl (sic).
                    info.set("reward_ctrl", -c);
                }
                (rewards - costs, terminated)
            }
            Version::V5 => {
                let forward_reward = x_velocity * self.forward_reward_weight;
                let rewards = forward_reward + healthy_reward;
                let c = contact_cost();
                let costs = ctrl_cost + c;
                let qpos = sim.qpos();
                info.set("x_position", qpos[0]);
                info.set("y_position", qpos[1]);
                info.set("distance_from_origin", norm2(qpos[0], qpos[1]));
                info.set("x_velocity", x_velocity);
                info.set("y_velocity", y_velocity);
                info.set("reward_forward", forward_reward);
                info.set("reward_ctrl", -ctrl_cost);
                info.set("reward_contact", -c);
                info.set("reward_survive", healthy_reward);
                (rewards - costs, terminated)
            }
        }
    }
    fn info_kind(&self, key: &str) -> InfoKind {
        match (self.version, key) {
            // v4 reports the (float64) contact cost under reward_ctrl when it charges it.
            (Version::V4, "reward_ctrl") if self.use_contact_forces => InfoKind::F64,
            _ => self.facts.info_kind(key),
        }
    }
    fn reads_cfrc_ext(&self) -> bool {
        // v5 always charges the contact cost; v4 only observes and charges it on request.
        self.version == Version::V5 || self.use_contact_forces
    }
    fn health(&self, sim: &Sim) -> Option<(bool, f64)> {
        Some(self.healthy(sim))
    }
    fn reset_noise(&self, rng: &mut ResetRng, qpos: &mut [f64], qvel: &mut [f64]) {
        let s = self.reset_noise_scale;
        qpos.iter_mut().for_each(|q| *q += rng.uniform(-s, s));
        qvel.iter_mut()
            .for_each(|q| *q += s * rng.standard_normal());
    }
    fn reset_info(&self, sim: &Sim, info: &mut Info) {
        if self.version == Version::V5 {
            let qpos = sim.qpos();
            info.set("x_position", qpos[0]);
            info.set("y_position", qpos[1]);
            info.set("distance_from_origin", norm2(qpos[0], qpos[1]));
        }
    }
}

/// Gymnasium's `np.linalg.norm(xy, ord=2)`, through numpy's OpenBLAS kernel's dot.
fn norm2(x: f64, y: f64) -> f64 {
    super::numpy_blas::norm(&[x, y])
}
