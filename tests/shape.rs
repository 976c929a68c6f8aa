//! The code's shape, read from the code: no function of the library or the Python module is
//! longer than a screenful and a half (100 lines, its signature to its closing brace), so each
//! does one thing that a reader can hold. rustfmt's layout makes the scan exact: a function's
//! closing brace is the first line after its signature at the signature's indentation.

use std::path::{Path, PathBuf};

const LONGEST: usize = 100;

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The name of the function whose signature starts on `line`, if one does.
fn fn_name(line: &str) -> Option<&str> {
    let mut t = line.trim_start();
    for q in [
        "pub(crate) ",
        "pub(super) ",
        "pub ",
        "const ",
        "async ",
        "unsafe ",
        "extern \"C\" ",
    ] {
        t = t.strip_prefix(q).unwrap_or(t);
    }
    let rest = t.strip_prefix("fn ")?;
    let end = rest.find(|c: char| !(c.is_alphanumeric() || c == '_'))?;
    Some(&rest[..end])
}

/// Every function of `text` with its first line (1-based) and its length in lines.
fn functions(text: &str) -> Vec<(String, usize, usize)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let Some(name) = fn_name(line) else { continue };
        let indent = &line[..line.len() - line.trim_start().len()];
        // A declaration without a body (a trait's required method) ends in `;`.
        let body = lines[i..]
            .iter()
            .position(|l| l.trim_end().ends_with('{') || l.trim_end().ends_with(';'))
            .is_some_and(|j| lines[i + j].trim_end().ends_with('{'));
        if !body || line.trim_end().ends_with('}') {
            continue;
        }
        let close = format!("{indent}}}");
        if let Some(j) = lines[i + 1..].iter().position(|l| l.trim_end() == close) {
            out.push((name.to_string(), i + 1, j + 2));
        }
    }
    out
}

#[test]
fn no_function_is_longer_than_a_hundred_lines() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut paths = Vec::new();
    rust_files(&root.join("src"), &mut paths);
    rust_files(&root.join("python/src"), &mut paths);
    paths.sort();
    let (mut long, mut seen) = (Vec::new(), 0);
    for p in &paths {
        let text = std::fs::read_to_string(p).unwrap();
        for (name, at, len) in functions(&text) {
            seen += 1;
            if len > LONGEST {
                let file = p.strip_prefix(root).unwrap().display();
                long.push(format!("{file}:{at} {name} ({len} lines)"));
            }
        }
    }
    assert!(
        seen > 500,
        "only {seen} functions found: is the scan broken?"
    );
    assert!(
        long.is_empty(),
        "functions over {LONGEST} lines:\n{}",
        long.join("\n")
    );
}

#[test]
fn the_scan_measures_a_function_from_signature_to_brace() {
    let text =
        "fn a() {\n    x();\n}\n\ntrait T {\n    fn b(&self);\n    fn c(&self) {\n    }\n}\n";
    let f = functions(text);
    assert_eq!(f, vec![("a".to_string(), 1, 3), ("c".to_string(), 7, 2)]);
}
