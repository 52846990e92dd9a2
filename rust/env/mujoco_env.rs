//! Gymnasium's `MujocoEnv` plus `TimeLimit`: one generic env over a `Task` (the per-env
//! observation, reward and reset noise), so the envs share stepping, state and limits.
use std::path::Path;
use std::sync::Arc;

use mjil_bindings::mujoco::{Data, Model};

use super::core::{Env, EnvSpec, Step};
use super::facts::EnvFacts;
use super::info::{Info, InfoKind};
use super::rng::ResetRng;
use super::state::{EnvState, info_from_pairs, info_pairs};
use crate::error::{Error, Result};

/// The simulation a task reads: MuJoCo data plus Gymnasium's `init_qpos`/`init_qvel`.
pub struct Sim {
    pub data: Data,
    pub frame_skip: usize,
    pub dt: f64,
    pub init_qpos: Vec<f64>,
    pub init_qvel: Vec<f64>,
    /// Whether the action of the current step came as float32 (Gymnasium's `action_space`
    /// dtype): numpy then computes the control cost in float32, from `action32`.
    pub action_f32: bool,
    pub action32: Vec<f32>,
}

impl Sim {
    /// Gymnasium's `ctrl_cost_weight * np.sum(np.square(action))`, in the precision numpy uses
    /// for the action's dtype: float64, or float32 for a float32 action (the Python weight is a
    /// weak scalar under NEP 50, so it is cast to float32 and the product stays float32).
    pub fn ctrl_cost(&self, weight: f64, action: &[f64]) -> f64 {
        if self.action_f32 {
            debug_assert_eq!(self.action32.len(), action.len());
            (weight as f32 * np_sum_squares_f32(&self.action32)) as f64
        } else {
            weight * np_sum_squares(action)
        }
    }
    pub fn qpos(&self) -> &[f64] {
        self.data.qpos()
    }
    pub fn qvel(&self) -> &[f64] {
        self.data.qvel()
    }
    /// Gymnasium's `get_body_com(name)` of body `id`: its `xpos` (the body frame's origin).
    pub fn body_com(&self, id: usize) -> [f64; 3] {
        let xpos = self.data.xpos();
        [xpos[3 * id], xpos[3 * id + 1], xpos[3 * id + 2]]
    }
    /// `cfrc_ext` as Gymnasium's `contact_forces`: clipped to `range`, into `out` (nbody × 6).
    pub fn contact_forces_into(&self, range: (f64, f64), out: &mut Vec<f64>) {
        out.clear();
        out.extend(
            self.data
                .cfrc_ext()
                .iter()
                .map(|&f| np_clip(f, range.0, range.1)),
        );
    }
}

/// What makes an env an Ant, a Hopper, ...: Gymnasium's `_get_obs`, `step` reward and
/// `reset_model` noise, with the constructor arguments as fields.
pub trait Task: Send + 'static {
    /// The registered id's declared facts this config started from.
    fn facts(&self) -> &'static EnvFacts;
    /// The `xml_file` of the config, a name inside gymnasium's assets or a path.
    fn xml_file(&self) -> &str;
    fn frame_skip(&self) -> usize;
    fn obs_dim(&self, model: &Model) -> usize;
    /// Called once after the model loads (e.g. to resolve a body id).
    fn bind(&mut self, _model: &Model) -> Result<()> {
        Ok(())
    }
    fn observe(&mut self, sim: &Sim, obs: &mut Vec<f64>);
    /// The position whose change over a step gives the velocity (x, y); locomotion tasks
    /// read it, the others need not say.
    fn position(&self, _sim: &Sim) -> [f64; 2] {
        [0.0; 2]
    }
    /// What a task computes before the physics steps (Reacher-v4's reward reads the state
    /// before the step); `sim.action32` holds a float32 action already.
    fn pre_step(&mut self, _sim: &Sim, _action: &[f64]) {}
    /// Reward and `terminated` after a step; fills `info` in Gymnasium's key order.
    fn reward(
        &mut self,
        sim: &Sim,
        before: [f64; 2],
        after: [f64; 2],
        action: &[f64],
        info: &mut Info,
    ) -> (f64, bool);
    /// `reset_model`'s draws: noise added to `qpos` first, then to `qvel`.
    fn reset_noise(&self, rng: &mut ResetRng, qpos: &mut [f64], qvel: &mut [f64]);
    /// `_get_reset_info`.
    fn reset_info(&self, _sim: &Sim, _info: &mut Info) {}
    /// Gymnasium's `is_healthy` and `healthy_reward` properties of the current state, for the
    /// envs that have them (the same code the reward uses).
    fn health(&self, _sim: &Sim) -> Option<(bool, f64)> {
        None
    }
    /// Whether `observe` or `reward` read `cfrc_ext`. Gymnasium runs `mj_rnePostConstraint`
    /// after every step for it; that call writes only `cacc`, `cfrc_int` and `cfrc_ext`, which
    /// nothing else reads, so it is skipped when this is false without changing a number.
    fn reads_cfrc_ext(&self) -> bool {
        false
    }
    /// The Python type Gymnasium gives info value `key` (see `InfoKind`) in this config: the
    /// declared one unless an option changes it.
    fn info_kind(&self, key: &str) -> InfoKind {
        self.facts().info_kind(key)
    }
}

