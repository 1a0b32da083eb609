//! Figures quoted in prose come from committed reports, and test-split figures from logged
//! reads.
//!
//! - Every paragraph, list item and table row of README.md, NOTES.md and
//!   assets/models/README.md that links a committed report (any linked `.md` or `.txt` file
//!   in the repository) may quote only figures that the report it cites for each figure holds:
//!   the first report linked after the figure in its sentence, else the last one before it. Figures are numbers with a decimal point
//!   (2.34), and integers given as a percentage or a time (49%, 107 ms, 3 s, 2.7x), so that a
//!   report regenerated with other results makes the prose that quotes it fail here instead
//!   of going stale.
//! - In NOTES.md and assets/models/README.md a unit that quotes a measured figure (two or
//!   more decimals, or a ratio such as 1.8x) must cite a report at all: the notes hold no
//!   measurement that no committed report holds.
//!   A loss curve's CSV may be cited too; a figure rounded from one of its values is held.
//! - Every committed report that evaluates a test split (a command line with `--split test`)
//!   is named in `assets/models/TEST_READS.md`, the ledger of test reads.

use std::path::{Path, PathBuf};

/// A link in a unit: its span (from `[` to `)`, byte offsets) and its target.
#[derive(Debug, Clone, PartialEq)]
struct Link {
    start: usize,
    end: usize,
    target: String,
}

/// A quoted figure: its span (byte offsets) and the number as written (no unit).
#[derive(Debug, Clone, PartialEq)]
struct Figure {
    start: usize,
    end: usize,
    number: String,
}

/// The links of a unit, in order.
fn links(unit: &str) -> Vec<Link> {
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(at) = unit[from..].find("](").map(|i| from + i) {
        let Some(close) = unit[at + 2..].find(')').map(|i| at + 2 + i) else {
            break;
        };
        let start = unit[..at].rfind('[').unwrap_or(at);
        out.push(Link {
            start,
            end: close + 1,
            target: unit[at + 2..close].to_string(),
        });
        from = close + 1;
    }
    out
}

/// Whether a link target is a report file in the repository (not a picture, not a web page).
fn is_report(target: &str) -> bool {
    !target.contains("://")
        && [".md", ".txt", ".csv"]
            .iter()
            .any(|ext| target.split('#').next().unwrap_or("").ends_with(ext))
}

/// The units that end a bare integer and make it a quoted figure: a percentage, a time or a
/// ratio.
const INTEGER_UNITS: [&str; 5] = ["%", " ms", " s", " min", "x"];

/// The figures of a unit, outside link targets and inline code: numbers with a decimal point, and integers
/// (thousands may be grouped with commas) followed by one of [`INTEGER_UNITS`].
fn figures(unit: &str) -> Vec<Figure> {
    let mut hidden: Vec<(usize, usize)> = links(unit)
        .iter()
        .map(|l| (l.end - 1 - l.target.len(), l.end))
        .collect();
    // Inline code names things (a crate's version, a flag's value); it quotes no result.
    let ticks: Vec<usize> = unit.match_indices('`').map(|(i, _)| i).collect();
    hidden.extend(ticks.chunks_exact(2).map(|pair| (pair[0], pair[1] + 1)));
    let bytes = unit.as_bytes();
    let digit = |i: usize| i < bytes.len() && bytes[i].is_ascii_digit();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let starts =
            digit(i) && (i == 0 || !(bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'.'));
        if !starts || hidden.iter().any(|&(a, b)| (a..b).contains(&i)) {
            i += 1;
            continue;
        }
        let start = i;
        while digit(i)
            || (i < bytes.len()
                && bytes[i] == b','
                && digit(i + 1)
                && digit(i + 2)
                && digit(i + 3)
                && !digit(i + 4))
        {
            i += 1;
        }
        let decimal = i + 1 < bytes.len() && bytes[i] == b'.' && digit(i + 1);
        if decimal {
            i += 1;
            while digit(i) {
                i += 1;
            }
        }
        let rest = &unit[i..];
        let unit_follows = INTEGER_UNITS.iter().any(|u| {
            rest.strip_prefix(u)
                .is_some_and(|after| !after.starts_with(|c: char| c.is_ascii_alphanumeric()))
        });
        if decimal || unit_follows {
            out.push(Figure {
                start,
                end: i,
                number: unit[start..i].to_string(),
            });
        }
    }
    out
}

/// The link that cites a figure: the first link after it in the same sentence, else the last
/// link before it, else the first after it.
fn citing<'a>(unit: &str, figure: &Figure, links: &'a [Link]) -> Option<&'a Link> {
    let same_sentence = |l: &&Link| {
        let between = &unit[figure.end..l.start];
        !between.contains(". ") && !between.contains(';')
    };
    links
        .iter()
        .filter(|l| l.start >= figure.end)
        .find(same_sentence)
        .or_else(|| links.iter().rev().find(|l| l.end <= figure.start))
        .or_else(|| links.iter().find(|l| l.start >= figure.end))
}

