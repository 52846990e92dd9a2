//! CSV, written and read through the `csv` crate only (RFC 4180 quoting, `\n` line ends):
//! a record as bytes, a whole table as bytes, and a file's records as text or numbers.
use std::path::Path;

use crate::error::{Error, Result};

/// One record, ending in `\n`, quoted where a cell needs it (a β schedule's comma).
pub fn record_bytes<I, S>(cells: I) -> Vec<u8>
where
    I: IntoIterator<Item = S>,
    S: AsRef<[u8]>,
{
    let mut w = csv::WriterBuilder::new()
        .flexible(true)
        .from_writer(Vec::new());
    w.write_record(cells).expect("writing into memory");
    w.into_inner().expect("writing into memory")
}

/// A header and its rows, as a file's bytes.
pub fn table_bytes<S: AsRef<[u8]>>(header: &[S], rows: &[Vec<String>]) -> Vec<u8> {
    let mut out = record_bytes(header);
    for r in rows {
        out.extend(record_bytes(r));
    }
    out
}

/// The records of CSV text (the header first); rows may differ in length.
pub fn parse_records(text: &str, path: &Path) -> Result<Vec<Vec<String>>> {
    csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(text.as_bytes())
        .records()
        .enumerate()
        .map(|(i, r)| {
            r.map(|r| r.iter().map(String::from).collect())
                .map_err(|e| Error::BadFile {
                    path: path.to_path_buf(),
                    field: format!("line {}", i + 1),
                    message: e.to_string(),
                })
        })
        .collect()
}

/// A CSV file's records (the header first).
pub fn read_records(path: &Path) -> Result<Vec<Vec<String>>> {
    let raw = crate::input_file::read_input(path)?;
    parse_records(&String::from_utf8_lossy(&raw), path)
}

/// A cell as a number: empty is NaN (not logged that row).
pub fn number(cell: &str) -> Option<f64> {
    if cell.is_empty() {
        Some(f64::NAN)
    } else {
        cell.parse().ok()
    }
}

/// A CSV file of numbers under a header (`metrics.csv`): the header and the rows, empty
/// cells NaN; a cell that is not a number is an error naming its row and column.
pub fn read_numbers(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>)> {
    let mut records = read_records(path)?.into_iter();
    let header = records.next().ok_or_else(|| Error::BadFile {
        path: path.to_path_buf(),
        field: "header".into(),
        message: "file is empty".into(),
    })?;
    let rows = records
        .enumerate()
        .map(|(i, r)| {
            r.iter()
                .enumerate()
                .map(|(j, c)| {
                    number(c).ok_or_else(|| Error::BadFile {
                        path: path.to_path_buf(),
                        field: format!(
                            "row {}, {}",
                            i + 1,
                            header.get(j).map_or("?", String::as_str)
                        ),
                        message: format!("'{c}' is not a number"),
                    })
                })
                .collect()
        })
        .collect::<Result<Vec<Vec<f64>>>>()?;
    Ok((header, rows))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_with_commas_quotes_and_newlines_round_trip() {
        let header = ["dagger_beta_schedule", "seed", "note"];
        let rows = vec![
            vec![
                "exponential:1,0.5".to_string(),
                "1".into(),
                "say \"hi\"".into(),
            ],
            vec!["constant:0".to_string(), "2".into(), "two\nlines".into()],
            vec!["linear:3".to_string(), "3".into(), String::new()],
        ];
        let bytes = table_bytes(&header, &rows);
        let text = String::from_utf8(bytes).unwrap();
        assert!(text.starts_with("dagger_beta_schedule,seed,note\n\"exponential:1,0.5\",1,"));
        let back = parse_records(&text, Path::new("t.csv")).unwrap();
        assert_eq!(back[0], header);
        assert_eq!(back[1..], rows[..]);
    }

    #[test]
    fn numbers_read_with_empty_cells_as_nan_and_name_a_bad_cell() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("metrics.csv");
        std::fs::write(&path, "itr,a,b\n0,1.5,\n1,x,2\n").unwrap();
        let err = read_numbers(&path).unwrap_err().to_string();
        assert!(
            err.contains("row 2, a") && err.contains("'x' is not a number"),
            "{err}"
        );
        std::fs::write(&path, "itr,a,b\n0,1.5,\n").unwrap();
        let (header, rows) = read_numbers(&path).unwrap();
        assert_eq!(header, ["itr", "a", "b"]);
        assert_eq!(rows[0][..2], [0.0, 1.5]);
        assert!(rows[0][2].is_nan());
    }
}
