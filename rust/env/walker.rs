//! Hopper and Walker2d (v4 and v5): Gymnasium's two planar walkers, hopper_v4.py/_v5.py and
//! walker2d_v4.py/_v5.py, which share their observation, reward and reset noise and differ
//! in XML, health ranges and Hopper's extra `healthy_state_range`.
use mjil_bindings::mujoco::Model;

use super::Version;
use super::core::{Info, InfoKind};
use super::mujoco_env::{Sim, Task, np_clip};
use super::rng::ResetRng;

/// The constructor arguments with Gymnasium's defaults (`xml_file` and `frame_skip` are
/// arguments from v5 on; v4 fixes them to the same values). `healthy_state_range` is
/// Hopper's only (`None` for Walker2d).
#[derive(Debug, Clone, PartialEq)]
pub struct Walker {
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
    pub fn hopper(version: Version) -> Walker {
        Walker {
            version,
            xml_file: "hopper.xml".into(),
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

    /// Walker2d; v5 loads its own `walker2d_v5.xml` (both feet with the same friction).
    pub fn walker2d(version: Version) -> Walker {
        Walker {
            xml_file: match version {
                Version::V4 => "walker2d.xml".into(),
                Version::V5 => "walker2d_v5.xml".into(),
            },
            healthy_state_range: None,
            healthy_z_range: (0.8, 2.0),
            healthy_angle_range: (-1.0, 1.0),
            ..Walker::hopper(version)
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
}

impl Task for Walker {
    fn xml_file(&self) -> &str {
        &self.xml_file
    }
    fn frame_skip(&self) -> usize {
        self.frame_skip
    }
    fn obs_dim(&self, model: &Model) -> usize {
        model.nq() + model.nv() - self.exclude_current_positions_from_observation as usize
    }
    fn observe(&mut self, sim: &Sim, obs: &mut Vec<f64>) {
        obs.clear();
        let skip = self.exclude_current_positions_from_observation as usize;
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
        let is_healthy = self.is_healthy(sim);
        let healthy_reward = match self.version {
            // v4: float(is_healthy or terminate_when_unhealthy) * healthy_reward
            Version::V4 => {
                (is_healthy || self.terminate_when_unhealthy) as u8 as f64 * self.healthy_reward
            }
            Version::V5 => is_healthy as u8 as f64 * self.healthy_reward,
        };
        let reward = (forward_reward + healthy_reward) - ctrl_cost;
        let terminated = !is_healthy && self.terminate_when_unhealthy;
        // v4's info holds only the positions; v5 adds the reward terms.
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
    fn info_kind(&self, key: &str) -> InfoKind {
        match (self.version, key) {
            // Hopper-v5's healthy_reward multiplies a Python bool (Walker2d-v5's a numpy one).
            (Version::V5, "reward_survive") if self.healthy_state_range.is_some() => {
                InfoKind::PyFloat
            }
            _ => InfoKind::of_key(key),
        }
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