/// The three `Task` methods every config answers from its fields `facts`, `xml_file` and
/// `frame_skip`, written once (invoked inside each task's `impl Task`).
macro_rules! config_fields {
    () => {
        fn facts(&self) -> &'static EnvFacts {
            self.facts
        }
        fn xml_file(&self) -> &str {
            &self.xml_file
        }
        fn frame_skip(&self) -> usize {
            self.frame_skip
        }
    };
}
pub(super) use config_fields;

/// The ids of the bodies a task reads by name (Gymnasium's `data.body(name)`); a model
/// without one is refused as a bad `xml_file` (`expected` says which names it needs).
pub fn body_ids<const N: usize>(
    env: &str,
    model: &Model,
    xml_file: &str,
    names: [&str; N],
    expected: &'static str,
) -> Result<[usize; N]> {
    let mut ids = [0; N];
    for (id, name) in ids.iter_mut().zip(names) {
        *id = model.body_id(name).ok_or_else(|| Error::BadOption {
            env: env.into(),
            name: "xml_file".into(),
            expected,
            value: xml_file.into(),
        })?;
    }
    Ok(ids)
}

/// One Gymnasium MuJoCo env wrapped in its `TimeLimit`.
pub struct MujocoEnv<T: Task> {
    pub task: T,
    sim: Sim,
    spec: EnvSpec,
    rng: ResetRng,
    obs: Vec<f64>,
    info: Info,
    reset_info: Info,
    elapsed: usize,
    physics: std::time::Duration,
    scratch_qpos: Vec<f64>,
    scratch_qvel: Vec<f64>,
    scratch_action: Vec<f64>,
    /// reward, terminated, truncated of the last step.
    last: (f64, bool, bool),
}