/// Whether a figure reads as a measurement rather than a setting: two or more decimals
/// (0.394, 22.05), or a ratio with a decimal (1.78x). Settings such as "0.3 s" or "window
/// 1.5" may stand in the notes without a report.
fn looks_measured(unit: &str, figure: &Figure) -> bool {
    let decimals = figure.number.split_once('.').map_or(0, |(_, d)| d.len());
    decimals >= 2 || (decimals == 1 && unit[figure.end..].starts_with('x'))
}

/// Whether `text` holds `number` as a whole number: not as part of a longer one (0.33 is not
/// in 10.331, 49 is not in 49.5).
fn holds(text: &str, number: &str) -> bool {
    let bytes = text.as_bytes();
    text.match_indices(number).any(|(at, _)| {
        let end = at + number.len();
        let before_ok = at == 0 || !(bytes[at - 1].is_ascii_digit() || bytes[at - 1] == b'.');
        let after_ok = end >= bytes.len()
            || !(bytes[end].is_ascii_digit()
                || (matches!(bytes[end], b'.' | b',')
                    && end + 1 < bytes.len()
                    && bytes[end + 1].is_ascii_digit()));
        before_ok && after_ok
    })
}

/// Whether a data table (CSV) holds a value that rounds to `number` at its decimals: prose
/// quotes a loss curve's 0.17044339 as 0.170.
fn rounds_to(table: &str, number: &str) -> bool {
    let decimals = number.split_once('.').map_or(0, |(_, d)| d.len());
    table
        .split([',', '\n'])
        .filter_map(|cell| cell.trim().parse::<f64>().ok())
        .any(|v| format!("{v:.decimals$}") == number)
}

/// Whether a line starts a list item (`- `, `* ` or `1. `).
fn starts_item(line: &str) -> bool {
    let t = line.trim_start();
    t.starts_with("- ")
        || t.starts_with("* ")
        || t.split_once(". ")
            .is_some_and(|(n, _)| !n.is_empty() && n.chars().all(|c| c.is_ascii_digit()))
}

/// The units the check reads, with the number of their first line: each paragraph and each
/// list item (its lines joined, since a sentence that cites a report may wrap), and each table
/// row and each line of a fenced block on its own.
fn units(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut current: Option<(usize, String)> = None;
    let mut fenced = false;
    for (n, line) in text.lines().enumerate() {
        let t = line.trim_start();
        let fence = t.starts_with("```");
        if fence {
            fenced = !fenced;
        }
        let alone = fenced || fence || t.starts_with('|');
        if t.is_empty() || alone || starts_item(line) {
            out.extend(current.take());
        }
        if t.is_empty() {
            continue;
        }
        if alone {
            out.push((n + 1, line.to_string()));
            continue;
        }
        match &mut current {
            Some((_, joined)) => {
                joined.push(' ');
                joined.push_str(t);
            }
            None => current = Some((n + 1, line.to_string())),
        }
    }
    out.extend(current);
    out
}

/// The problems of one prose file: figures not in the report cited nearest them, and (where
/// `every_figure_cited`) figures in a unit that cites no report. Returns the problems and the
/// number of figures checked against a report.
fn check_prose(
    file: &str,
    text: &str,
    folder: &Path,
    every_figure_cited: bool,
) -> (Vec<String>, usize) {
    let mut problems = Vec::new();
    let mut checked = 0;
    // Each cited report is read once, however many figures cite it.
    let mut read: std::collections::HashMap<PathBuf, Result<String, String>> = Default::default();
    for (n, unit) in units(text) {
        let reports: Vec<Link> = links(&unit)
            .into_iter()
            .filter(|l| is_report(&l.target))
            .collect();
        for figure in figures(&unit) {
            let Some(link) = citing(&unit, &figure, &reports) else {
                if every_figure_cited && looks_measured(&unit, &figure) {
                    problems.push(format!(
                        "{file}:{n}: {} cites no committed report",
                        figure.number
                    ));
                }
                continue;
            };
            let path: PathBuf = folder.join(link.target.split('#').next().unwrap_or(""));
            checked += 1;
            let held = read
                .entry(path.clone())
                .or_insert_with(|| std::fs::read_to_string(&path).map_err(|e| e.to_string()));
            match held {
                Ok(report) if holds(report, &figure.number) => {}
                Ok(table) if link.target.ends_with(".csv") && rounds_to(table, &figure.number) => {}
                Ok(_) => problems.push(format!(
                    "{file}:{n}: {} is not in {}, the report cited for it",
                    figure.number, link.target
                )),
                Err(e) => problems.push(format!("{file}:{n}: {}: {e}", path.display())),
            }
        }
    }
    (problems, checked)
}

/// The committed report files (`.md`, `.txt`) under a folder.
fn report_files(folder: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(folder) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            report_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "md" || e == "txt") {
            out.push(path);
        }
    }
}

