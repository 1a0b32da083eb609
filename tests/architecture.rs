//! ARCHITECTURE.md names every top-level module of the engine and the application, and names
//! no module that does not exist; no engine function returns a `String` as its error.

use std::collections::BTreeSet;
use std::path::Path;

/// The top-level modules of a crate: `pub mod` and `mod` lines of its `lib.rs`.
fn modules(lib: &Path) -> BTreeSet<String> {
    std::fs::read_to_string(lib)
        .unwrap()
        .lines()
        .filter_map(|l| {
            let l = l.trim();
            l.strip_prefix("pub mod ")
                .or_else(|| l.strip_prefix("mod "))
                .map(|m| m.trim_end_matches(';').to_string())
        })
        .collect()
}

/// The names in the first column of the table under `heading` (a `## ` heading).
fn table(text: &str, heading: &str) -> BTreeSet<String> {
    let start = text.find(heading).unwrap_or_else(|| panic!("no {heading}"));
    let section = &text[start + heading.len()..];
    let section = &section[..section.find("\n## ").unwrap_or(section.len())];
    section
        .lines()
        .filter(|l| l.starts_with("| `"))
        .flat_map(|l| {
            let first = l.split('|').nth(1).unwrap_or("");
            first
                .split(',')
                .map(|n| n.trim().trim_matches('`').to_string())
                .collect::<Vec<_>>()
        })
        .collect()
}

#[test]
fn the_architecture_names_exactly_the_modules_that_exist() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("ARCHITECTURE.md")).unwrap();
    let engine = modules(&root.join("engine/src/lib.rs"));
    assert!(
        engine.contains("diffusion") && engine.len() > 10,
        "{engine:?}"
    );
    assert_eq!(table(&text, "## Engine"), engine);
    let app = modules(&root.join("app/src/lib.rs"));
    assert_eq!(table(&text, "## Application"), app);
    // Sub-modules the text names as `module::file` exist as files.
    for (module, file) in [
        ("diffusion", "fast"),
        ("diffusion", "config"),
        ("diffusion", "input"),
        ("robot", "export"),
        ("pipeline", "bundle"),
        ("motion", "gesture"),
    ] {
        assert!(
            text.contains(&format!("`{module}::{file}`")) || text.contains(&format!("`{file}`"))
        );
        assert!(
            root.join(format!("engine/src/{module}/{file}.rs")).exists(),
            "{module}/{file}.rs"
        );
    }
}

/// The `-> Result<T, String>` returns of a source text, outside its test module: each as
/// (line, text). A `String` as an inner type argument (`Result<HashMap<String, String>, E>`)
/// is no error type and is not counted.
fn string_error_returns(text: &str) -> Vec<(usize, String)> {
    let production = ["#[cfg(test)]", "#[cfg(all(test"]
        .iter()
        .filter_map(|marker| text.find(marker))
        .min()
        .map_or(text, |at| &text[..at]);
    production
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim_start().starts_with("//"))
        .filter(|(_, l)| {
            l.match_indices("Result<").any(|(at, _)| {
                // The error type is the last argument at the first nesting level.
                let mut depth = 0usize;
                let mut last_argument = String::new();
                for c in l[at + "Result<".len()..].chars() {
                    match c {
                        '<' => depth += 1,
                        '>' if depth == 0 => break,
                        '>' => depth -= 1,
                        ',' if depth == 0 => last_argument.clear(),
                        _ => last_argument.push(c),
                    }
                }
                last_argument.trim() == "String"
            })
        })
        .map(|(i, l)| (i + 1, l.trim().to_string()))
        .collect()
}

#[test]
fn no_engine_function_returns_a_string_error() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("engine/src");
    let mut found = Vec::new();
    let mut stack = vec![root];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                let text = std::fs::read_to_string(&path).unwrap();
                for (line, code) in string_error_returns(&text) {
                    found.push(format!("{}:{line}: {code}", path.display()));
                }
            }
        }
    }
    assert!(
        found.is_empty(),
        "engine functions return String errors (give them their module's error type):\n{}",
        found.join("\n")
    );
}

#[test]
fn the_string_error_check_tells_error_types_from_inner_arguments() {
    let text = "fn a() -> Result<Vec<u8>, String> {}\n\
                fn b() -> Result<HashMap<String, String>, DiffusionError> {}\n\
                // fn c() -> Result<(), String>\n\
                fn d() -> Result<(), std::io::Error> {}\n\
                #[cfg(all(test, unix))]\nmod tests { fn e() -> Result<(), String> {} }\n";
    let found: Vec<usize> = string_error_returns(text).iter().map(|f| f.0).collect();
    assert_eq!(found, [1]);
}
