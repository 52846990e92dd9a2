//! What `Env.render` draws: the frame's state (after a step, the step to redo from the state
//! it started at), and the env's render worker with the first frame it drew.
use mjil::env::Env as RustEnv;
use mjil_bindings::BridgeError;
use mjil_bindings::render::Renderer;

use crate::env::Action;

/// A state to draw, and after a step the controls of the step that left it. After `mj_step`
/// MuJoCo's poses (`xpos`, `geom_xpos`, ...) are those of the last substep's start, not of the
/// new `qpos`, and Gymnasium's `render()` draws them as they are: the worker redoes the step
/// from `qpos`/`qvel` with `ctrl` so the frame is Gymnasium's. Without `stepped` (after a
/// reset or `set_state`, whose poses are the state's) it draws the state itself.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FrameState {
    #[serde(with = "mjil::bits::many")]
    pub qpos: Vec<f64>,
    #[serde(with = "mjil::bits::many")]
    pub qvel: Vec<f64>,
    #[serde(with = "mjil::bits::many")]
    pub ctrl: Vec<f64>,
    pub stepped: bool,
}

impl FrameState {
    /// `env`'s current state, drawn as it is.
    pub fn of(env: &dyn RustEnv) -> FrameState {
        FrameState {
            qpos: env.qpos().to_vec(),
            qvel: env.qvel().to_vec(),
            ctrl: Vec::new(),
            stepped: false,
        }
    }

    /// Keeps `env`'s state and the action it is about to step with (buffers reused: this
    /// runs on every step); `stepped` is set once the step succeeded.
    pub fn keep(&mut self, env: &dyn RustEnv, action: &Action) {
        self.qpos.clear();
        self.qpos.extend_from_slice(env.qpos());
        self.qvel.clear();
        self.qvel.extend_from_slice(env.qvel());
        self.ctrl.clear();
        // Gymnasium's `data.ctrl[:] = action`: a float32 action widened exactly.
        match action {
            Action::F32(a) => self.ctrl.extend(a.iter().map(|&x| f64::from(x))),
            Action::F64(a) => self.ctrl.extend_from_slice(a),
        }
        self.stepped = false;
    }

    fn ctrl(&self) -> Option<&[f64]> {
        self.stepped.then_some(self.ctrl.as_slice())
    }
}

/// An env's render worker (started at the first `render`) and the first frame it drew:
/// Gymnasium's free cameras (Ant's, HalfCheetah's) are aimed at the first frame their renderer
/// draws, so a copy's new worker draws the original's first frame before its own.
#[derive(Default)]
pub struct Frames {
    renderer: Option<Renderer>,
    pub aim: Option<FrameState>,
}

impl Frames {
    /// `frame` as a `height × width × 3` RGB frame of env `id` (made with `kwargs`).
    pub fn draw(
        &mut self,
        (id, kwargs): (&str, &[(String, String)]),
        size: (usize, usize),
        frame_skip: usize,
        frame: &FrameState,
    ) -> Result<Vec<u8>, BridgeError> {
        if self.renderer.as_ref().is_none_or(|r| r.size() != size) {
            self.renderer = None;
            // Every core draws: a lone worker, as Gymnasium's renderer takes them all.
            let mut renderer = Renderer::new(id, kwargs, size, 0, frame_skip, 0)?;
            let aim = self.aim.get_or_insert_with(|| frame.clone());
            if aim != frame {
                renderer.render(&aim.qpos, &aim.qvel, aim.ctrl())?;
            }
            self.renderer = Some(renderer);
        }
        let renderer = self.renderer.as_mut().expect("made above");
        renderer.render(&frame.qpos, &frame.qvel, frame.ctrl())
    }

    /// Stops the worker; a later `draw` starts a new one, aimed at its own first frame (as
    /// Gymnasium's `close` then `render`).
    pub fn close(&mut self) {
        self.renderer = None;
        self.aim = None;
    }
}
