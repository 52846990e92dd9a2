//! Run logs: the metrics CSV, TensorBoard event files (written and read), and figures.
pub mod events_reader;
pub mod metrics;
pub mod plot;
pub mod tensorboard;

pub use events_reader::read_scalars;
pub use metrics::{COLUMNS, MetricsCsv, TIMING_COLUMNS, compute_metrics, read_metrics_csv};
pub use plot::{Curve, Figure, draw};
pub use tensorboard::EventWriter;
