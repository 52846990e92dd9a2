//! One iteration's metrics, typed: CS285's (`compute_metrics` and its trainer's own), then
//! mjil's, and the `metrics.csv` columns they fill, in the order CS285 prints them.
use crate::run::paths::Trajectory;
use crate::run::rollout::{ReturnStats, return_stats};

/// The CSV columns, CS285's names verbatim, then mjil's own: `Eval_NumRollouts` (the eval
/// episodes behind `Eval_StdReturn`), `Validation_Loss` (`--validation_fraction`),
/// `Training_Loss_Avg100` (the mean over the iteration's last 100 steps, beside CS285's
/// last-step `Training Loss`) and `DAgger_Beta` (the β that collected the iteration's data).
pub const COLUMNS: [&str; 18] = [
    "Eval_AverageReturn",
    "Eval_StdReturn",
    "Eval_MaxReturn",
    "Eval_MinReturn",
    "Eval_AverageEpLen",
    "Train_AverageReturn",
    "Train_StdReturn",
    "Train_MaxReturn",
    "Train_MinReturn",
    "Train_AverageEpLen",
    "Training Loss",
    "Train_EnvstepsSoFar",
    "TimeSinceStart",
    "Initial_DataCollection_AverageReturn",
    "Eval_NumRollouts",
    "Validation_Loss",
    "Training_Loss_Avg100",
    "DAgger_Beta",
];

/// Columns that measure time and so differ between otherwise identical runs.
pub const TIMING_COLUMNS: [&str; 1] = ["TimeSinceStart"];

/// How many of an iteration's last training steps `Training_Loss_Avg100` averages.
pub const LOSS_WINDOW: usize = 100;

/// What a logged iteration reports.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct IterationMetrics {
    pub eval: ReturnStats,
    /// The iteration's training data: the expert's paths at iteration 0, then DAgger's.
    pub train: ReturnStats,
    /// The loss of the iteration's last training step (CS285's `Training Loss`).
    pub training_loss: f64,
    pub training_loss_avg100: f64,
    pub train_envsteps_so_far: usize,
    pub time_since_start: f64,
    pub initial_data_collection_average_return: f64,
    /// The training loss function on every held-out transition; `None` without a split.
    pub validation_loss: Option<f64>,
    /// `None` for behaviour cloning and at DAgger's iteration 0 (the expert's data).
    pub dagger_beta: Option<f64>,
}

impl IterationMetrics {
    /// The return statistics CS285's `compute_metrics` gives for these paths.
    pub fn returns(paths: &[Trajectory], eval_paths: &[Trajectory]) -> (ReturnStats, ReturnStats) {
        (return_stats(eval_paths), return_stats(paths))
    }

    /// (column, value) in `COLUMNS` order; a metric that is `None` is left out (an empty cell).
    pub fn values(&self) -> Vec<(&'static str, f64)> {
        let (e, t) = (&self.eval, &self.train);
        let mut v = vec![
            ("Eval_AverageReturn", e.mean),
            ("Eval_StdReturn", e.std),
            ("Eval_MaxReturn", e.max),
            ("Eval_MinReturn", e.min),
            ("Eval_AverageEpLen", e.mean_len),
            ("Train_AverageReturn", t.mean),
            ("Train_StdReturn", t.std),
            ("Train_MaxReturn", t.max),
            ("Train_MinReturn", t.min),
            ("Train_AverageEpLen", t.mean_len),
            ("Training Loss", self.training_loss),
            ("Train_EnvstepsSoFar", self.train_envsteps_so_far as f64),
            ("TimeSinceStart", self.time_since_start),
            (
                "Initial_DataCollection_AverageReturn",
                self.initial_data_collection_average_return,
            ),
            ("Eval_NumRollouts", e.episodes as f64),
        ];
        if let Some(l) = self.validation_loss {
            v.push(("Validation_Loss", l));
        }
        v.push(("Training_Loss_Avg100", self.training_loss_avg100));
        if let Some(b) = self.dagger_beta {
            v.push(("DAgger_Beta", b));
        }
        v
    }
}
