#!/usr/bin/env python3
"""Checks two rules of ARCHITECTURE.md over the workspace's Rust sources and prints what breaks
them: no non-test function longer than N lines (default 100; signature to closing brace,
test modules and tests/, benches/, fuzz/ left out), and no two files of one module that import
each other (`super::x` or `crate::path::x` outside test code). Exits 1 when anything is listed.
Usage: python3 scripts/architecture_check.py [N]"""
import os
import re
import sys

LIMIT = int(sys.argv[1]) if len(sys.argv) > 1 else 100
ROOTS = ["engine/src", "app/src"] + sorted(
    os.path.join("engine", d, "src") for d in os.listdir("engine")
    if os.path.isfile(os.path.join("engine", d, "Cargo.toml")))


def strip(line):
    line = re.sub(r'"([^"\\]|\\.)*"', '""', line)
    line = re.sub(r"'([^'\\]|\\.)'", "''", line)
    return line.split("//")[0]


def long_functions(path):
    lines = open(path).read().split("\n")
    end = next((i for i, l in enumerate(lines) if l.strip() == "#[cfg(test)]"), len(lines))
    found = []
    for i in range(end):
        m = re.match(r"\s*(pub(\([a-z]+\))? )?(async )?(const )?(unsafe )?fn (\w+)", lines[i])
        if not m:
            continue
        depth, started, j = 0, False, i
        while j < len(lines):
            code = strip(lines[j])
            for ch in code:
                if ch == "{":
                    depth, started = depth + 1, True
                elif ch == "}":
                    depth -= 1
            if started and depth == 0:
                break
            if not started and code.rstrip().endswith(";"):
                break
            j += 1
        if started and j - i + 1 > LIMIT:
            found.append(f"{path}:{i + 1} {m.group(6)}: {j - i + 1} lines")
    return found


def two_way_imports(root):
    found = []
    for d, _, files in os.walk(root):
        mods = {f[:-3]: os.path.join(d, f) for f in files
                if f.endswith(".rs") and f not in ("mod.rs", "lib.rs", "main.rs")}
        for sub in os.listdir(d):
            if os.path.exists(os.path.join(d, sub, "mod.rs")):
                mods[sub] = os.path.join(d, sub)
        rel = os.path.relpath(d, root).replace(os.sep, "::")
        prefix = "crate::" if rel == "." else f"crate::{rel}::"

        def sources(p):
            paths = [p] if p.endswith(".rs") else [
                os.path.join(a, f) for a, _, fs in os.walk(p) for f in fs if f.endswith(".rs")]
            for q in paths:
                text = open(q).read()
                i = text.find("#[cfg(test)]")
                yield text[:i] if i >= 0 else text

        deps = {}
        for m, p in mods.items():
            deps[m] = set()
            for text in sources(p):
                for other in mods:
                    if other != m and (re.search(r"\bsuper::(\{[^}]*\b" + other + r"\b|" + other + r"\b)", text)
                                       or (prefix + other) in text):
                        deps[m].add(other)
        for a in deps:
            for b in deps[a]:
                if a < b and a in deps.get(b, ()):
                    found.append(f"{d}: {a} and {b} import each other")
    return found


problems = []
for root in ROOTS:
    for d, _, files in os.walk(root):
        for f in files:
            if f.endswith(".rs"):
                problems += long_functions(os.path.join(d, f))
    problems += two_way_imports(root)
for p in problems:
    print(p)
print(f"{len(problems)} problems (functions over {LIMIT} lines, files importing each other)")
sys.exit(1 if problems else 0)
