//! Walker2d-v4 and Walker2d-v5, as gymnasium/envs/mujoco/walker2d_v4.py and walker2d_v5.py
//! (v5 loads its own `walker2d_v5.xml`, whose feet have equal friction).
use mjil_bindings::mujoco::Model;

use super::Version;
use super::core::Info;
use super::mujoco_env::{Sim, Task, np_clip, np_sum_squares};
use super::rng::ResetRng;

/// Walker2d's constructor arguments with Gymnasium's defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct Walker2d {
    pub version: Version,
    pub xml_file: String,
    pub frame_skip: usize,
    pub forward_reward_weight: f64,
    pub ctrl_cost_weight: f64,
    pub healthy_reward: f64,
    pub terminate_when_unhealthy: bool,
    pub healthy_z_range: (f64, f64),
    pub healthy_angle_range: (f64, f64),
    pub reset_noise_scale: f64,
    pub exclude_current_positions_from_observation: bool,
}

impl Walker2d {
    pub fn new(version: Version) -> Walker2d {
        Walker2d {
            version,
            xml_file: match version {
                Version::V4 => "walker2d.xml".into(),
                Version::V5 => "walker2d_v5.xml".into(),
            },
            frame_skip: 4,
            forward_reward_weight: 1.0,
            ctrl_cost_weight: 1e-3,
            healthy_reward: 1.0,
            terminate_when_unhealthy: true,
            healthy_z_range: (0.8, 2.0),
            healthy_angle_range: (-1.0, 1.0),
            reset_noise_scale: 5e-3,
            exclude_current_positions_from_observation: true,
        }
    }

    fn is_healthy(&self, sim: &Sim) -> bool {
        let (z, angle) = (sim.qpos()[1], sim.qpos()[2]);
        let healthy_z = self.healthy_z_range.0 < z && z < self.healthy_z_range.1;
        let healthy_angle =
            self.healthy_angle_range.0 < angle && angle < self.healthy_angle_range.1;
        healthy_z && healthy_angle
    }
}

impl Task for Walker2d {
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
        let ctrl_cost = self.ctrl_cost_weight * np_sum_squares(action);
        let forward_reward = self.forward_reward_weight * x_velocity;
        let is_healthy = self.is_healthy(sim);
        let healthy_reward = match self.version {
            Version::V4 => {
                (is_healthy || self.terminate_when_unhealthy) as u8 as f64 * self.healthy_reward
            }
            Version::V5 => is_healthy as u8 as f64 * self.healthy_reward,
        };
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
