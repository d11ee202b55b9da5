//! OpenSim's storage files (`.sto`, `.mot`): a header ending in `endheader`, then a
//! whitespace-separated table whose first column is `time`.
//!
//! The header's `inDegrees=yes` (or the SIMM motion header of older `.mot` files, which are
//! in degrees unless they say `inDegrees=no`) is reported in [`Storage::in_degrees`]; the
//! values are returned as written. Writing produces the layout OpenSim writes: the name line,
//! `version=1`, `nRows`, `nColumns`, `inDegrees`, `endheader`, tab-separated columns.

use std::path::Path;

use crate::error::{OsimError, Result};

/// Largest storage file read (bytes).
pub const MAX_STORAGE_BYTES: usize = 256 << 20;
/// Largest number of rows.
pub const MAX_ROWS: usize = 1_000_000;
/// Largest number of columns.
pub const MAX_COLUMNS: usize = 10_000;
/// Largest number of values (rows times columns): 160 MB of numbers.
pub const MAX_VALUES: usize = 20_000_000;

/// A table of values over time.
#[derive(Debug, Clone, PartialEq)]
pub struct Storage {
    /// The first header line (the table's name).
    pub name: String,
    /// Column labels after `time`.
    pub labels: Vec<String>,
    /// Time of each row (s), non-decreasing.
    pub times: Vec<f64>,
    /// Row-major values, `times.len() x labels.len()`.
    pub values: Vec<f64>,
    /// Whether angles are in degrees.
    pub in_degrees: bool,
}

impl Storage {
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.times.len()
    }

    /// Index of a column label.
    pub fn column(&self, label: &str) -> Option<usize> {
        self.labels.iter().position(|l| l == label)
    }

    /// Value of column `c` in row `r`.
    pub fn value(&self, r: usize, c: usize) -> f64 {
        self.values[r * self.labels.len() + c]
    }

    /// Column `c` over all rows.
    pub fn column_values(&self, c: usize) -> Vec<f64> {
        (0..self.rows()).map(|r| self.value(r, c)).collect()
    }

    /// Parses the text of a storage file.
    ///
    /// Errors: no `endheader`, no `time` column, a row of the wrong length, a value that is
    /// not a finite number, times that decrease, or more than [`MAX_ROWS`] rows or
    /// [`MAX_COLUMNS`] columns.
    pub fn parse(text: &str) -> Result<Storage> {
        let bad = |m: String| OsimError::Storage(m);
        let mut lines = text.lines();
        let mut name = String::new();
        let mut in_degrees = None;
        let mut simm_motion = false;
        let mut found_end = false;
        for (i, line) in lines.by_ref().enumerate() {
            let l = line.trim();
            if i == 0 {
                name = l.to_owned();
            }
            if l.eq_ignore_ascii_case("endheader") {
                found_end = true;
                break;
            }
            if let Some(v) = l.strip_prefix("inDegrees=") {
                in_degrees = Some(v.trim().eq_ignore_ascii_case("yes"));
            }
            if l.starts_with("# SIMM Motion File Header") {
                simm_motion = true;
            }
            if i > 10_000 {
                return Err(bad("no endheader in the first 10000 lines".into()));
            }
        }
        if !found_end {
            return Err(bad("no endheader line".into()));
        }
        let header = lines
            .by_ref()
            .find(|l| !l.trim().is_empty())
            .ok_or_else(|| bad("no column labels after endheader".into()))?;
        let mut labels: Vec<String> = header.split_whitespace().map(str::to_owned).collect();
        if labels.first().map(String::as_str) != Some("time") {
            return Err(bad(format!(
                "the first column is {:?}, not time",
                labels.first()
            )));
        }
        labels.remove(0);
        if labels.len() > MAX_COLUMNS {
            return Err(bad(format!(
                "{} columns, more than {MAX_COLUMNS}",
                labels.len()
            )));
        }
        let nc = labels.len();
        let mut times = Vec::new();
        let mut values = Vec::new();
        for (r, line) in lines.enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            if times.len() >= MAX_ROWS {
                return Err(bad(format!("more than {MAX_ROWS} rows")));
            }
            if values.len() + nc > MAX_VALUES {
                return Err(bad(format!("more than {MAX_VALUES} values")));
            }
            let mut count = 0;
            for (k, tok) in line.split_whitespace().enumerate() {
                let v: f64 = tok
                    .parse()
                    .ok()
                    .filter(|v: &f64| v.is_finite())
                    .ok_or_else(|| bad(format!("row {} has the value {tok:?}", r + 1)))?;
                if k == 0 {
                    times.push(v);
                } else if k <= nc {
                    values.push(v);
                }
                count += 1;
            }
            if count != nc + 1 {
                return Err(bad(format!(
                    "row {} has {count} values, not {}",
                    r + 1,
                    nc + 1
                )));
            }
        }
        if times.windows(2).any(|w| w[1] < w[0]) {
            return Err(bad("times decrease".into()));
        }
        Ok(Storage {
            name,
            labels,
            times,
            values,
            in_degrees: in_degrees.unwrap_or(simm_motion),
        })
    }

    /// Reads a storage file.
    pub fn load(path: &Path) -> Result<Storage> {
        Storage::parse(&crate::read_text(path, MAX_STORAGE_BYTES)?)
    }

    /// The file's text, in OpenSim's layout, values with 17 significant digits.
    pub fn to_text(&self) -> String {
        let mut s = String::with_capacity(64 + self.values.len() * 24);
        s.push_str(&self.name);
        s.push_str("\nversion=1\n");
        s.push_str(&format!(
            "nRows={}\nnColumns={}\n",
            self.rows(),
            self.labels.len() + 1
        ));
        s.push_str(if self.in_degrees {
            "inDegrees=yes\n"
        } else {
            "inDegrees=no\n"
        });
        s.push_str("endheader\ntime");
        for l in &self.labels {
            s.push('\t');
            s.push_str(l);
        }
        s.push('\n');
        let nc = self.labels.len();
        for (r, t) in self.times.iter().enumerate() {
            s.push_str(&format!("{t:.17e}"));
            for c in 0..nc {
                s.push_str(&format!("\t{:.17e}", self.values[r * nc + c]));
            }
            s.push('\n');
        }
        s
    }
}
