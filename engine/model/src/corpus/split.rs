//! Train, development and test splits of a corpus, in BEAT's `train_test_split.csv` layout
//! (`id,type` rows, type `train`, `val` or `test`), which the packer carries into the packed
//! file clip by clip.

use super::CorpusError;
use std::collections::HashMap;
use std::path::Path;

/// The split a clip belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub enum Split {
    /// Models and recognisers learn from it.
    #[default]
    Train,
    /// Tuning (sampling defaults, guidance, filters) and validation losses use it.
    Dev,
    /// Final reports only.
    Test,
}

impl Split {
    /// All splits, in order.
    pub const ALL: [Split; 3] = [Split::Train, Split::Dev, Split::Test];

    /// The name in reports and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Dev => "dev",
            Split::Test => "test",
        }
    }

    /// The `type` BEAT's split file writes (`val` for development).
    pub fn beat_type(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Dev => "val",
            Split::Test => "test",
        }
    }

    /// A split from its name or BEAT type.
    pub fn parse(text: &str) -> Option<Split> {
        match text.trim() {
            "train" => Some(Split::Train),
            "dev" | "val" => Some(Split::Dev),
            "test" => Some(Split::Test),
            _ => None,
        }
    }
}

impl std::fmt::Display for Split {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The file name of a corpus's split table.
pub const SPLIT_FILE: &str = "train_test_split.csv";

/// The split table text of `(stem, split)` rows.
pub fn format_split_table(rows: &[(String, Split)]) -> String {
    let mut out = String::from("id,type\n");
    for (stem, split) in rows {
        out.push_str(&format!("{stem},{}\n", split.beat_type()));
    }
    out
}

/// Reads the split table of a corpus folder: `None` when it has none; a malformed row is an
/// error naming the file and line.
pub fn read_split_table(dir: &Path) -> Result<Option<HashMap<String, Split>>, CorpusError> {
    let path = dir.join(SPLIT_FILE);
    if !path.exists() {
        return Ok(None);
    }
    let text =
        std::fs::read_to_string(&path).map_err(|e| CorpusError::layout(&path, e.to_string()))?;
    parse_split_table(&text, &path).map(Some)
}

fn parse_split_table(text: &str, path: &Path) -> Result<HashMap<String, Split>, CorpusError> {
    let mut table = HashMap::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || (i == 0 && line.starts_with("id")) {
            continue;
        }
        let bad = |m: String| CorpusError::layout(path, format!("line {}: {m}", i + 1));
        let (stem, kind) = line
            .split_once(',')
            .ok_or_else(|| bad(format!("expected `id,type`, found {line:?}")))?;
        let split = Split::parse(kind)
            .ok_or_else(|| bad(format!("type {:?} is not train, val or test", kind.trim())))?;
        if table.insert(stem.trim().to_string(), split).is_some() {
            return Err(bad(format!("clip {} is listed twice", stem.trim())));
        }
    }
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_tables_round_trip_and_bad_rows_name_their_line() {
        let rows = vec![
            ("1_wayne_0_1_1".to_string(), Split::Train),
            ("8_miranda_0_2_2".to_string(), Split::Dev),
            ("9_kieks_0_3_3".to_string(), Split::Test),
        ];
        let text = format_split_table(&rows);
        assert!(text.contains("8_miranda_0_2_2,val\n"), "{text}");
        let path = Path::new("c/train_test_split.csv");
        let table = parse_split_table(&text, path).unwrap();
        for (stem, split) in &rows {
            assert_eq!(table[stem], *split);
        }
        let err = parse_split_table("id,type\na,train\nb,holdout\n", path).unwrap_err();
        assert!(
            err.to_string().contains("line 3") && err.to_string().contains("holdout"),
            "{err}"
        );
        let err = parse_split_table("id,type\na,train\na,test\n", path).unwrap_err();
        assert!(err.to_string().contains("listed twice"), "{err}");
        let err = parse_split_table("id,type\nno comma\n", path).unwrap_err();
        assert!(err.to_string().contains("line 2"), "{err}");
    }
}
