//! The libmujoco boundary: model and data lifetime, stepping, and safe views of the state arrays.
use std::any::Any;
use std::ffi::{CStr, CString, c_char, c_int};
use std::path::{Path, PathBuf};
use std::ptr::NonNull;
use std::sync::{Arc, OnceLock};

use mujoco_rs::mujoco_c as ffi;

use crate::error::MujocoError;
use handlers::guarded;
pub use handlers::{Warning, warnings};

mod handlers;
mod shared;

/// The entry points that can raise `mju_error`, declared C-unwind so the error handler's
/// unwinding through them is defined behaviour (MuJoCo's own Python bindings throw through
/// the same frames). Same symbols as mujoco-rs's declarations, other ABI string.
#[allow(clashing_extern_declarations)]
mod unwinding {
    use mujoco_rs::mujoco_c::{mjData, mjModel};
    unsafe extern "C-unwind" {
        pub fn mj_makeData(m: *const mjModel) -> *mut mjData;
        pub fn mj_step(m: *const mjModel, d: *mut mjData);
        pub fn mj_forward(m: *const mjModel, d: *mut mjData);
        pub fn mj_rnePostConstraint(m: *const mjModel, d: *mut mjData);
        pub fn mj_resetData(m: *const mjModel, d: *mut mjData);
        pub fn mj_copyModel(dest: *mut mjModel, src: *const mjModel) -> *mut mjModel;
    }
}

/// The MuJoCo version these bindings were generated for (`mjVERSION_HEADER`).
pub const HEADER_VERSION: i32 = ffi::mjVERSION_HEADER as i32;

/// The version number of the libmujoco loaded at run time (e.g. 3017000).
pub fn library_version() -> i32 {
    // SAFETY: mj_version takes no arguments and only returns a constant.
    unsafe { ffi::mj_version() }
}

/// The version string of the loaded libmujoco (e.g. "3.17.0").
pub fn library_version_string() -> String {
    // SAFETY: mj_versionString returns a pointer to a static NUL-terminated string.
    unsafe { CStr::from_ptr(ffi::mj_versionString()) }
        .to_string_lossy()
        .into_owned()
}

/// Stops with an error when the loaded libmujoco is not the one the bindings were built for:
/// the struct layouts the bindings assume would then be wrong. Installs MuJoCo's error and
/// warning handlers (see `handlers`) the first time.
pub fn check_version() -> Result<(), MujocoError> {
    handlers::install();
    let found = library_version();
    if found != HEADER_VERSION {
        return Err(MujocoError::VersionMismatch {
            expected: HEADER_VERSION,
            found,
            found_string: library_version_string(),
        });
    }
    Ok(())
}

/// A compiled MuJoCo model (`mjModel`). Read-only once loaded, so it is shared between threads.
pub struct Model {
    ptr: NonNull<ffi::mjModel>,
    path: PathBuf,
    /// Who owns the mjModel once it is handed to mujoco's Python `MjModel` (see `shared`):
    /// then that object frees it, not this one.
    keeper: OnceLock<Keeper>,
}

/// What keeps a handed-over mjModel or mjData alive: mujoco's Python object wrapping it.
pub type Keeper = Box<dyn Any + Send + Sync>;

// SAFETY: nothing mutates an mjModel after mj_loadXML in this crate (every use takes
// `*const mjModel`), and MuJoCo documents concurrent reads of one model from many threads.
// Once handed to Python (`Model::hand_over`) Python code may write its fields, as with
// mujoco's own bindings; those writes happen while the caller holds the env that steps it.
unsafe impl Send for Model {}
// SAFETY: as above, shared access is read-only.
unsafe impl Sync for Model {}

impl Model {
    /// Loads and compiles an MJCF file.
    pub fn from_xml(path: &Path) -> Result<Arc<Model>, MujocoError> {
        check_version()?;
        if !path.is_file() {
            return Err(MujocoError::MissingFile {
                path: path.to_path_buf(),
            });
        }
        let c_path =
            CString::new(path.to_string_lossy().as_bytes()).map_err(|_| MujocoError::Load {
                path: path.to_path_buf(),
                message: "path contains a NUL byte".into(),
            })?;
        let mut err = [0 as c_char; 1000];
        // SAFETY: c_path is NUL-terminated, vfs may be null, and err is a writable buffer
        // whose size we pass.
        let raw = unsafe {
            ffi::mj_loadXML(
                c_path.as_ptr(),
                std::ptr::null(),
                err.as_mut_ptr(),
                err.len() as c_int,
            )
        };
        match NonNull::new(raw) {
            Some(ptr) => Ok(Arc::new(Model {
                ptr,
                path: path.to_path_buf(),
                keeper: OnceLock::new(),
            })),
            None => {
                // SAFETY: mj_loadXML writes a NUL-terminated message into err on failure.
                let message = unsafe { CStr::from_ptr(err.as_ptr()) }
                    .to_string_lossy()
                    .into_owned();
                Err(MujocoError::Load {
                    path: path.to_path_buf(),
                    message,
                })
            }
        }
    }

