//! Humanoid-v4/v5 and HumanoidStandup-v4/v5, as gymnasium/envs/mujoco/humanoid_v4.py,
//! humanoid_v5.py, humanoidstandup_v4.py and humanoidstandup_v5.py: the 3D humanoid walking
//! forward, or rising from the ground. v5 observes `cinert`, `cvel` and `cfrc_ext` without the
//! world body and `qfrc_actuator` without the free joint (348 values), charges Humanoid's
//! contact cost (v4's is always 0: it never enters its reward or info), and reports the
//! tendons' lengths and velocities as arrays in `info`.
use mjil_bindings::mujoco::Model;

use super::Version;
use super::facts::{Configurable, Ctor, EnvFacts, MAX_EPISODE_STEPS, ObsLayout};
use super::info::{Info, InfoKind};
use super::mujoco_env::{Sim, Task, config_fields, np_sum, np_sum_squares};
use super::numpy_blas::norm;
use super::options::Opt;
use super::rng::ResetRng;

/// Humanoid-v4 and -v5 as Gymnasium registers them.
pub const HUMANOID: &[EnvFacts] = &[
    HUMANOID_V4,
    EnvFacts {
        id: "Humanoid-v5",
        version: Version::V5,
        info: &[
            ("x_position", InfoKind::F64),
            ("y_position", InfoKind::F64),
            ("tendon_length", InfoKind::Array),
            ("tendon_velocity", InfoKind::Array),
            ("distance_from_origin", InfoKind::F64),
            ("x_velocity", InfoKind::F64),
            ("y_velocity", InfoKind::F64),
            // is_healthy * healthy_reward: numpy's bool (of a comparison with qpos[2]) times a
            // float.
            ("reward_survive", InfoKind::F64),
            ("reward_forward", InfoKind::F64),
            ("reward_ctrl", InfoKind::F64),
            ("reward_contact", InfoKind::F64),
        ],
        ..HUMANOID_V4
    },
];

/// HumanoidStandup-v4 (no constructor arguments) and -v5.
pub const HUMANOID_STANDUP: &[EnvFacts] = &[
    STANDUP_V4,
    EnvFacts {
        id: "HumanoidStandup-v5",
        version: Version::V5,
        info: &[
            ("x_position", InfoKind::F64),
            ("y_position", InfoKind::F64),
            ("z_distance_from_origin", InfoKind::F64),
            ("tendon_length", InfoKind::Array),
            ("tendon_velocity", InfoKind::Array),
            ("reward_linup", InfoKind::F64),
            ("reward_quadctrl", InfoKind::F64),
            ("reward_impact", InfoKind::F64),
        ],
        ..STANDUP_V4
    },
];

const STANDUP_V4: EnvFacts = EnvFacts {
    id: "HumanoidStandup-v4",
    xml_file: "humanoidstandup.xml",
    info: &[
        ("reward_linup", InfoKind::F64),
        ("reward_quadctrl", InfoKind::F64),
        ("reward_impact", InfoKind::F64),
    ],
    task: &Ctor(Humanoid::standup),
    ..HUMANOID_V4
};

const HUMANOID_V4: EnvFacts = EnvFacts {
    id: "Humanoid-v4",
    version: Version::V4,
    xml_file: "humanoid.xml",
    max_episode_steps: MAX_EPISODE_STEPS,
    // x and y of the torso; then qvel, cinert, cvel, qfrc_actuator and cfrc_ext.
    excluded_positions: 2,
    obs_layout: ObsLayout::State,
    reward: InfoKind::F64,
    // The control cost is of `data.ctrl`, float64 whatever the action's dtype.
    info: &[
        ("reward_linvel", InfoKind::F64),
        ("reward_quadctrl", InfoKind::F64),
        // float(is_healthy or terminate_when_unhealthy) * healthy_reward
        ("reward_alive", InfoKind::PyFloat),
        ("x_position", InfoKind::F64),
        ("y_position", InfoKind::F64),
        ("distance_from_origin", InfoKind::F64),
        ("x_velocity", InfoKind::F64),
        ("y_velocity", InfoKind::F64),
        ("forward_reward", InfoKind::F64),
    ],
    task: &Ctor(Humanoid::walk),
};