impl<T: Task> MujocoEnv<T> {
    /// Loads the task's XML (relative names resolve inside `assets`) and builds the env.
    pub fn new(mut task: T, assets: &Path, max_episode_steps: usize) -> Result<Self> {
        let id = task.facts().id;
        let xml = task.xml_file();
        let path = if xml.starts_with('/') || xml.starts_with('.') {
            Path::new(xml).to_path_buf()
        } else {
            assets.join(xml)
        };
        let model: Arc<Model> = Model::from_xml(&path)?;
        task.bind(&model)?;
        let data = Data::new(model.clone())?;
        let frame_skip = task.frame_skip();
        if frame_skip == 0 {
            // Gymnasium fails too (its render_fps is 1 / dt).
            return Err(Error::BadOption {
                env: id.to_string(),
                name: "frame_skip".into(),
                expected: "a positive number of MuJoCo steps per env step",
                value: "0".into(),
            });
        }
        let ctrlrange = model.actuator_ctrlrange();
        // Gymnasium's action_space bounds are float32.
        let action_low = (0..model.nu())
            .map(|i| ctrlrange[2 * i] as f32 as f64)
            .collect();
        let action_high = (0..model.nu())
            .map(|i| ctrlrange[2 * i + 1] as f32 as f64)
            .collect();
        let spec = EnvSpec {
            id: id.to_string(),
            obs_dim: task.obs_dim(&model),
            act_dim: model.nu(),
            action_low,
            action_high,
            frame_skip,
            dt: model.timestep() * frame_skip as f64,
            max_episode_steps,
            nq: model.nq(),
            nv: model.nv(),
            runs_rne_post_constraint: task.reads_cfrc_ext(),
        };
        let sim = Sim {
            init_qpos: data.qpos().to_vec(),
            init_qvel: data.qvel().to_vec(),
            dt: spec.dt,
            frame_skip,
            data,
            action_f32: false,
            action32: Vec::new(),
        };
        let mut env = MujocoEnv {
            task,
            scratch_qpos: vec![0.0; spec.nq],
            scratch_qvel: vec![0.0; spec.nv],
            scratch_action: Vec::with_capacity(spec.act_dim),
            last: (0.0, false, false),
            obs: Vec::with_capacity(spec.obs_dim),
            sim,
            spec,
            rng: ResetRng::from_entropy(),
            info: Info::default(),
            reset_info: Info::default(),
            elapsed: 0,
            physics: std::time::Duration::ZERO,
        };
        env.task.observe(&env.sim, &mut env.obs);
        Ok(env)
    }

    /// Writes the scratch state and runs `mj_forward`. A MuJoCo error here is kept by the
    /// `Data`, which returns it from the next step (`reset` has no error to return).
    fn write_state(&mut self, qpos_from_scratch: bool) -> Result<()> {
        if qpos_from_scratch {
            self.sim.data.qpos_mut().copy_from_slice(&self.scratch_qpos);
            self.sim.data.qvel_mut().copy_from_slice(&self.scratch_qvel);
        }
        let result = self.sim.data.forward();
        self.task.observe(&self.sim, &mut self.obs);
        Ok(result?)
    }

    /// One Gymnasium step of `action` (checked first); the result is in `last_step()`.
    fn step_inner(&mut self, action: &[f64]) -> Result<()> {
        if action.len() != self.spec.act_dim {
            return Err(Error::ActionLength {
                env: self.spec.id.clone(),
                expected: self.spec.act_dim,
                actual: action.len(),
            });
        }
        if let Some((index, &value)) = action.iter().enumerate().find(|(_, a)| !a.is_finite()) {
            return Err(Error::NonFiniteAction {
                env: self.spec.id.clone(),
                index,
                value,
            });
        }
        let before = self.task.position(&self.sim);
        self.task.pre_step(&self.sim, action);
        // Gymnasium's _step_mujoco_simulation: ctrl unclipped (MuJoCo clamps to ctrlrange),
        // frame_skip mj_steps, then one mj_rnePostConstraint for cfrc_ext (when read, or
        // when Python sees the data: `unwrapped.data.cfrc_ext` is then Gymnasium's).
        self.sim.data.ctrl_mut().copy_from_slice(action);
        // Thread CPU time, not wall time: summed over threads it compares with the process's
        // CPU time (wall time under load would count time spent waiting for a core).
        let t = cpu_time::ThreadTime::now();
        self.sim.data.step(self.sim.frame_skip)?;
        if self.spec.runs_rne_post_constraint || self.sim.data.adopted() {
            self.sim.data.rne_post_constraint()?;
        }
        self.physics += t.elapsed();
        let after = self.task.position(&self.sim);
        self.info.clear();
        let (reward, terminated) =
            self.task
                .reward(&self.sim, before, after, action, &mut self.info);
        self.task.observe(&self.sim, &mut self.obs);
        self.elapsed += 1;
        self.last = (
            reward,
            terminated,
            self.elapsed >= self.spec.max_episode_steps,
        );
        Ok(())
    }

    /// The result of the step `step_inner` just took, borrowed from the env's buffers.
    fn last_step(&self) -> Step<'_> {
        let (reward, terminated, truncated) = self.last;
        Step {
            obs: &self.obs,
            reward,
            terminated,
            truncated,
            info: &self.info,
        }
    }
}