    fn raw(&self) -> &ffi::mjModel {
        // SAFETY: ptr came from a successful mj_loadXML and lives until Drop.
        unsafe { self.ptr.as_ref() }
    }

    /// The MJCF file this model was loaded from.
    pub fn path(&self) -> &Path {
        &self.path
    }
    pub fn nq(&self) -> usize {
        self.raw().nq as usize
    }
    pub fn nv(&self) -> usize {
        self.raw().nv as usize
    }
    pub fn nu(&self) -> usize {
        self.raw().nu as usize
    }
    pub fn na(&self) -> usize {
        self.raw().na as usize
    }
    pub fn nbody(&self) -> usize {
        self.raw().nbody as usize
    }
    pub fn nsite(&self) -> usize {
        self.raw().nsite as usize
    }
    pub fn ntendon(&self) -> usize {
        self.raw().ntendon as usize
    }
    /// `opt.timestep`, seconds per `mj_step`.
    pub fn timestep(&self) -> f64 {
        self.raw().opt.timestep
    }
    /// `qpos0`, the reference configuration (`nq`).
    pub fn qpos0(&self) -> &[f64] {
        // SAFETY: qpos0 holds nq doubles owned by the model.
        unsafe { std::slice::from_raw_parts(self.raw().qpos0, self.nq()) }
    }
    /// `actuator_ctrlrange`, `[nu × 2]` row-major (low, high).
    pub fn actuator_ctrlrange(&self) -> &[f64] {
        // SAFETY: actuator_ctrlrange holds nu*2 doubles owned by the model.
        unsafe { std::slice::from_raw_parts(self.raw().actuator_ctrlrange, self.nu() * 2) }
    }
    /// `body_mass`, each body's mass (`nbody`).
    pub fn body_mass(&self) -> &[f64] {
        // SAFETY: body_mass holds nbody doubles owned by the model, which nothing mutates
        // after loading (see `Sync` above) and which lives as long as &self.
        unsafe { std::slice::from_raw_parts(self.raw().body_mass, self.nbody()) }
    }
    /// The id of the body called `name`, if any.
    pub fn body_id(&self, name: &str) -> Option<usize> {
        let c_name = CString::new(name).ok()?;
        // SAFETY: the model is valid and c_name is NUL-terminated.
        let id = unsafe {
            ffi::mj_name2id(
                self.ptr.as_ptr(),
                ffi::mjtObj::mjOBJ_BODY as c_int,
                c_name.as_ptr(),
            )
        };
        (id >= 0).then_some(id as usize)
    }
}

impl Drop for Model {
    fn drop(&mut self) {
        if self.keeper.get().is_some() {
            // Python's MjModel owns it now and frees it when the last reference goes.
            return;
        }
        // SAFETY: ptr is a live model from mj_loadXML; every Data holds an Arc<Model>, so
        // none outlives it.
        unsafe { ffi::mj_deleteModel(self.ptr.as_ptr()) }
    }
}

/// Simulation state (`mjData`) of one model. Owned by one thread at a time.
pub struct Data {
    ptr: NonNull<ffi::mjData>,
    model: Arc<Model>,
    /// MuJoCo's message once an error stopped a call half-way: the state is not trusted after.
    failed: Option<String>,
    /// The Python `MjData` whose mjData this one steps, once adopted (see `shared`).
    keeper: Option<Keeper>,
}

// SAFETY: an mjData is touched only through &mut self (or &self for reads), so moving it to
// another thread is sound; the model it points to is Sync.
unsafe impl Send for Data {}

macro_rules! state_view {
    ($get:ident, $get_mut:ident, $field:ident, $len:expr, $doc:literal) => {
        #[doc = $doc]
        pub fn $get(&self) -> &[f64] {
            let len = $len(&*self.model);
            // SAFETY: the field is an array of `len` doubles inside the live mjData.
            unsafe { std::slice::from_raw_parts(self.raw().$field, len) }
        }
        #[doc = $doc]
        pub fn $get_mut(&mut self) -> &mut [f64] {
            let len = $len(&*self.model);
            // SAFETY: as above; &mut self gives exclusive access.
            unsafe { std::slice::from_raw_parts_mut(self.raw().$field, len) }
        }
    };
}

