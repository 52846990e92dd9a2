//! Sharing an env's mjModel and mjData with mujoco's Python `MjModel` and `MjData`, so that
//! Python reads and edits (masses, frictions, `qpos`) the very memory the Rust env steps.
//!
//! mujoco's `MjModel._from_model_ptr` takes ownership of the model it wraps, and `MjData`
//! can only be made by mujoco itself; so the model is handed over and the data adopted: from
//! then on the Python objects own both, and this crate only points at them.
use super::{Data, Keeper, Model, ffi, guarded};
use crate::error::MujocoError;

impl Model {
    /// The address of the mjModel (what mujoco's Python `MjModel._address` gives).
    pub fn address(&self) -> usize {
        self.ptr.as_ptr() as usize
    }

    /// Whether the model has been handed over (`hand_over`).
    pub fn handed_over(&self) -> bool {
        self.keeper.get().is_some()
    }

    /// The owner the model was handed to, if it was.
    pub fn keeper(&self) -> Option<&Keeper> {
        self.keeper.get()
    }

    /// Hands the mjModel to the owner `wrap` makes of its address (once; later calls do
    /// nothing and return Ok). This model stops freeing it and keeps the owner instead.
    ///
    /// # Safety
    /// The owner `wrap` returns must own the mjModel at that address: keep it alive while the
    /// owner lives and free it at most once, after. If `wrap` fails it must not have taken it.
    pub unsafe fn hand_over<E>(
        &self,
        wrap: impl FnOnce(usize) -> Result<Keeper, E>,
    ) -> Result<(), E> {
        if self.handed_over() {
            return Ok(());
        }
        let keeper = wrap(self.address())?;
        // A second hand-over cannot race this one: callers hold the env (and its Data) by &mut.
        let _ = self.keeper.set(keeper);
        Ok(())
    }
}

impl Model {
    /// Copies every field of the mjModel at `source` into this one (`mj_copyModel`): a
    /// pickled env's edited model, restored. Only a handed-over model is written, as it is
    /// Python's to edit anyway; the sizes must match.
    ///
    /// # Safety
    /// `source` must be a live mjModel not written while this runs.
    pub unsafe fn copy_from(&self, source: usize) -> Result<(), MujocoError> {
        let src = source as *const ffi::mjModel;
        // SAFETY: the caller promises a live mjModel at `source`; only its size is read here.
        let (theirs, ours) = (unsafe { (*src).nbuffer }, self.raw().nbuffer);
        if !self.handed_over() || src.is_null() || theirs != ours {
            return Err(MujocoError::Engine {
                message: format!(
                    "a model of {theirs} bytes cannot replace this env's ({ours} bytes{})",
                    if self.handed_over() {
                        ""
                    } else {
                        ", not shared"
                    }
                ),
            });
        }
        // SAFETY: both are live models of the same buffer size; mj_copyModel with a dest
        // copies into its existing buffer; an mju_error unwinds (C-unwind) to `guarded`.
        guarded(|| unsafe { super::unwinding::mj_copyModel(self.ptr.as_ptr(), src) })?;
        Ok(())
    }
}

impl Data {
    /// The address of the mjData (what mujoco's Python `MjData._address` gives).
    pub fn address(&self) -> usize {
        self.ptr.as_ptr() as usize
    }

    /// Whether this data steps an adopted mjData (`adopt`).
    pub fn adopted(&self) -> bool {
        self.keeper.is_some()
    }

    /// The owner of the adopted mjData, if there is one.
    pub fn keeper(&self) -> Option<&Keeper> {
        self.keeper.as_ref()
    }

    /// Continues in the mjData at `address` (made by `owner` for this data's model): the
    /// whole state is copied into it (`mj_copyData`), the old one freed, and from then on
    /// every step, read and write is on the adopted one, which `owner` keeps alive.
    ///
    /// # Safety
    /// `address` must be a live mjData made by `mj_makeData` for this data's model (same
    /// sizes), owned by `owner` for as long as `owner` lives, and used by nobody else while
    /// this data is stepped.
    pub unsafe fn adopt(&mut self, address: usize, owner: Keeper) -> Result<(), MujocoError> {
        let new =
            std::ptr::NonNull::new(address as *mut ffi::mjData).ok_or(MujocoError::Engine {
                message: "adopt: a null mjData".into(),
            })?;
        let (m, old) = (self.model.ptr.as_ptr(), self.ptr.as_ptr());
        if new.as_ptr() == old {
            return Ok(());
        }
        // SAFETY: both are live mjData of model m (the caller's promise for `new`); the
        // copy allocates nothing in `new` of another size.
        unsafe { ffi::mj_copyData(new.as_ptr(), m, old) };
        if self.keeper.is_none() {
            // SAFETY: old came from mj_makeData and is freed once, here; nothing points at it.
            unsafe { ffi::mj_deleteData(old) };
        }
        self.ptr = new;
        self.keeper = Some(owner);
        Ok(())
    }
}
