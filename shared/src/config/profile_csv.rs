//! A leader drive cycle as CSV text (scenarios.md section 5): `time_s,speed_mps`.
//!
//! Pure text in, points out: the loader (`platoon_files`) reads the file and names it in
//! errors; the text itself is what a run log records, so a run never depends on the
//! file still being there. Lines starting with `#` are comments (a shipped profile says
//! where it comes from).

use crate::predictor::ProfilePoint;

/// The header a profile starts with.
pub const HEADER: [&str; 2] = ["time_s", "speed_mps"];
/// Most rows of a profile (a day at 10 Hz is 864 000).
pub const MAX_ROWS: usize = 1_000_000;

/// Why a profile's text cannot be used, with the line and column (both from 1; the
/// column is the field's number, 0 when the whole line is at fault).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{}", self.display())]
pub struct ProfileCsvError {
    /// Line of the text.
    pub line: u64,
    /// Column (1 = time_s, 2 = speed_mps), 0 for the whole line.
    pub column: usize,
    /// What is wrong.
    pub message: String,
}

impl ProfileCsvError {
    fn display(&self) -> String {
        match self.column {
            0 => format!("line {}: {}", self.line, self.message),
            c => format!(
                "line {}, column {c} ({}): {}",
                self.line,
                HEADER[c - 1],
                self.message
            ),
        }
    }

    fn at(line: u64, column: usize, message: impl Into<String>) -> Self {
        Self {
            line,
            column,
            message: message.into(),
        }
    }
}

/// The points of a profile: the header, then at least one row `time,speed` of finite
/// numbers, time >= 0 and strictly increasing, speed >= 0. Ranges beyond that (the
/// longest run, the speed limit) are the config's to check.
pub fn parse(text: &str) -> Result<Vec<ProfilePoint>, ProfileCsvError> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(text.as_bytes());
    let mut points: Vec<ProfilePoint> = Vec::new();
    let mut header_seen = false;
    for record in reader.records() {
        let record = record.map_err(|e| {
            let line = e.position().map_or(0, csv::Position::line);
            ProfileCsvError::at(line, 0, format!("not CSV: {e}"))
        })?;
        let line = record.position().map_or(0, csv::Position::line);
        if record.iter().all(str::is_empty) {
            continue;
        }
        if !header_seen {
            if record.iter().ne(HEADER) {
                return Err(ProfileCsvError::at(
                    line,
                    0,
                    format!("the header must be `{}`", HEADER.join(",")),
                ));
            }
            header_seen = true;
            continue;
        }
        if record.len() != 2 {
            return Err(ProfileCsvError::at(
                line,
                0,
                format!("expected 2 fields, found {}", record.len()),
            ));
        }
        if points.len() == MAX_ROWS {
            return Err(ProfileCsvError::at(
                line,
                0,
                format!("more than {MAX_ROWS} rows"),
            ));
        }
        let point = ProfilePoint {
            time: number(&record[0], line, 1)?,
            speed: number(&record[1], line, 2)?,
        };
        if point.time < 0.0 {
            return Err(ProfileCsvError::at(line, 1, "must be >= 0"));
        }
        if point.speed < 0.0 {
            return Err(ProfileCsvError::at(line, 2, "must be >= 0"));
        }
        if let Some(previous) = points.last() {
            if point.time <= previous.time {
                return Err(ProfileCsvError::at(
                    line,
                    1,
                    format!(
                        "must be later than the previous row's {} (times strictly increase)",
                        previous.time
                    ),
                ));
            }
        }
        points.push(point);
    }
    if !header_seen {
        return Err(ProfileCsvError::at(
            1,
            0,
            format!("empty: expected the header `{}`", HEADER.join(",")),
        ));
    }
    if points.is_empty() {
        return Err(ProfileCsvError::at(1, 0, "no rows after the header"));
    }
    Ok(points)
}

/// A finite number, or the error naming its line and column.
fn number(field: &str, line: u64, column: usize) -> Result<f64, ProfileCsvError> {
    let shown: String = field.chars().take(40).collect();
    match field.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        _ => Err(ProfileCsvError::at(
            line,
            column,
            format!("expected a finite number, found `{shown}`"),
        )),
    }
}
