//! Humanoid-v4 and HumanoidStandup-v4, as gymnasium/envs/mujoco/humanoid_v4.py and
//! humanoidstandup_v4.py: the 3D humanoid walking forward, or rising from the ground. (Their v5
//! report the tendons' lengths and velocities as arrays in `info`, which `Info` cannot hold yet.)
use mjil_bindings::mujoco::Model;

use super::Version;
use super::core::{Info, InfoKind};
use super::facts::{Configurable, Ctor, EnvFacts, MAX_EPISODE_STEPS, ObsLayout};
use super::mujoco_env::{Sim, Task, config_fields, np_sum, np_sum_squares};
use super::numpy_blas::norm;
use super::options::Opt;
use super::rng::ResetRng;

/// Humanoid-v4 as Gymnasium registers it.
pub const HUMANOID: &[EnvFacts] = &[HUMANOID_V4];

/// HumanoidStandup-v4 (no constructor arguments).
pub const HUMANOID_STANDUP: &[EnvFacts] = &[EnvFacts {
    id: "HumanoidStandup-v4",
    xml_file: "humanoidstandup.xml",
    info: &[
        ("reward_linup", InfoKind::F64),
        ("reward_quadctrl", InfoKind::F64),
        ("reward_impact", InfoKind::F64),
    ],
    task: &Ctor(Humanoid::standup),
    ..HUMANOID_V4
}];

const HUMANOID_V4: EnvFacts = EnvFacts {
    id: "Humanoid-v4",
    version: Version::V4,
    xml_file: "humanoid.xml",
    max_episode_steps: MAX_EPISODE_STEPS,
    // x and y of the torso; then qvel, cinert, cvel, qfrc_actuator and cfrc_ext of all bodies.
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

/// Humanoid's constructor arguments with Gymnasium's defaults; HumanoidStandup-v4 takes none.
#[derive(Debug, Clone, PartialEq)]
pub struct Humanoid {
    facts: &'static EnvFacts,
    /// HumanoidStandup (rewarded for height) rather than Humanoid (for x velocity).
    pub standup: bool,
    pub xml_file: String,
    pub frame_skip: usize,
    pub forward_reward_weight: f64,
    pub ctrl_cost_weight: f64,
    pub healthy_reward: f64,
    pub terminate_when_unhealthy: bool,
    pub healthy_z_range: (f64, f64),
    pub reset_noise_scale: f64,
    pub exclude_current_positions_from_observation: bool,
}

impl Humanoid {
    pub fn walk(facts: &'static EnvFacts) -> Humanoid {
        Humanoid {
            facts,
            standup: false,
            xml_file: facts.xml_file.into(),
            frame_skip: 5,
            forward_reward_weight: 1.25,
            ctrl_cost_weight: 0.1,
            healthy_reward: 5.0,
            terminate_when_unhealthy: true,
            healthy_z_range: (1.0, 2.0),
            reset_noise_scale: 0.01,
            exclude_current_positions_from_observation: true,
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

    /// `is_healthy` and Gymnasium's `healthy_reward` property (Humanoid-v4's rule).
    fn healthy(&self, sim: &Sim) -> (bool, f64) {
        let z = sim.qpos()[2];
        let is_healthy = self.healthy_z_range.0 < z && z < self.healthy_z_range.1;
        let v4 = Version::V4;
        let reward = v4.healthy_reward(
            is_healthy,
            self.terminate_when_unhealthy,
            self.healthy_reward,
        );
        (is_healthy, reward)
    }

    /// HumanoidStandup-v4's step: height over the timestep, control and impact costs.
    fn standup_reward(&self, sim: &Sim, info: &mut Info) -> (f64, bool) {
        let model = sim.data.model();
        let uph_cost = (sim.qpos()[2] - 0.0) / model.timestep();
        let quad_ctrl_cost = 0.1 * np_sum_squares(sim.data.ctrl());
        // Python's min(cost, 10); above 10 Gymnasium's value is the int 10 (never reached here).
        let quad_impact_cost = (5e-7 * np_sum_squares(sim.data.cfrc_ext())).min(10.0);
        info.set("reward_linup", uph_cost);
        info.set("reward_quadctrl", -quad_ctrl_cost);
        info.set("reward_impact", -quad_impact_cost);
        (
            ((uph_cost - quad_ctrl_cost) - quad_impact_cost) + 1.0,
            false,
        )
    }
}

impl Configurable for Humanoid {
    fn options(&mut self) -> Vec<(&'static str, Opt<'_>)> {
        if self.standup {
            return Vec::new();
        }
        vec![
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
            ("reset_noise_scale", Opt::F64(&mut self.reset_noise_scale)),
            (
                "exclude_current_positions_from_observation",
                Opt::Bool(&mut self.exclude_current_positions_from_observation),
            ),
        ]
    }
}

impl Task for Humanoid {
    config_fields!();
    fn obs_dim(&self, model: &Model) -> usize {
        model.nq() - self.skipped() + 2 * model.nv() + model.nbody() * (10 + 6 + 6)
    }
    fn observe(&mut self, sim: &Sim, obs: &mut Vec<f64>) {
        obs.clear();
        obs.extend_from_slice(&sim.qpos()[self.skipped()..]);
        obs.extend_from_slice(sim.qvel());
        obs.extend_from_slice(sim.data.cinert());
        obs.extend_from_slice(sim.data.cvel());
        obs.extend_from_slice(sim.data.qfrc_actuator());
        obs.extend_from_slice(sim.data.cfrc_ext());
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
            return self.standup_reward(sim, info);
        }
        let x_velocity = (after[0] - before[0]) / sim.dt;
        let y_velocity = (after[1] - before[1]) / sim.dt;
        let ctrl_cost = self.ctrl_cost_weight * np_sum_squares(sim.data.ctrl());
        let forward_reward = self.forward_reward_weight * x_velocity;
        let (is_healthy, healthy_reward) = self.healthy(sim);
        info.set("reward_linvel", forward_reward);
        info.set("reward_quadctrl", -ctrl_cost);
        info.set("reward_alive", healthy_reward);
        info.set("x_position", after[0]);
        info.set("y_position", after[1]);
        info.set("distance_from_origin", norm(&after));
        info.set("x_velocity", x_velocity);
        info.set("y_velocity", y_velocity);
        info.set("forward_reward", forward_reward);
        let terminated = self.terminate_when_unhealthy && !is_healthy;
        ((forward_reward + healthy_reward) - ctrl_cost, terminated)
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
}
