//! Generated sections of the doc pages. A measuring task writes its markdown between two markers
//! on a page of `docs/`, and the hand-written text around them stays:
//!
//! ```text
//! <!-- begin generated: bench -->
//! … replaced by each `cargo xtask bench` …
//! <!-- end generated: bench -->
//! ```
//!
//! The measuring binaries know nothing of the docs: they print markdown (table rows start with
//! `|`, summary lines with `- `), and [`cargo_tee`] keeps what they print.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};

use anyhow::{Context, bail};

fn markers(name: &str) -> (String, String) {
    (
        format!("<!-- begin generated: {name} -->"),
        format!("<!-- end generated: {name} -->"),
    )
}

/// `page` with the text between the markers of section `name` replaced by `content`.
pub fn replace_section(page: &str, name: &str, content: &str) -> anyhow::Result<String> {
    let (begin, end) = markers(name);
    let Some(b) = page.find(&begin) else {
        bail!("no `{begin}` marker: add the section's two markers to the page first");
    };
    let body = b + begin.len();
    let Some(e) = page[body..].find(&end).map(|e| body + e) else {
        bail!("`{begin}` has no `{end}` after it");
    };
    if page[e + end.len()..].contains(&begin) {
        bail!("section `{name}` appears twice");
    }
    Ok(format!(
        "{}\n{}\n{}",
        &page[..body],
        content.trim_end(),
        &page[e..]
    ))
}

/// Writes `content` into section `name` of the page at `path` (see [`replace_section`]).
pub fn write_section(path: &Path, name: &str, content: &str) -> anyhow::Result<()> {
    let page = std::fs::read_to_string(path).with_context(|| format!("read {}", path.display()))?;
    let page = replace_section(&page, name, content).with_context(|| path.display().to_string())?;
    std::fs::write(path, page).with_context(|| format!("write {}", path.display()))?;
    eprintln!("xtask: wrote section `{name}` of {}", path.display());
    Ok(())
}

/// The markdown a measuring binary printed: its table rows (`|…`, consecutive rows form one
/// table, tables are kept apart by a blank line) and its summary lines (`- …`), in order.
pub fn markdown_of(stdout: &str) -> String {
    let mut out = String::new();
    let (mut in_table, mut gap) = (false, false);
    for line in stdout.lines() {
        let row = line.starts_with('|');
        if row || line.starts_with("- ") {
            if !out.is_empty() && (gap || row != in_table) {
                out.push('\n');
            }
            out.push_str(line);
            out.push('\n');
            (in_table, gap) = (row, false);
        } else {
            gap = true;
        }
    }
    out
}

/// Date and commit of a measurement, for the line above a generated table.
pub fn stamp() -> String {
    let run = |program: &str, args: &[&str]| {
        Command::new(program)
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
            .unwrap_or_else(|| "unknown".into())
    };
    // Edits under docs/ (these very tables among them) do not change what was measured.
    let local = run(
        "git",
        &[
            "status",
            "--porcelain",
            "--untracked-files=no",
            "--",
            ".",
            ":(exclude)docs",
        ],
    );
    format!(
        "{} UTC, commit {}{}",
        run("date", &["-u", "+%Y-%m-%d %H:%M"]),
        run("git", &["rev-parse", "--short", "HEAD"]),
        if local.is_empty() || local == "unknown" {
            ""
        } else {
            " with uncommitted changes"
        }
    )
}

/// Runs `cargo <args>`, passing its standard output through line by line and keeping it.
pub fn cargo_tee(args: &[&str]) -> anyhow::Result<String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    eprintln!("xtask: cargo {}", args.join(" "));
    let mut child = Command::new(&cargo)
        .args(args)
        .stdout(Stdio::piped())
        .spawn()
        .with_context(|| format!("cannot start {cargo}"))?;
    let mut kept = String::new();
    for line in BufReader::new(child.stdout.take().context("child stdout")?).lines() {
        let line = line?;
        println!("{line}");
        kept.push_str(&line);
        kept.push('\n');
    }
    let status = child.wait()?;
    if !status.success() {
        bail!("`cargo {}` failed ({status})", args.join(" "));
    }
    Ok(kept)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_section_is_replaced_and_the_rest_of_the_page_kept() {
        let page = "# Title\n\ntext before\n<!-- begin generated: t -->\nold\nrows\n<!-- end generated: t -->\ntext after\n";
        let new = replace_section(page, "t", "| a |\n|---|\n").unwrap();
        assert_eq!(
            new,
            "# Title\n\ntext before\n<!-- begin generated: t -->\n| a |\n|---|\n<!-- end generated: t -->\ntext after\n"
        );
        // Rewriting is idempotent.
        assert_eq!(replace_section(&new, "t", "| a |\n|---|").unwrap(), new);
        let missing = replace_section(page, "other", "x").unwrap_err().to_string();
        assert!(
            missing.contains("<!-- begin generated: other -->"),
            "{missing}"
        );
        let unclosed = "<!-- begin generated: t -->\nno end\n";
        assert!(replace_section(unclosed, "t", "x").is_err());
        let twice = format!("{page}{page}");
        assert!(replace_section(&twice, "t", "x").is_err());
    }

    #[test]
    fn markdown_keeps_tables_and_summaries_in_order() {
        let out =
            "bench scene=x\n| h |\n|---|\n| 1 |\nnoise\n| k |\n|---|\n- ratio 2x\nmore noise\n";
        assert_eq!(
            markdown_of(out),
            "| h |\n|---|\n| 1 |\n\n| k |\n|---|\n\n- ratio 2x\n"
        );
    }
}
