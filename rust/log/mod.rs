//! Run logs: the metrics CSV, TensorBoard event files (written and read), figures and videos.
pub mod console;
pub mod csv_file;
pub mod events_reader;
pub mod figure;
mod legend;
pub mod metrics;
mod pdf;
pub mod plot;
pub mod tensorboard;
pub mod ticks;
pub mod video;

pub use events_reader::read_scalars;
pub use figure::{Curve, Dash, FigSize, Figure, PALETTE, RefLine, Spread, XAxis, check_format};
pub use metrics::{METRICS_CSV, MetricsCsv, read_metrics_csv};
pub use plot::{draw, draw_panels};
pub use tensorboard::EventWriter;
pub use ticks::value_label;
pub use video::{Mp4Writer, decode_rgb, gif_side_by_side};