/// The constructor arguments of Humanoid and HumanoidStandup with Gymnasium's defaults (the
/// fields of the other env or version are unused). HumanoidStandup-v4 takes none.
#[derive(Debug, Clone, PartialEq)]
pub struct Humanoid {
    facts: &'static EnvFacts,
    pub version: Version,
    /// HumanoidStandup (rewarded for height) rather than Humanoid (for x velocity).
    pub standup: bool,
    pub xml_file: String,
    pub frame_skip: usize,
    pub forward_reward_weight: f64,
    pub ctrl_cost_weight: f64,
    pub contact_cost_weight: f64,
    pub contact_cost_range: (f64, f64),
    pub healthy_reward: f64,
    pub terminate_when_unhealthy: bool,
    pub healthy_z_range: (f64, f64),
    /// HumanoidStandup-v5's; Gymnasium 1.4.0 stores it and never reads it (kept so).
    pub uph_cost_weight: f64,
    pub impact_cost_weight: f64,
    pub impact_cost_range: (f64, f64),
    pub reset_noise_scale: f64,
    pub exclude_current_positions_from_observation: bool,
    pub include_cinert_in_observation: bool,
    pub include_cvel_in_observation: bool,
    pub include_qfrc_actuator_in_observation: bool,
    pub include_cfrc_ext_in_observation: bool,
}

impl Humanoid {
    pub fn walk(facts: &'static EnvFacts) -> Humanoid {
        Humanoid {
            facts,
            version: facts.version,
            standup: false,
            xml_file: facts.xml_file.into(),
            frame_skip: 5,
            forward_reward_weight: 1.25,
            ctrl_cost_weight: 0.1,
            contact_cost_weight: 5e-7,
            contact_cost_range: (f64::NEG_INFINITY, 10.0),
            healthy_reward: 5.0,
            terminate_when_unhealthy: true,
            healthy_z_range: (1.0, 2.0),
            uph_cost_weight: 1.0,
            impact_cost_weight: 0.5e-6,
            impact_cost_range: (f64::NEG_INFINITY, 10.0),
            reset_noise_scale: 0.01,
            exclude_current_positions_from_observation: true,
            include_cinert_in_observation: true,
            include_cvel_in_observation: true,
            include_qfrc_actuator_in_observation: true,
            include_cfrc_ext_in_observation: true,
        }
    }

    pub fn standup(facts: &'static EnvFacts) -> Humanoid {
        Humanoid {
            standup: true,
            ..Humanoid::walk(facts)
        }
    }

    fn skipped(&self) -> usize {
        self.facts
            .skipped(self.exclude_current_positions_from_observation)
    }

