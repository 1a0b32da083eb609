//! Figures quoted in prose come from committed reports: every paragraph, list item and table
//! row of README.md, NOTES.md and assets/models/README.md that links a report (a `REPORT.md` or
//! `report.md`) may quote only figures (numbers with a decimal point) that the linked report
//! holds, so that a report regenerated with other results makes the prose that quotes it fail
//! here instead of going stale.

use std::path::{Path, PathBuf};

/// The report files a markdown line links, resolved against the folder of the file it is in.
fn linked_reports(line: &str, folder: &Path) -> Vec<PathBuf> {
    line.split("](")
        .skip(1)
        .filter_map(|rest| rest.split(')').next())
        .filter(|target| target.ends_with("REPORT.md") || target.ends_with("report.md"))
        .map(|target| folder.join(target))
        .collect()
}

/// The figures of a line: maximal runs of digits and one decimal point with digits on both
/// sides (2.34, 0.059, 85.0), outside link targets.
fn figures(line: &str) -> Vec<String> {
    let mut text = String::new();
    for (i, part) in line.split("](").enumerate() {
        let visible = if i == 0 {
            part
        } else {
            part.split_once(')').map_or("", |(_, after)| after)
        };
        text.push_str(visible);
        text.push(' ');
    }
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        if chars[i].is_ascii_digit() && (i == 0 || !chars[i - 1].is_ascii_alphanumeric()) {
            let start = i;
            while i < chars.len() && chars[i].is_ascii_digit() {
                i += 1;
            }
            if i + 1 < chars.len() && chars[i] == '.' && chars[i + 1].is_ascii_digit() {
                i += 1;
                while i < chars.len() && chars[i].is_ascii_digit() {
                    i += 1;
                }
                out.push(chars[start..i].iter().collect());
            }
        } else {
            i += 1;
        }
    }
    out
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

#[test]
fn figures_in_prose_appear_in_the_reports_they_cite() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut problems = Vec::new();
    let mut checked = 0;
    for file in ["README.md", "NOTES.md", "assets/models/README.md"] {
        let path = root.join(file);
        let text = std::fs::read_to_string(&path).unwrap();
        let folder = path.parent().unwrap();
        for (n, line) in units(&text) {
            let line = line.as_str();
            let reports = linked_reports(line, folder);
            if reports.is_empty() {
                continue;
            }
            let mut held = String::new();
            for report in &reports {
                match std::fs::read_to_string(report) {
                    Ok(t) => held.push_str(&t),
                    Err(e) => problems.push(format!("{file}:{}: {}: {e}", n, report.display())),
                }
            }
            for figure in figures(line) {
                checked += 1;
                if !held.contains(&figure) {
                    problems.push(format!(
                        "{file}:{}: {figure} is not in {}",
                        n,
                        reports
                            .iter()
                            .map(|r| r.display().to_string())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ));
                }
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert!(
        checked >= 5,
        "only {checked} quoted figures found: the links are missing"
    );
}

#[test]
fn figures_and_links_are_read_as_the_check_needs() {
    let line =
        "separation 2.34 against 0.99 ([report](screenshots/ablation/report.md)), 72.5% and v2.0x";
    assert_eq!(figures(line), ["2.34", "0.99", "72.5"]);
    let reports = linked_reports(line, Path::new("/r"));
    assert_eq!(
        reports,
        [PathBuf::from("/r/screenshots/ablation/report.md")]
    );
    assert!(linked_reports("[a](b.png) and [c](d.md)", Path::new("/")).is_empty());
    // A wrapped paragraph is one unit; list items, table rows and fenced lines stand alone.
    let text = "One 1.5\nand 2.5 [r](report.md)\n\n- item 3.5\n  wrapped\n- other 4.5\n| a 5.5 |\n| b 6.5 |\n```\nx 7.5\n```";
    let got: Vec<(usize, String)> = units(text);
    let lines: Vec<usize> = got.iter().map(|u| u.0).collect();
    assert_eq!(lines, [1, 4, 6, 7, 8, 9, 10, 11]);
    assert_eq!(got[0].1, "One 1.5 and 2.5 [r](report.md)");
    assert_eq!(got[1].1, "- item 3.5 wrapped");
}
