//! What a run writes: `timeseries.csv` (a header of the columns' names, quoted when they hold a
//! comma; one row per communication point, every value in its shortest round-trip form),
//! `data.f64` (the same rows as little-endian f64, for the harness) and `result.json`
//! (everything else of the [`Outcome`]).

use crate::master::Outcome;
use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;

fn write(path: &Path, bytes: &[u8]) -> Result<(), String> {
    std::fs::write(path, bytes).map_err(|e| format!("{}: {e}", path.display()))
}

/// Writes `dir/timeseries.csv`.
pub fn csv(o: &Outcome, dir: &Path) -> Result<(), String> {
    let path = dir.join("timeseries.csv");
    let f = std::fs::File::create(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut w = std::io::BufWriter::new(f);
    let err = |e: std::io::Error| format!("{}: {e}", path.display());
    // names such as base.R[1,1] hold commas: quoted as RFC 4180 says
    let quoted: Vec<String> =
        o.columns.iter().map(|c| if c.contains([',', '"']) { format!("\"{}\"", c.replace('"', "\"\"")) } else { c.clone() }).collect();
    writeln!(w, "{}", quoted.join(",")).map_err(err)?;
    let ncols = o.columns.len();
    let mut line = String::new();
    for row in o.data.chunks_exact(ncols.max(1)).take(o.rows) {
        line.clear();
        for (j, x) in row.iter().enumerate() {
            if j > 0 {
                line.push(',');
            }
            if x.is_nan() {
                line.push_str("nan");
            } else {
                let _ = write!(line, "{x:?}");
            }
        }
        line.push('\n');
        w.write_all(line.as_bytes()).map_err(err)?;
    }
    w.flush().map_err(err)
}

/// Writes `dir/data.f64`.
pub fn raw(o: &Outcome, dir: &Path) -> Result<(), String> {
    let mut bytes = Vec::with_capacity(o.data.len() * 8);
    for x in &o.data {
        bytes.extend_from_slice(&x.to_le_bytes());
    }
    write(&dir.join("data.f64"), &bytes)
}

/// Writes `dir/result.json`.
pub fn result(o: &Outcome, dir: &Path) -> Result<(), String> {
    let text = serde_json::to_string_pretty(o).map_err(|e| e.to_string())?;
    write(&dir.join("result.json"), text.as_bytes())
}
