//! ARCHITECTURE.md names every top-level module of the engine and the application, and names
//! no module that does not exist; its tier table is the engine's crate graph, and its
//! may-import column is what each module imports and what its crate may; no engine function
//! returns a `String` as its error.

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

/// One tier crate of the engine (`engine/<tier>/`): its package, its modules and the tiers it
/// may import (its Cargo.toml's `rgvlmd-*` dependencies).
#[derive(Debug)]
struct Tier {
    package: String,
    lib: String,
    dir: std::path::PathBuf,
    modules: BTreeSet<String>,
    deps: BTreeSet<String>,
}

/// The engine's tier crates, read from their Cargo.toml files and `lib.rs`.
fn tiers(root: &Path) -> Vec<Tier> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(root.join("engine")).unwrap() {
        let dir = entry.unwrap().path();
        let Ok(manifest) = std::fs::read_to_string(dir.join("Cargo.toml")) else {
            continue;
        };
        let value = |key: &str| {
            manifest
                .lines()
                .find_map(|l| l.strip_prefix(&format!("{key} = \"")))
                .map(|v| v.trim_end_matches('"').to_string())
                .unwrap_or_else(|| panic!("{}: no {key}", dir.display()))
        };
        let dependencies = manifest
            .split("[dependencies]")
            .nth(1)
            .map_or("", |d| d.split("\n[").next().unwrap_or(""));
        let deps = dependencies
            .lines()
            .filter_map(|l| l.split('.').next())
            .filter(|d| d.starts_with("rgvlmd-"))
            .map(str::to_string)
            .collect();
        out.push(Tier {
            package: value("name"),
            lib: value("name").replacen("rgvlmd-", "engine_", 1),
            modules: modules(&dir.join("src/lib.rs")),
            dir,
            deps,
        });
    }
    out.sort_by(|a, b| a.package.cmp(&b.package));
    out
}

/// The rows of the table under `heading`: first column (its names) to the set in column
/// `column` (names before any parenthesis; `-` for none).
fn column(text: &str, heading: &str, column: usize) -> Vec<(BTreeSet<String>, BTreeSet<String>)> {
    let start = text.find(heading).unwrap_or_else(|| panic!("no {heading}"));
    let section = &text[start + heading.len()..];
    let section = &section[..section.find("\n## ").unwrap_or(section.len())];
    let names = |cell: &str| -> BTreeSet<String> {
        let mut depth = 0;
        let mut flat = String::new();
        for ch in cell.chars() {
            match ch {
                '(' => depth += 1,
                ')' => depth -= 1,
                _ if depth == 0 => flat.push(ch),
                _ => {}
            }
        }
        flat.split(',')
            .map(|n| n.trim().trim_matches('`').to_string())
            .filter(|n| !n.is_empty() && n != "-")
            .collect()
    };
    section
        .lines()
        .filter(|l| l.starts_with("| `"))
        .map(|l| {
            let cells: Vec<&str> = l.split('|').collect();
            (
                names(cells[1]),
                names(cells.get(column + 1).copied().unwrap_or("")),
            )
        })
        .collect()
}

/// The engine modules a module's sources import outside their test code: `crate::m` of its
/// own tier and `engine_tier::m` of another.
fn imports(tier: &Tier, module: &str, libs: &BTreeSet<String>) -> BTreeSet<String> {
    let src = tier.dir.join("src");
    let mut files = Vec::new();
    let single = src.join(format!("{module}.rs"));
    if single.exists() {
        files.push(single);
    }
    let mut stack = vec![src.join(module)];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                files.push(p);
            }
        }
    }
    let mut found = BTreeSet::new();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let code = text.split("#[cfg(test)]").next().unwrap_or("");
        for line in code.lines().filter(|l| !l.trim_start().starts_with("//")) {
            for prefix in std::iter::once("crate".to_string()).chain(libs.iter().cloned()) {
                for (i, _) in line.match_indices(&format!("{prefix}::")) {
                    let before = line[..i].chars().next_back();
                    if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                        continue;
                    }
                    let rest = &line[i + prefix.len() + 2..];
                    let name: String = rest
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    if !name.is_empty() && name != module {
                        found.insert(name);
                    }
                }
            }
        }
    }
    found
}

#[test]
fn the_architecture_names_exactly_the_modules_that_exist() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("ARCHITECTURE.md")).unwrap();
    let tiers = tiers(root);
    let engine: BTreeSet<String> = tiers.iter().flat_map(|t| t.modules.clone()).collect();
    assert!(
        engine.contains("diffusion") && engine.len() > 10 && tiers.len() >= 5,
        "{tiers:?}"
    );
    assert_eq!(table(&text, "## Engine modules"), engine);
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
        let tier = tiers.iter().find(|t| t.modules.contains(module)).unwrap();
        assert!(
            tier.dir.join(format!("src/{module}/{file}.rs")).exists(),
            "{module}/{file}.rs"
        );
    }
}

#[test]
fn the_tier_table_is_the_crate_graph() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("ARCHITECTURE.md")).unwrap();
    let tiers = tiers(root);
    let rows = column(&text, "## Engine tiers", 2);
    let listed: BTreeSet<String> = rows.iter().flat_map(|r| r.0.clone()).collect();
    let packages: BTreeSet<String> = tiers.iter().map(|t| t.package.clone()).collect();
    assert_eq!(listed, packages, "the tier table's crates");
    let modules = column(&text, "## Engine tiers", 1);
    for tier in &tiers {
        let row = |rows: &[(BTreeSet<String>, BTreeSet<String>)]| {
            rows.iter()
                .find(|r| r.0.contains(&tier.package))
                .map(|r| r.1.clone())
                .unwrap()
        };
        assert_eq!(row(&rows), tier.deps, "{}: may import", tier.package);
        assert_eq!(row(&modules), tier.modules, "{}: modules", tier.package);
    }
}

#[test]
fn the_may_import_column_holds_and_the_crate_graph_allows_it() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("ARCHITECTURE.md")).unwrap();
    let tiers = tiers(root);
    let libs: BTreeSet<String> = tiers.iter().map(|t| t.lib.clone()).collect();
    let tier_of = |m: &str| tiers.iter().find(|t| t.modules.contains(m));
    let mut wrong = Vec::new();
    for (names, allowed) in column(&text, "## Engine modules", 2) {
        for module in names {
            let tier = tier_of(&module).unwrap_or_else(|| panic!("{module}: no tier holds it"));
            let used = imports(tier, &module, &libs);
            for u in used.difference(&allowed) {
                wrong.push(format!(
                    "{module} imports {u}, which its row does not allow"
                ));
            }
            for a in &allowed {
                let Some(other) = tier_of(a) else {
                    wrong.push(format!(
                        "{module} may import {a}, which is no engine module"
                    ));
                    continue;
                };
                if other.package != tier.package && !tier.deps.contains(&other.package) {
                    wrong.push(format!(
                        "{module} may import {a}, but {} does not depend on {}",
                        tier.package, other.package
                    ));
                }
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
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
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut found = Vec::new();
    let mut stack: Vec<_> = tiers(root).iter().map(|t| t.dir.join("src")).collect();
    assert!(stack.len() >= 5, "the tier crates are found");
    stack.push(root.join("engine/src"));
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
