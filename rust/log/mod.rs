//! Run logs: the metrics CSV, TensorBoard event files, and the run's parameters.
pub mod metrics;
pub mod tensorboard;

pub use metrics::{COLUMNS, MetricsCsv, TIMING_COLUMNS, compute_metrics, read_metrics_csv};
pub use tensorboard::EventWriter;