    /// The observed parts after `qpos` and `qvel`: v4 all of them whole, v5 those included,
    /// without the world body (and the free joint's 6 actuator forces).
    fn parts<'a>(&self, sim: &'a Sim) -> [&'a [f64]; 4] {
        let d = &sim.data;
        let (cinert, cvel, qfrc, cfrc) = (d.cinert(), d.cvel(), d.qfrc_actuator(), d.cfrc_ext());
        match self.version {
            Version::V4 => [cinert, cvel, qfrc, cfrc],
            Version::V5 => [
                if self.include_cinert_in_observation {
                    &cinert[10..]
                } else {
                    &[]
                },
                if self.include_cvel_in_observation {
                    &cvel[6..]
                } else {
                    &[]
                },
                if self.include_qfrc_actuator_in_observation {
                    &qfrc[6..]
                } else {
                    &[]
                },
                if self.include_cfrc_ext_in_observation {
                    &cfrc[6..]
                } else {
                    &[]
                },
            ],
        }
    }

    /// `is_healthy` and Gymnasium's `healthy_reward` property.
    fn healthy(&self, sim: &Sim) -> (bool, f64) {
        let z = sim.qpos()[2];
        let is_healthy = self.healthy_z_range.0 < z && z < self.healthy_z_range.1;
        let reward = self.version.healthy_reward(
            is_healthy,
            self.terminate_when_unhealthy,
            self.healthy_reward,
        );
        (is_healthy, reward)
    }

    /// HumanoidStandup's step: height over the timestep, control and impact costs.
    fn standup_reward(&self, sim: &Sim, info: &mut Info) -> (f64, bool) {
        let model = sim.data.model();
        let qpos = sim.qpos();
        let uph_cost = (qpos[2] - 0.0) / model.timestep();
        // v4's weights are its fixed 0.1 and 0.5e-6: the fields' defaults, which it cannot
        // change (it takes no arguments).
        let quad_ctrl_cost = self.ctrl_cost_weight * np_sum_squares(sim.data.ctrl());
        let impact = self.impact_cost_weight * np_sum_squares(sim.data.cfrc_ext());
        let quad_impact_cost = match self.version {
            // Python's min(cost, 10); above 10 Gymnasium's value is the int 10 (never reached
            // here).
            Version::V4 => impact.min(10.0),
            Version::V5 => np_clip(impact, self.impact_cost_range),
        };
        if self.version == Version::V5 {
            self.standup_position_info(sim, info);
        }
        info.set("reward_linup", uph_cost);
        info.set("reward_quadctrl", -quad_ctrl_cost);
        info.set("reward_impact", -quad_impact_cost);
        (
            ((uph_cost - quad_ctrl_cost) - quad_impact_cost) + 1.0,
            false,
        )
    }

    /// HumanoidStandup-v5's info before its reward terms (also its reset info).
    fn standup_position_info(&self, sim: &Sim, info: &mut Info) {
        let qpos = sim.qpos();
        info.set("x_position", qpos[0]);
        info.set("y_position", qpos[1]);
        info.set("z_distance_from_origin", qpos[2] - sim.init_qpos[2]);
        tendon_info(sim, info);
    }

    /// Humanoid-v5's info before its velocities and reward terms (also its reset info).
    fn walk_position_info(&self, sim: &Sim, info: &mut Info) {
        let qpos = sim.qpos();
        info.set("x_position", qpos[0]);
        info.set("y_position", qpos[1]);
        tendon_info(sim, info);
        info.set("distance_from_origin", norm(&qpos[0..2]));
    }

    /// Humanoid's step: forward velocity of the centre of mass, alive bonus, control cost and
    /// (v5) the clipped contact cost.
    fn walk_reward(
        &self,
        sim: &Sim,
        before: [f64; 2],
        after: [f64; 2],
        info: &mut Info,
    ) -> (f64, bool) {
        let x_velocity = (after[0] - before[0]) / sim.dt;
        let y_velocity = (after[1] - before[1]) / sim.dt;
        let ctrl_cost = self.ctrl_cost_weight * np_sum_squares(sim.data.ctrl());
        let forward_reward = self.forward_reward_weight * x_velocity;
        let (is_healthy, healthy_reward) = self.healthy(sim);
        let terminated = self.terminate_when_unhealthy && !is_healthy;
        match self.version {
            Version::V4 => {
                info.set("reward_linvel", forward_reward);
                info.set("reward_quadctrl", -ctrl_cost);
                info.set("reward_alive", healthy_reward);
                info.set("x_position", after[0]);
                info.set("y_position", after[1]);
                info.set("distance_from_origin", norm(&after));
                info.set("x_velocity", x_velocity);
                info.set("y_velocity", y_velocity);
                info.set("forward_reward", forward_reward);
                ((forward_reward + healthy_reward) - ctrl_cost, terminated)
            }
            Version::V5 => {
                let contact = self.contact_cost_weight * np_sum_squares(sim.data.cfrc_ext());
                let contact_cost = np_clip(contact, self.contact_cost_range);
                self.walk_position_info(sim, info);
                info.set("x_velocity", x_velocity);
                info.set("y_velocity", y_velocity);
                info.set("reward_survive", healthy_reward);
                info.set("reward_forward", forward_reward);
                info.set("reward_ctrl", -ctrl_cost);
                info.set("reward_contact", -contact_cost);
                let reward = (forward_reward + healthy_reward) - (ctrl_cost + contact_cost);
                (reward, terminated)
            }
        }
    }
}

/// `data.ten_length.copy()` and `data.ten_velocity.copy()`.
fn tendon_info(sim: &Sim, info: &mut Info) {
    info.set_array("tendon_length", sim.data.ten_length());
    info.set_array("tendon_velocity", sim.data.ten_velocity());
}

/// `np.clip(x, lo, hi)` of a scalar: NaN stays NaN (Rust's `min`/`max` would drop it).
fn np_clip(x: f64, (lo, hi): (f64, f64)) -> f64 {
    if x < lo {
        lo
    } else if x > hi {
        hi
    } else {
        x
    }
}

