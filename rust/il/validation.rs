//! The validation split of `--validation_fraction`: which whole trajectories of each
//! iteration's batch are held out, drawn from the iteration's own seed stream, and
//! `validation_split.csv`, the record of them.

use rand::SeedableRng;
use rand_pcg::Pcg64;

use crate::error::Result;
use crate::folder::Folder;
use crate::run::rollout::derive_seed;

const STREAM_VALIDATION: u64 = 30_000;

/// The indices of the trajectories (of `n` in an iteration's batch) held out for validation:
/// round(fraction·n) of them, at least 1 and at most n − 1, drawn from the iteration's own
/// seed stream. Whole trajectories, since single transitions of one episode leak into each
/// other. None when the fraction is 0 or the batch has a single trajectory.
pub fn held_out(n: usize, fraction: f64, seed: u64, itr: usize) -> Vec<usize> {
    if fraction <= 0.0 || n < 2 {
        return Vec::new();
    }
    let k = ((fraction * n as f64).round() as usize).clamp(1, n - 1);
    let mut rng = Pcg64::seed_from_u64(derive_seed(seed, STREAM_VALIDATION, itr as u64));
    let mut picked = rand::seq::index::sample(&mut rng, n, k).into_vec();
    picked.sort_unstable();
    picked
}

/// `validation_split.csv`: which trajectories of each iteration's batch were held out.
pub(crate) fn record_split(run: &Folder, itr: usize, n: usize, held_out: &[usize]) -> Result<()> {
    let name = "validation_split.csv";
    let mut rows = match run.read(name, crate::input_file::MAX_INPUT_BYTES)? {
        Some(raw) => {
            crate::log::csv_file::parse_records(&String::from_utf8_lossy(&raw), &run.join(name))?
        }
        None => Vec::new(),
    };
    if rows.is_empty() {
        rows.push(vec!["itr".into(), "num_trajs".into(), "held_out".into()]);
    }
    // A resumed iteration replaces its own row.
    let itr_text = itr.to_string();
    rows.retain(|r| r.first() != Some(&itr_text));
    let ids: Vec<String> = held_out.iter().map(|i| i.to_string()).collect();
    rows.push(vec![itr_text, n.to_string(), ids.join(" ")]);
    let bytes = crate::log::csv_file::table_bytes(&rows[0], &rows[1..]);
    run.write(name, &bytes)
}