#[test]
fn figures_in_prose_appear_in_the_reports_they_cite() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut problems = Vec::new();
    let mut checked = 0;
    for (file, every_figure_cited) in [
        ("README.md", false),
        ("NOTES.md", true),
        ("assets/models/README.md", true),
    ] {
        let path = root.join(file);
        let text = std::fs::read_to_string(&path).unwrap();
        let (found, count) = check_prose(file, &text, path.parent().unwrap(), every_figure_cited);
        problems.extend(found);
        checked += count;
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert!(
        checked >= 5,
        "only {checked} quoted figures found: the links are missing"
    );
}

#[test]
fn every_report_that_reads_a_test_split_is_in_the_ledger() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let ledger_path = root.join("assets/models/TEST_READS.md");
    let ledger = std::fs::read_to_string(&ledger_path).unwrap();
    let mut reports = Vec::new();
    report_files(&root.join("assets"), &mut reports);
    report_files(&root.join("screenshots"), &mut reports);
    let mut missing = Vec::new();
    let mut readers = 0;
    for report in reports.iter().filter(|r| **r != ledger_path) {
        let text = std::fs::read_to_string(report).unwrap();
        if !text.lines().any(|l| l.contains("--split test")) {
            continue;
        }
        readers += 1;
        let name = report
            .strip_prefix(root)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        if !ledger.contains(&name) {
            missing.push(name);
        }
    }
    assert!(
        missing.is_empty(),
        "reports that read a test split but are not in assets/models/TEST_READS.md: {}",
        missing.join(", ")
    );
    assert!(
        readers >= 3,
        "only {readers} reports read a test split: the scan misses them"
    );
}

#[test]
fn figures_and_links_are_read_as_the_check_needs() {
    let line = "separation 2.34 against 0.99 ([report](screenshots/ablation/report.md)), 72.5% and v2.0x, 49% in 107 ms, 12,000 ms, 4 s, 3x, 2 cores, 16 windows";
    let numbers: Vec<String> = figures(line).into_iter().map(|f| f.number).collect();
    assert_eq!(
        numbers,
        ["2.34", "0.99", "72.5", "49", "107", "12,000", "4", "3"]
    );
    let found = links(line);
    assert_eq!(found.len(), 1);
    assert_eq!(found[0].target, "screenshots/ablation/report.md");
    assert!(is_report(&found[0].target));
    assert!(!is_report("picture.png"));
    assert!(!is_report("https://example.org/a.md"));
    // A figure inside a link target or inline code is not quoted prose.
    assert!(figures("[r](v2/dev_4000_steps.md)").is_empty());
    assert!(figures("`--guidance 2.5` in `faer 0.24`").is_empty());
    // Whole numbers only.
    assert!(holds("ratio 0.33, and 49%", "0.33"));
    assert!(!holds("ratio 10.331", "0.33"));
    assert!(!holds("recognised 49.5%", "49"));
    assert!(holds("recognised 49%", "49"));
    // A wrapped paragraph is one unit; list items, table rows and fenced lines stand alone.
    let text = "One 1.5\nand 2.5 [r](report.md)\n\n- item 3.5\n  wrapped\n- other 4.5\n| a 5.5 |\n| b 6.5 |\n```\nx 7.5\n```";
    let got: Vec<(usize, String)> = units(text);
    let lines: Vec<usize> = got.iter().map(|u| u.0).collect();
    assert_eq!(lines, [1, 4, 6, 7, 8, 9, 10, 11]);
    assert_eq!(got[0].1, "One 1.5 and 2.5 [r](report.md)");
    assert_eq!(got[1].1, "- item 3.5 wrapped");
}

#[test]
fn the_check_fails_on_a_figure_cited_to_the_wrong_report_or_held_by_none() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("a.md"), "recognised 61.7% in 498.8 s\n").unwrap();
    std::fs::write(dir.path().join("b.md"), "FGD 738.52, 42% of peak\n").unwrap();
    let right = "61.7% ([a](a.md)); FGD 738.52 and 42% ([b](b.md)).";
    let (problems, checked) = check_prose("P.md", right, dir.path(), true);
    assert!(problems.is_empty(), "{problems:?}");
    assert_eq!(checked, 3);
    // 61.7 moved next to the other report's link.
    let moved = "FGD 738.52 ([b](b.md)) and 61.7% ([a](b.md)).";
    let (problems, _) = check_prose("P.md", moved, dir.path(), true);
    assert_eq!(problems.len(), 1, "{problems:?}");
    assert!(problems[0].contains("61.7 is not in b.md"), "{problems:?}");
    // An integer percentage that the cited report does not hold.
    let (problems, _) = check_prose("P.md", "43% of peak ([b](b.md))", dir.path(), true);
    assert_eq!(problems.len(), 1, "{problems:?}");
    assert!(problems[0].contains("43 is not in b.md"));
    // A figure in notes that cite nothing, where every figure must be cited.
    let (problems, _) = check_prose("P.md", "about 1.78x faster", dir.path(), true);
    assert!(
        problems[0].contains("1.78 cites no committed report"),
        "{problems:?}"
    );
    let (problems, _) = check_prose("P.md", "about 1.78x faster", dir.path(), false);
    assert!(problems.is_empty());
}
