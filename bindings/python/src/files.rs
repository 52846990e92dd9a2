//! Files the Python side writes and reads, through the library's one path: CSV by the `csv`
//! crate, and atomic replacement (temp file, fsync, rename, fsync of the folder).
use std::path::PathBuf;

use pyo3::prelude::*;

use crate::errors::to_py;

/// Writes a CSV file (a header, then the rows; every cell text) atomically.
#[pyfunction]
pub fn write_csv(path: PathBuf, header: Vec<String>, rows: Vec<Vec<String>>) -> PyResult<()> {
    let bytes = mjil::log::csv_file::table_bytes(&header, &rows);
    mjil::outputs::write_atomic(&path, &bytes).map_err(to_py)
}

/// A CSV file's records, the header first, as text.
#[pyfunction]
pub fn read_csv(path: PathBuf) -> PyResult<Vec<Vec<String>>> {
    mjil::log::csv_file::read_records(&path).map_err(to_py)
}

/// Replaces `path` with `data` atomically: a stop at any moment leaves the old file or the
/// new one.
#[pyfunction]
pub fn write_atomic(path: PathBuf, data: &[u8]) -> PyResult<()> {
    mjil::outputs::write_atomic(&path, data).map_err(to_py)
}