/// A read-only view of a quantity MuJoCo computes from the state (writing it would change
/// nothing the next step reads, so no `_mut` is offered).
macro_rules! derived_view {
    ($get:ident, $field:ident, $len:expr, $doc:literal) => {
        #[doc = $doc]
        pub fn $get(&self) -> &[f64] {
            let len = $len(&*self.model);
            let ptr = self.raw().$field;
            if len == 0 || ptr.is_null() {
                // A model without tendons (say) may leave the field null.
                return &[];
            }
            // SAFETY: mj_makeData allocates the field as `len` doubles inside the live mjData,
            // which &self keeps alive and unaliased by writers for the slice's lifetime; the
            // pointer is not null (checked above).
            unsafe { std::slice::from_raw_parts(ptr, len) }
        }
    };
}

impl Data {
    /// `mj_makeData`: a fresh state at `qpos0`.
    pub fn new(model: Arc<Model>) -> Result<Data, MujocoError> {
        let m = model.ptr.as_ptr();
        // SAFETY: model is a live mjModel; an mju_error unwinds to `guarded`.
        let raw = guarded(|| unsafe { unwinding::mj_makeData(m) })?;
        let ptr = NonNull::new(raw).ok_or_else(|| MujocoError::MakeData {
            path: model.path.clone(),
        })?;
        Ok(Data {
            ptr,
            model,
            failed: None,
            keeper: None,
        })
    }

    fn raw(&self) -> &ffi::mjData {
        // SAFETY: ptr came from mj_makeData and lives until Drop.
        unsafe { self.ptr.as_ref() }
    }

    pub fn model(&self) -> &Arc<Model> {
        &self.model
    }

    state_view!(
        qpos,
        qpos_mut,
        qpos,
        Model::nq,
        "`qpos`, generalized positions (`nq`)."
    );
    state_view!(
        qvel,
        qvel_mut,
        qvel,
        Model::nv,
        "`qvel`, generalized velocities (`nv`)."
    );
    state_view!(
        ctrl,
        ctrl_mut,
        ctrl,
        Model::nu,
        "`ctrl`, actuator controls (`nu`)."
    );
    state_view!(
        act,
        act_mut,
        act,
        Model::na,
        "`act`, actuator activations (`na`)."
    );
    state_view!(
        qacc_warmstart,
        qacc_warmstart_mut,
        qacc_warmstart,
        Model::nv,
        "`qacc_warmstart`, the solver's warm start (`nv`)."
    );
    state_view!(
        xpos,
        xpos_mut,
        xpos,
        |m: &Model| m.nbody() * 3,
        "`xpos`, body positions in the world frame (`nbody × 3`)."
    );
    state_view!(
        xipos,
        xipos_mut,
        xipos,
        |m: &Model| m.nbody() * 3,
        "`xipos`, body centres of mass in the world frame (`nbody × 3`)."
    );
    state_view!(
        cfrc_ext,
        cfrc_ext_mut,
        cfrc_ext,
        |m: &Model| m.nbody() * 6,
        "`cfrc_ext`, external contact forces per body (`nbody × 6`), valid after `rne_post_constraint`."
    );

    derived_view!(
        site_xpos,
        site_xpos,
        |m: &Model| m.nsite() * 3,
        "`site_xpos`, site positions in the world frame (`nsite × 3`)."
    );

    derived_view!(
        cinert,
        cinert,
        |m: &Model| m.nbody() * 10,
        "`cinert`, body inertias about the subtree's centre of mass (`nbody × 10`)."
    );
    derived_view!(
        cvel,
        cvel,
        |m: &Model| m.nbody() * 6,
        "`cvel`, body velocities about the subtree's centre of mass (`nbody × 6`)."
    );
    derived_view!(
        qfrc_actuator,
        qfrc_actuator,
        Model::nv,
        "`qfrc_actuator`, the actuators' force in joint space (`nv`)."
    );
    derived_view!(
        ten_length,
        ten_length,
        Model::ntendon,
        "`ten_length`, tendon lengths (`ntendon`)."
    );
    derived_view!(
        ten_velocity,
        ten_velocity,
        Model::ntendon,
        "`ten_velocity`, tendon velocities (`ntendon`)."
    );
    derived_view!(
        qfrc_constraint,
        qfrc_constraint,
        Model::nv,
        "`qfrc_constraint`, the constraint force in joint space (`nv`)."
    );

