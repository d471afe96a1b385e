//! Writes a finished simulation into its output folder: `trace.csv`, `summary.json`, figures.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use super::figures::{FigureError, draw_figures};
use super::run::Simulation;
use super::summary::Summary;

/// The header of `trace.csv`, one column a value.
pub const TRACE_HEADER: [&str; 21] = [
    "t", "q1", "q2", "q3", "q4", "q5", "q6", "qdot1", "qdot2", "qdot3", "qdot4", "qdot5", "qdot6", "x", "y",
    "z", "x_d", "y_d", "z_d", "e_p_norm", "e_o_norm",
];

/// Writing the output folder failed.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A file or the folder could not be written.
    #[error("writing {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Cause.
        source: io::Error,
    },
    /// `trace.csv` could not be written.
    #[error("writing {path}: {source}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// Cause.
        source: csv::Error,
    },
    /// A figure could not be drawn.
    #[error(transparent)]
    Figure(#[from] FigureError),
}

/// Writes everything into `dir` (created if missing) and returns the summary.
pub fn write_outputs(sim: &Simulation, dir: &Path) -> Result<Summary, OutputError> {
    let io_error = |path: &Path| {
        let path = path.to_path_buf();
        move |source| OutputError::Io { path, source }
    };
    fs::create_dir_all(dir).map_err(io_error(dir))?;
    write_trace(sim, &dir.join("trace.csv"))?;
    let summary = Summary { clearance: sim.clearance.clone(), ..Summary::of(&sim.view()) };
    let summary_path = dir.join("summary.json");
    let mut text = serde_json::to_string_pretty(&summary)
        .map_err(|e| OutputError::Io { path: summary_path.clone(), source: e.into() })?;
    text.push('\n');
    fs::write(&summary_path, text).map_err(io_error(&summary_path))?;
    draw_figures(&sim.view(), dir)?;
    Ok(summary)
}

fn write_trace(sim: &Simulation, path: &Path) -> Result<(), OutputError> {
    let csv_error = |source| OutputError::Csv { path: path.to_path_buf(), source };
    let mut writer = csv::Writer::from_path(path).map_err(csv_error)?;
    writer.write_record(TRACE_HEADER).map_err(csv_error)?;
    let mut record = csv::StringRecord::with_capacity(TRACE_HEADER.len() * 24, TRACE_HEADER.len());
    // Shortest text that reads back to the same double.
    let mut number = ryu::Buffer::new();
    for row in &sim.trace {
        record.clear();
        let values = std::iter::once(row.t)
            .chain(row.q.iter().copied())
            .chain(row.qdot.iter().copied())
            .chain(row.actual.iter().copied())
            .chain(row.desired.iter().copied())
            .chain([row.position_error, row.orientation_error]);
        for v in values {
            record.push_field(number.format(v));
        }
        writer.write_record(&record).map_err(csv_error)?;
    }
    writer.flush().map_err(|e| OutputError::Io { path: path.to_path_buf(), source: e })
}