impl<T: Task> MujocoEnv<T> {
    fn check_state_lengths(&self, qpos: &[f64], qvel: &[f64]) -> Result<()> {
        for (field, got, want) in [
            ("qpos", qpos.len(), self.spec.nq),
            ("qvel", qvel.len(), self.spec.nv),
        ] {
            if got != want {
                return Err(Error::StateLength {
                    env: self.spec.id.clone(),
                    field,
                    expected: want,
                    actual: got,
                });
            }
        }
        Ok(())
    }
}

impl<T: Task> Env for MujocoEnv<T> {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>) -> &[f64] {
        if let Some(seed) = seed {
            self.rng = ResetRng::from_seed(seed);
        }
        // An error is kept by the Data and comes out of the next step.
        let _ = self.sim.data.reset();
        self.scratch_qpos.copy_from_slice(&self.sim.init_qpos);
        self.scratch_qvel.copy_from_slice(&self.sim.init_qvel);
        self.task.reset_noise(
            &mut self.rng,
            &mut self.scratch_qpos,
            &mut self.scratch_qvel,
        );
        let _ = self.write_state(true);
        self.elapsed = 0;
        self.reset_info.clear();
        self.task.reset_info(&self.sim, &mut self.reset_info);
        &self.obs
    }

    fn reset_info(&self) -> &Info {
        &self.reset_info
    }

    fn step(&mut self, action: &[f64]) -> Result<Step<'_>> {
        self.step_inner(action)?;
        Ok(self.last_step())
    }
    fn step_f32(&mut self, action: &[f32]) -> Result<Step<'_>> {
        let mut a = std::mem::take(&mut self.scratch_action);
        a.clear();
        a.extend(action.iter().map(|&x| x as f64));
        self.sim.action32.clear();
        self.sim.action32.extend_from_slice(action);
        self.sim.action_f32 = true;
        let result = self.step_inner(&a);
        self.sim.action_f32 = false;
        self.scratch_action = a;
        result?;
        Ok(self.last_step())
    }

    fn last_info(&self) -> &Info {
        &self.info
    }
    fn info_kind(&self, key: &str) -> InfoKind {
        self.task.info_kind(key)
    }

    fn obs(&self) -> &[f64] {
        &self.obs
    }

    fn qpos(&self) -> &[f64] {
        self.sim.qpos()
    }

    fn qvel(&self) -> &[f64] {
        self.sim.qvel()
    }

    fn set_state(&mut self, qpos: &[f64], qvel: &[f64]) -> Result<()> {
        self.check_state_lengths(qpos, qvel)?;
        self.scratch_qpos.copy_from_slice(qpos);
        self.scratch_qvel.copy_from_slice(qvel);
        self.write_state(true)
    }

    fn data_mut(&mut self) -> &mut Data {
        &mut self.sim.data
    }

    fn set_init_state(&mut self, qpos: &[f64], qvel: &[f64]) -> Result<()> {
        self.check_state_lengths(qpos, qvel)?;
        self.sim.init_qpos.copy_from_slice(qpos);
        self.sim.init_qvel.copy_from_slice(qvel);
        Ok(())
    }

    fn state(&self) -> EnvState {
        let (reward, terminated, truncated) = self.last;
        EnvState {
            id: self.spec.id.clone(),
            physics: {
                let mut v = Vec::new();
                self.sim.data.integration_state_into(&mut v);
                v
            },
            xpos: self.sim.data.xpos().to_vec(),
            xipos: self.sim.data.xipos().to_vec(),
            rng: self.rng.clone(),
            elapsed_steps: self.elapsed,
            obs: self.obs.clone(),
            reward,
            terminated,
            truncated,
            info: info_pairs(&self.info),
            reset_info: info_pairs(&self.reset_info),
        }
    }

    fn restore(&mut self, state: &EnvState) -> Result<()> {
        let id = &self.spec.id;
        if &state.id != id {
            return Err(Error::StateMismatch {
                env: id.clone(),
                field: "id",
                expected: id.clone(),
                actual: state.id.clone(),
            });
        }
        if state.obs.len() != self.spec.obs_dim {
            return Err(Error::StateLength {
                env: id.clone(),
                field: "obs",
                expected: self.spec.obs_dim,
                actual: state.obs.len(),
            });
        }
        let keys: Vec<&'static str> = self.task.facts().info_keys().collect();
        let info = info_from_pairs(id, &state.info, &keys)?;
        let reset_info = info_from_pairs(id, &state.reset_info, &keys)?;
        let bodies = self.sim.data.xpos().len();
        for (field, v) in [("xpos", &state.xpos), ("xipos", &state.xipos)] {
            if v.len() != bodies {
                return Err(Error::StateLength {
                    env: id.clone(),
                    field,
                    expected: bodies,
                    actual: v.len(),
                });
            }
        }
        self.sim.data.set_integration_state(&state.physics)?;
        // Derived quantities follow the state (for whoever reads them: a render), but for the
        // body positions, which are the saved env's (see EnvState::xpos).
        self.sim.data.forward()?;
        self.sim.data.xpos_mut().copy_from_slice(&state.xpos);
        self.sim.data.xipos_mut().copy_from_slice(&state.xipos);
        self.rng = state.rng.clone();
        self.elapsed = state.elapsed_steps;
        self.obs.clone_from(&state.obs);
        self.last = (state.reward, state.terminated, state.truncated);
        self.info = info;
        self.reset_info = reset_info;
        Ok(())
    }

    fn health(&self) -> Option<(bool, f64)> {
        self.task.health(&self.sim)
    }

    fn elapsed_steps(&self) -> usize {
        self.elapsed
    }

    fn physics_seconds(&self) -> f64 {
        self.physics.as_secs_f64()
    }
}

