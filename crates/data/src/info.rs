//! ZeroEGGS `info.csv`: which takes are in the validation split (PEERS.md §C.1).
//!
//! The file has one row per BVH (134 rows: 67 takes and their mirrors) with, among others, the columns
//! `audio_filename` (`001_Neutral_0.wav`), `anim_bvh` (`001_Neutral_0.bvh`, `001_Neutral_0_mirror.bvh`)
//! and `validation` (`TRUE`/`FALSE`). Rows are keyed by the `anim_bvh` stem, which is the take name
//! without its speed suffix (`_x_1_0`).

use crate::error::{io_at, Error, Result};
use std::collections::HashMap;
use std::path::Path;

/// Validation flags by take base name (`001_Neutral_0_mirror`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ValidationFlags {
    flags: HashMap<String, bool>,
}

impl ValidationFlags {
    /// Reads `info.csv` (comma-separated, a header row naming `anim_bvh` and `validation`).
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(io_at(path))?;
        Self::parse(&text, path)
    }

    /// Parses the text of an `info.csv`; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let err = |line: usize, message: String| Error::Csv { path: path.into(), line, message };
        let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
        let (_, header) = lines.next().ok_or_else(|| err(1, "the file is empty".into()))?;
        let columns: Vec<&str> = header.trim_start_matches('\u{feff}').split(',').map(str::trim).collect();
        let column = |name: &str| {
            columns.iter().position(|c| c.eq_ignore_ascii_case(name)).ok_or_else(|| {
                err(1, format!("no '{name}' column in the header (found: {})", columns.join(", ")))
            })
        };
        let (bvh_col, flag_col) = (column("anim_bvh")?, column("validation")?);
        let mut flags = HashMap::new();
        for (i, line) in lines {
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            let field = |c: usize, name: &str| {
                fields.get(c).copied().ok_or_else(|| {
                    err(i + 1, format!("{} fields, the '{name}' column is number {}", fields.len(), c + 1))
                })
            };
            let bvh = field(bvh_col, "anim_bvh")?;
            let flag = parse_flag(field(flag_col, "validation")?).ok_or_else(|| {
                err(i + 1, format!("validation '{}' is not TRUE or FALSE", fields[flag_col]))
            })?;
            let stem = bvh.strip_suffix(".bvh").unwrap_or(bvh);
            flags.insert(stem.to_string(), flag);
        }
        Ok(Self { flags })
    }

    /// The flag of a take base name, `None` when the file has no row for it.
    pub fn is_validation(&self, base: &str) -> Option<bool> {
        self.flags.get(base).copied()
    }

    pub fn len(&self) -> usize {
        self.flags.len()
    }

    pub fn is_empty(&self) -> bool {
        self.flags.is_empty()
    }
}

fn parse_flag(s: &str) -> Option<bool> {
    match s.to_ascii_lowercase().as_str() {
        "true" | "1" | "yes" => Some(true),
        "false" | "0" | "no" => Some(false),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
    fn reads_the_zeroeggs_info_csv() {
        let Some(path) = fileio::fixture("zeggs/zeggs_info.csv") else { return };
        let flags = ValidationFlags::read(&path).unwrap();
        assert_eq!(flags.len(), 134);
        assert_eq!(flags.is_validation("005_Neutral_4"), Some(true));
        assert_eq!(flags.is_validation("005_Neutral_4_mirror"), Some(true));
        assert_eq!(flags.is_validation("001_Neutral_0_mirror"), Some(false));
        assert_eq!(flags.is_validation("029_Angry_3"), Some(true));
        assert_eq!(flags.is_validation("999_Nothing_0"), None);
    }

    #[test]
    fn bad_rows_name_the_line() {
        let path = Path::new("info.csv");
        let err = ValidationFlags::parse("anim_bvh,validation\na.bvh,TRUE\nb.bvh,maybe\n", path).unwrap_err();
        assert_eq!(err.to_string(), "info.csv:3: validation 'maybe' is not TRUE or FALSE");
        let err = ValidationFlags::parse("name,validation\n", path).unwrap_err().to_string();
        assert!(err.contains("info.csv:1: no 'anim_bvh' column"), "{err}");
        let err = ValidationFlags::parse("validation,anim_bvh\nTRUE\n", path).unwrap_err().to_string();
        assert!(err.starts_with("info.csv:2: 1 fields"), "{err}");
    }

    proptest::proptest! {
        #[test]
        fn any_text_parses_or_fails_without_panicking(text in "(anim_bvh,validation\n)?[a-zA-Z0-9_.,\n ]{0,200}") {
            let _ = ValidationFlags::parse(&text, Path::new("info.csv"));
        }
    }
}
