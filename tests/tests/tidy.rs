//! Workspace hygiene (after rust-analyzer's `tidy.rs`): every Rust file opens with a `//!` module
//! doc, no trailing whitespace, no placeholders; every library crate's docs carry a runnable
//! example; every shipped example JSON parses.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            if path.file_name().is_some_and(|n| n != "target") {
                rust_files(&path, out);
            }
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn every_rust_file_is_documented_and_clean() {
    let mut files = Vec::new();
    for dir in ["crates", "xtask", "benches", "tests"] {
        rust_files(&root().join(dir), &mut files);
    }
    assert!(files.len() > 10, "found only {} files", files.len());
    let mut problems = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        if !text.starts_with("//!") {
            problems.push(format!(
                "{}: first line is not a `//!` module doc",
                f.display()
            ));
        }
        for (i, line) in text.lines().enumerate() {
            if line.ends_with(' ') || line.ends_with('\t') {
                problems.push(format!("{}:{}: trailing whitespace", f.display(), i + 1));
            }
            // Spelled in pieces so this file does not match its own search.
            for bad in [
                concat!("todo", "!("),
                concat!("unimplemented", "!("),
                concat!("// TO", "DO"),
                concat!("FIX", "ME"),
            ] {
                if line.contains(bad) {
                    problems.push(format!("{}:{}: placeholder `{bad}`", f.display(), i + 1));
                }
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn library_crates_have_a_runnable_example() {
    for entry in std::fs::read_dir(root().join("crates")).unwrap() {
        let lib = entry.unwrap().path().join("src/lib.rs");
        if let Ok(text) = std::fs::read_to_string(&lib) {
            assert!(
                text.contains("//! ```"),
                "{}: crate docs need a runnable example",
                lib.display()
            );
        }
    }
}

#[test]
fn shipped_examples_parse() {
    for entry in std::fs::read_dir(root().join("examples")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "json") {
            let text = std::fs::read_to_string(&path).unwrap();
            serde_json::from_str::<serde_json::Value>(&text)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        }
    }
}