/// `np.clip` of one value (NaN passes through, as in numpy).
pub fn np_clip(x: f64, low: f64, high: f64) -> f64 {
    if x < low {
        low
    } else if x > high {
        high
    } else {
        x
    }
}

/// A numpy float64 scalar's `x ** 2`: numpy calls libm's `pow(x, 2.0)`, which is not always
/// `x * x` (they differ in the last bit for 0.08% of values); the exponent is hidden from the
/// optimizer, which would otherwise turn the call into the multiplication.
pub fn np_scalar_square(x: f64) -> f64 {
    x.powf(std::hint::black_box(2.0))
}

/// `np.sum(np.square(a))` in numpy's summation order (pairwise over the whole array, as
/// numpy 2.4 sums a contiguous array: checked bit for bit on 3000 random arrays each of 3, 6,
/// 8, 84 and 105 values), so costs match Gymnasium to the last bit.
pub fn np_sum_squares(a: &[f64]) -> f64 {
    pairwise(a, |x| x * x)
}

/// The same for a float32 array, summed in float32 as numpy does.
pub fn np_sum_squares_f32(a: &[f32]) -> f32 {
    pairwise(a, |x| x * x)
}

/// `np.sum(a)` of a contiguous float64 array (Humanoid's total body mass).
pub fn np_sum(a: &[f64]) -> f64 {
    pairwise(a, |x| x)
}

/// numpy's `pairwise_sum` of `f` of each value: a plain loop under 8 values, 8 accumulators up
/// to 128, halves above.
fn pairwise<T>(a: &[T], f: impl Fn(T) -> T + Copy) -> T
where
    T: Copy + Default + std::ops::Add<Output = T> + std::ops::AddAssign,
{
    let n = a.len();
    if n < 8 {
        a.iter().fold(T::default(), |acc, &x| acc + f(x))
    } else if n <= 128 {
        let mut r = [T::default(); 8];
        for (j, r) in r.iter_mut().enumerate() {
            *r = f(a[j]);
        }
        let full = n - n % 8;
        let mut i = 8;
        while i < full {
            for (j, r) in r.iter_mut().enumerate() {
                *r += f(a[i + j]);
            }
            i += 8;
        }
        let mut res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for &x in &a[full..] {
            res += f(x);
        }
        res
    } else {
        let mut n2 = n / 2;
        n2 -= n2 % 8;
        pairwise(&a[..n2], f) + pairwise(&a[n2..], f)
    }
}
