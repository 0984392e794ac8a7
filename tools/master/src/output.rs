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

/// Writes `dir/data.f64`, over the file that is there (not truncated first, then cut to
/// length: a server that writes the same size again and again into a RAM file system reuses
/// the file's pages instead of freeing and faulting them in again).
pub fn raw(o: &Outcome, dir: &Path) -> Result<(), String> {
    let path = dir.join("data.f64");
    let bytes = le_bytes(&o.data);
    let err = |e: std::io::Error| format!("{}: {e}", path.display());
    let mut f = std::fs::OpenOptions::new().write(true).create(true).truncate(false).open(&path).map_err(err)?;
    f.write_all(&bytes).map_err(err)?;
    f.set_len(bytes.len() as u64).map_err(err)
}

/// `data` as little-endian bytes: the memory itself on a little-endian machine (no copy).
#[cfg(target_endian = "little")]
fn le_bytes(data: &[f64]) -> std::borrow::Cow<'_, [u8]> {
    // SAFETY: f64 has no padding and every byte pattern is a valid u8; the slice covers
    // exactly the `data.len() * 8` bytes of `data`, borrowed for as long as `data` is
    std::borrow::Cow::Borrowed(unsafe { std::slice::from_raw_parts(data.as_ptr().cast::<u8>(), std::mem::size_of_val(data)) })
}

#[cfg(not(target_endian = "little"))]
fn le_bytes(data: &[f64]) -> std::borrow::Cow<'_, [u8]> {
    std::borrow::Cow::Owned(data.iter().flat_map(|x| x.to_le_bytes()).collect())
}

/// Writes `dir/result.json`.
pub fn result(o: &Outcome, dir: &Path) -> Result<(), String> {
    let text = serde_json::to_string_pretty(o).map_err(|e| e.to_string())?;
    write(&dir.join("result.json"), text.as_bytes())
}