    /// `time`, simulated seconds.
    pub fn time(&self) -> f64 {
        self.raw().time
    }

    /// `mj_step`, `nstep` times (as the Python bindings' `mj_step(m, d, nstep)`). A MuJoCo
    /// error (an arena overflow, say) is returned, and this `Data` refuses further use.
    pub fn step(&mut self, nstep: usize) -> Result<(), MujocoError> {
        for _ in 0..nstep {
            self.call(unwinding::mj_step)?;
        }
        Ok(())
    }

    /// `mj_forward`.
    pub fn forward(&mut self) -> Result<(), MujocoError> {
        self.call(unwinding::mj_forward)
    }

    /// `mj_rnePostConstraint`: fills `cfrc_ext` and the other post-constraint quantities.
    pub fn rne_post_constraint(&mut self) -> Result<(), MujocoError> {
        self.call(unwinding::mj_rnePostConstraint)
    }

    /// `mj_getState` of `mjSTATE_INTEGRATION` into `state` (resized to fit): everything the
    /// next `mj_step` reads (time, qpos, qvel, act, history, warm start, controls, applied
    /// forces, mocap, userdata, plugin state), so a `Data` given it by
    /// `set_integration_state` steps on bit for bit.
    pub fn integration_state_into(&self, state: &mut Vec<f64>) {
        let sig = ffi::mjtState::mjSTATE_INTEGRATION as c_int;
        let m = self.model.ptr.as_ptr();
        // SAFETY: m is a live mjModel; mj_stateSize only reads its sizes.
        let n = unsafe { ffi::mj_stateSize(m, sig) } as usize;
        state.resize(n, 0.0);
        // SAFETY: model and data are live and belong together; `state` holds exactly
        // mj_stateSize(m, sig) values, which is what mj_getState writes for this signature.
        unsafe { ffi::mj_getState(m, self.ptr.as_ptr(), state.as_mut_ptr(), sig) };
    }

    /// `mj_setState` of `mjSTATE_INTEGRATION` from `integration_state`'s values; derived
    /// quantities stay stale until the next `forward` or `step`.
    pub fn set_integration_state(&mut self, state: &[f64]) -> Result<(), MujocoError> {
        let sig = ffi::mjtState::mjSTATE_INTEGRATION as c_int;
        let m = self.model.ptr.as_ptr();
        // SAFETY: as in integration_state.
        let n = unsafe { ffi::mj_stateSize(m, sig) } as usize;
        if state.len() != n {
            return Err(MujocoError::StateSize {
                path: self.model.path.clone(),
                expected: n,
                actual: state.len(),
            });
        }
        // SAFETY: model and data are live and belong together, &mut self is exclusive, and
        // `state` holds the mj_stateSize(m, sig) values mj_setState reads for this signature
        // (a valid signature: mj_setState raises no error for it).
        unsafe { ffi::mj_setState(m, self.ptr.as_ptr(), state.as_ptr(), sig) };
        Ok(())
    }

    /// `mj_resetData`: back to `qpos0`, zero velocity, time 0, warm start cleared.
    pub fn reset(&mut self) -> Result<(), MujocoError> {
        self.call(unwinding::mj_resetData)
    }

    fn call(
        &mut self,
        f: unsafe extern "C-unwind" fn(*const ffi::mjModel, *mut ffi::mjData),
    ) -> Result<(), MujocoError> {
        if let Some(message) = &self.failed {
            return Err(MujocoError::Engine {
                message: format!("{message} (this state is unusable after that error)"),
            });
        }
        let (m, d) = (self.model.ptr.as_ptr(), self.ptr.as_ptr());
        // SAFETY: model and data are live and belong together; &mut self is exclusive. An
        // mju_error inside unwinds out through `f` (declared C-unwind) to `guarded`.
        guarded(|| unsafe { f(m, d) }).inspect_err(|e| {
            if let MujocoError::Engine { message } = e {
                self.failed = Some(message.clone());
            }
        })
    }
}

impl Drop for Data {
    fn drop(&mut self) {
        if self.keeper.is_some() {
            // An adopted mjData is its Python MjData's to free.
            return;
        }
        // SAFETY: ptr is a live mjData from mj_makeData, freed exactly once here.
        unsafe { ffi::mj_deleteData(self.ptr.as_ptr()) }
    }
}