impl Configurable for Humanoid {
    fn options(&mut self) -> Vec<(&'static str, Opt<'_>)> {
        let walk_v4 = !self.standup && self.version == Version::V4;
        if self.standup && self.version == Version::V4 {
            return Vec::new();
        }
        let mut options = Vec::new();
        if !walk_v4 {
            options.push(("xml_file", Opt::Str(&mut self.xml_file)));
            options.push(("frame_skip", Opt::Usize(&mut self.frame_skip)));
        }
        if self.standup {
            options.extend([
                ("uph_cost_weight", Opt::F64(&mut self.uph_cost_weight)),
                ("ctrl_cost_weight", Opt::F64(&mut self.ctrl_cost_weight)),
                ("impact_cost_weight", Opt::F64(&mut self.impact_cost_weight)),
                ("impact_cost_range", Opt::Range(&mut self.impact_cost_range)),
            ]);
        } else {
            options.push((
                "forward_reward_weight",
                Opt::F64(&mut self.forward_reward_weight),
            ));
            options.push(("ctrl_cost_weight", Opt::F64(&mut self.ctrl_cost_weight)));
            if !walk_v4 {
                options.extend([
                    (
                        "contact_cost_weight",
                        Opt::F64(&mut self.contact_cost_weight),
                    ),
                    (
                        "contact_cost_range",
                        Opt::Range(&mut self.contact_cost_range),
                    ),
                ]);
            }
            options.extend([
                ("healthy_reward", Opt::F64(&mut self.healthy_reward)),
                (
                    "terminate_when_unhealthy",
                    Opt::Bool(&mut self.terminate_when_unhealthy),
                ),
                ("healthy_z_range", Opt::Range(&mut self.healthy_z_range)),
            ]);
        }
        options.extend([
            ("reset_noise_scale", Opt::F64(&mut self.reset_noise_scale)),
            (
                "exclude_current_positions_from_observation",
                Opt::Bool(&mut self.exclude_current_positions_from_observation),
            ),
        ]);
        if !walk_v4 {
            options.extend([
                (
                    "include_cinert_in_observation",
                    Opt::Bool(&mut self.include_cinert_in_observation),
                ),
                (
                    "include_cvel_in_observation",
                    Opt::Bool(&mut self.include_cvel_in_observation),
                ),
                (
                    "include_qfrc_actuator_in_observation",
                    Opt::Bool(&mut self.include_qfrc_actuator_in_observation),
                ),
                (
                    "include_cfrc_ext_in_observation",
                    Opt::Bool(&mut self.include_cfrc_ext_in_observation),
                ),
            ]);
        }
        options
    }
}

impl Task for Humanoid {
    config_fields!();
    fn obs_dim(&self, model: &Model) -> usize {
        let (nb, nv) = (model.nbody(), model.nv());
        let parts = match self.version {
            Version::V4 => nb * (10 + 6) + nv + nb * 6,
            Version::V5 => {
                let on = |flag: bool, n: usize| flag as usize * n;
                on(self.include_cinert_in_observation, (nb - 1) * 10)
                    + on(self.include_cvel_in_observation, (nb - 1) * 6)
                    + on(self.include_qfrc_actuator_in_observation, nv - 6)
                    + on(self.include_cfrc_ext_in_observation, (nb - 1) * 6)
            }
        };
        model.nq() - self.skipped() + nv + parts
    }
    fn observe(&mut self, sim: &Sim, obs: &mut Vec<f64>) {
        obs.clear();
        obs.extend_from_slice(&sim.qpos()[self.skipped()..]);
        obs.extend_from_slice(sim.qvel());
        for part in self.parts(sim) {
            obs.extend_from_slice(part);
        }
    }
    /// Gymnasium's `mass_center`: `einsum('b,bj->j', body_mass, xipos)` (summed body by body)
    /// over `body_mass.sum()` (numpy's pairwise sum), its x and y.
    fn position(&self, sim: &Sim) -> [f64; 2] {
        let mass = sim.data.model().body_mass();
        let xipos = sim.data.xipos();
        let mut num = [0.0; 2];
        for (b, &m) in mass.iter().enumerate() {
            num[0] += m * xipos[3 * b];
            num[1] += m * xipos[3 * b + 1];
        }
        let denom = np_sum(mass);
        [num[0] / denom, num[1] / denom]
    }
    fn reward(
        &mut self,
        sim: &Sim,
        before: [f64; 2],
        after: [f64; 2],
        _action: &[f64],
        info: &mut Info,
    ) -> (f64, bool) {
        if self.standup {
            self.standup_reward(sim, info)
        } else {
            self.walk_reward(sim, before, after, info)
        }
    }
    fn reads_cfrc_ext(&self) -> bool {
        true
    }
    fn health(&self, sim: &Sim) -> Option<(bool, f64)> {
        (!self.standup).then(|| self.healthy(sim))
    }
    fn reset_noise(&self, rng: &mut ResetRng, qpos: &mut [f64], qvel: &mut [f64]) {
        let s = self.reset_noise_scale;
        qpos.iter_mut().for_each(|q| *q += rng.uniform(-s, s));
        qvel.iter_mut().for_each(|q| *q += rng.uniform(-s, s));
    }
    fn reset_info(&self, sim: &Sim, info: &mut Info) {
        match (self.version, self.standup) {
            (Version::V4, _) => {}
            (Version::V5, true) => self.standup_position_info(sim, info),
            (Version::V5, false) => self.walk_position_info(sim, info),
        }
    }
}
