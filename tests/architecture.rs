//! ARCHITECTURE.md names every top-level module of the engine and the application, and names
//! no module that does not exist.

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
