//! `log.jsonl`: one JSON object per logged step.

use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::{Error, Result};

/// One line of the log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogEntry {
    /// Optimiser steps completed.
    pub step: u64,
    /// Training loss of this step's batch.
    pub loss: f64,
    pub lr: f64,
    /// Training throughput since the previous line (wall clock).
    pub samples_per_s: f64,
    /// Validation loss, on the steps where it was computed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub valid_loss: Option<f64>,
}

/// Reads a log; the error names the line that is not an entry.
pub fn read(path: &Path) -> Result<Vec<LogEntry>> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| serde_json::from_str(l).map_err(|e| Error::run(path, format!("line {}: {e}", i + 1))))
        .collect()
}

/// Replaces the log with `entries`, atomically.
pub fn write(path: &Path, entries: &[LogEntry]) -> Result<()> {
    let mut text = String::new();
    for e in entries {
        text.push_str(&serde_json::to_string(e).expect("an entry serialises"));
        text.push('\n');
    }
    Ok(fileio::write_atomic(path, text.as_bytes())?)
}
