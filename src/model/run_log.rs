//! `log.csv` of a training run: one row of numbers per optimisation step, under a header of
//! column names. One reader and one writer for every kind of run (pre-training here, fine-tuning
//! in `rl::run`), so that a resumed run continues its log exactly.
use anyhow::{ensure, Context};
use std::path::Path;

/// The per-step log file of every training run.
pub const LOG_FILE: &str = "log.csv";

/// One row of a run's log: named numeric columns, the first of which is the step.
pub trait LogRow: Sized {
    /// Column names, in [`LogRow::values`] order.
    const COLUMNS: &'static [&'static str];
    /// The optimisation step the row ends (1 for the first).
    fn step(&self) -> u64;
    /// The row's values, one per column.
    fn values(&self) -> Vec<f64>;
    /// The row back from `values`; a reader may accept older, shorter layouts.
    fn from_values(values: &[f64]) -> anyhow::Result<Self>;
}

/// Writes `rows` as CSV (header, then one line per row) atomically.
pub fn write_log<R: LogRow>(path: &Path, rows: &[R]) -> anyhow::Result<()> {
    let mut csv = R::COLUMNS.join(",");
    csv.push('\n');
    for r in rows {
        let line: Vec<String> = r.values().iter().map(|v| format!("{v}")).collect();
        csv.push_str(&line.join(","));
        csv.push('\n');
    }
    crate::motion::io::write_atomic(path, csv.as_bytes())
}

/// The rows of the log at `path` up to and including `step` (the rows a resumed run keeps); no
/// file: none. A row that does not parse is an error naming its line.
pub fn read_log<R: LogRow>(path: &Path, step: u64) -> anyhow::Result<Vec<R>> {
    let mut rows = Vec::new();
    for (i, line) in read_csv_rows(path)?.iter().enumerate() {
        let at = || format!("{}:{}", path.display(), i + 2);
        let v: Vec<f64> = line
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .with_context(|| format!("{}: bad row", at()))?;
        let row = R::from_values(&v).with_context(at)?;
        if row.step() <= step {
            rows.push(row);
        }
    }
    Ok(rows)
}

/// The non-empty lines of a CSV file after its header; no file: none.
fn read_csv_rows(path: &Path) -> anyhow::Result<Vec<String>> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(text
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(str::to_string)
        .collect())
}

/// `values` as an array of `N` columns, or an error naming both counts.
pub fn columns<const N: usize>(values: &[f64]) -> anyhow::Result<[f64; N]> {
    ensure!(
        values.len() == N,
        "expected {N} columns, got {}",
        values.len()
    );
    let mut out = [0.0; N];
    out.copy_from_slice(values);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq)]
    struct Row(u64, f64);

    impl LogRow for Row {
        const COLUMNS: &'static [&'static str] = &["step", "loss"];
        fn step(&self) -> u64 {
            self.0
        }
        fn values(&self) -> Vec<f64> {
            vec![self.0 as f64, self.1]
        }
        fn from_values(v: &[f64]) -> anyhow::Result<Self> {
            let [s, l] = columns::<2>(v)?;
            Ok(Row(s as u64, l))
        }
    }

    #[test]
    fn a_log_reads_back_up_to_the_resumed_step_and_bad_rows_name_their_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(LOG_FILE);
        assert!(read_log::<Row>(&path, 10).unwrap().is_empty());
        let rows = [Row(1, 0.5), Row(2, 0.25), Row(3, 0.125)];
        write_log(&path, &rows).unwrap();
        assert_eq!(read_log::<Row>(&path, 2).unwrap(), rows[..2]);
        assert_eq!(read_log::<Row>(&path, 9).unwrap(), rows);
        std::fs::write(&path, "step,loss\n1,0.5\n2,x\n").unwrap();
        let e = format!("{:#}", read_log::<Row>(&path, 9).unwrap_err());
        assert!(e.contains("log.csv:3") && e.contains("bad row"), "{e}");
        std::fs::write(&path, "step,loss\n1,0.5,7\n").unwrap();
        let e = format!("{:#}", read_log::<Row>(&path, 9).unwrap_err());
        assert!(
            e.contains("log.csv:2") && e.contains("expected 2 columns, got 3"),
            "{e}"
        );
    }
}
