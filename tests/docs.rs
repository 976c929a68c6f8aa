//! The documentation stays true: the key reference is the key table's, every relative link
//! and image resolves, every TOML block of the guide loads as an experiment (or sweep), the
//! architecture page names every source file, every file and flag a page names exists, and
//! every code name of the architecture,
//! extending and Python pages exists in the code.

use std::path::{Path, PathBuf};

use shepherd::config::Experiment;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Every file under `dir` whose name ends in `.ext`, at any depth.
fn files(dir: &Path, ext: &str, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files(&p, ext, out);
        } else if p.extension().is_some_and(|x| x == ext) {
            out.push(p);
        }
    }
}

/// README.md, CHANGELOG.md and every Markdown file under docs/.
fn pages() -> Vec<PathBuf> {
    let mut out = vec![
        Path::new(ROOT).join("README.md"),
        Path::new(ROOT).join("CHANGELOG.md"),
    ];
    files(&Path::new(ROOT).join("docs"), "md", &mut out);
    out.sort();
    out
}

/// The pages that describe the tree as it is: every page but the CHANGELOG, which names the
/// files and flags of its time.
fn current_pages() -> Vec<PathBuf> {
    pages()
        .into_iter()
        .filter(|p| !p.ends_with("CHANGELOG.md"))
        .collect()
}

/// The lines of `text` outside fenced code blocks.
fn prose_lines(text: &str) -> Vec<&str> {
    let mut fenced = false;
    text.lines()
        .filter(|line| {
            if line.trim_start().starts_with("```") {
                fenced = !fenced;
                return false;
            }
            !fenced
        })
        .collect()
}

/// The targets of `[text](target)` and `![alt](target)` in `text`, outside code blocks.
fn links(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in prose_lines(text) {
        let mut rest = line;
        while let Some(i) = rest.find("](") {
            let after = &rest[i + 2..];
            let Some(j) = after.find(')') else { break };
            out.push(after[..j].to_string());
            rest = &after[j..];
        }
    }
    out
}

#[test]
fn every_relative_link_and_image_resolves() {
    let mut bad = Vec::new();
    let mut checked = 0;
    for page in pages() {
        let text = std::fs::read_to_string(&page).unwrap();
        for target in links(&text) {
            let path = target.split('#').next().unwrap_or_default();
            if path.is_empty() || target.contains("://") || target.starts_with("mailto:") {
                continue;
            }
            checked += 1;
            if !page.parent().unwrap().join(path).exists() {
                bad.push(format!("{}: {target}", page.display()));
            }
        }
    }
    assert!(checked > 20, "only {checked} links found");
    assert!(
        bad.is_empty(),
        "links that do not resolve:\n{}",
        bad.join("\n")
    );
}

#[test]
fn the_key_reference_is_the_key_tables() {
    let page = Path::new(ROOT).join("docs/guide/keys.md");
    let committed = std::fs::read_to_string(&page).unwrap_or_default();
    let now = shepherd::config::keys::reference();
    assert!(
        committed.trim_end() == now.trim_end(),
        "docs/guide/keys.md is stale: remake it with \
         `cargo run --release -- config --reference > docs/guide/keys.md`"
    );
}

#[test]
fn every_built_in_law_is_named_where_the_laws_are_listed() {
    // The key table's texts are written by hand: a law added to the registry must be added
    // there (and to the guides that list the laws) too.
    use shepherd::config::keys::{KEYS, SECTIONS};
    let law_doc = KEYS
        .iter()
        .find(|k| k.path == "controller.law")
        .unwrap()
        .doc;
    let section = SECTIONS.iter().find(|s| s.0 == "controller").unwrap().1;
    let extending =
        std::fs::read_to_string(Path::new(ROOT).join("docs/guide/extending.md")).unwrap();
    for law in shepherd::control::builtin() {
        let name = law.name().to_string();
        let word = |text: &str| {
            text.split(|c: char| !(c.is_alphanumeric() || c == '_'))
                .any(|w| w == name)
        };
        assert!(
            word(law_doc),
            "controller.law's doc does not name {name}: {law_doc}"
        );
        assert!(
            word(section),
            "[controller]'s doc does not name {name}: {section}"
        );
        assert!(
            word(&extending),
            "docs/guide/extending.md does not name {name}"
        );
    }
}

#[test]
fn a_keys_methods_are_the_methods_it_applies_to() {
    // `integrator.h_max` applies to "dopri5, dop853 and rkc": the text names exactly the
    // methods whose rule (`Method::takes_h_max`, …) says so.
    use shepherd::config::keys::KEYS;
    use shepherd::config::spec::ExperimentSpec;
    use shepherd::integrate::Method;
    let mut checked = 0;
    for k in KEYS.iter().filter(|k| k.path.starts_with("integrator.")) {
        let Some(a) = k.applies else { continue };
        let named: Vec<Method> = Method::ALL
            .iter()
            .copied()
            .filter(|m| {
                a.by.split(|c: char| !(c.is_alphanumeric() || c == '_'))
                    .any(|w| w == m.as_str())
            })
            .collect();
        if named.is_empty() {
            continue; // "the adaptive methods": a class, not a list
        }
        let applies: Vec<Method> = Method::ALL
            .iter()
            .copied()
            .filter(|&m| {
                let mut s = ExperimentSpec::default();
                s.integrator.method = m.into();
                (a.when)(&s)
            })
            .collect();
        assert_eq!(named, applies, "{}: \"{}\"", k.path, a.by);
        checked += 1;
    }
    assert!(checked >= 2, "h_max and stiffness_check name their methods");
}

#[test]
fn every_toml_block_of_the_guide_loads() {
    let dir = tempfile::tempdir().unwrap();
    let mut n = 0;
    for page in pages() {
        let text = std::fs::read_to_string(&page).unwrap();
        let mut block: Option<String> = None;
        for line in text.lines() {
            match (&mut block, line.trim_start()) {
                (None, l) if l.starts_with("```toml") => block = Some(String::new()),
                (Some(b), l) if l.starts_with("```") => {
                    n += 1;
                    let file = dir.path().join(format!("block{n}.toml"));
                    std::fs::write(&file, &*b).unwrap();
                    if let Err(e) = Experiment::load(Some(&file), &[]) {
                        panic!("{}: a TOML block does not load: {e}\n{b}", page.display());
                    }
                    block = None;
                }
                (Some(b), _) => {
                    b.push_str(line);
                    b.push('\n');
                }
                (None, _) => {}
            }
        }
    }
    assert!(n >= 3, "only {n} TOML blocks found");
}

#[test]
fn the_architecture_page_names_every_source_file() {
    let mut paths = Vec::new();
    files(&Path::new(ROOT).join("src"), "rs", &mut paths);
    files(&Path::new(ROOT).join("python/src"), "rs", &mut paths);
    let files: Vec<String> = paths
        .iter()
        .map(|p| p.strip_prefix(ROOT).unwrap().to_string_lossy().into_owned())
        .collect();
    let page = std::fs::read_to_string(Path::new(ROOT).join("docs/guide/architecture.md")).unwrap();
    let missing: Vec<&String> = files
        .iter()
        .filter(|f| !page.contains(&format!("`{f}`")))
        .collect();
    assert!(
        missing.is_empty(),
        "not in docs/guide/architecture.md: {missing:?}"
    );
}

/// The inline code spans of `text` (between single backticks, outside fenced blocks).
fn code_spans(text: &str) -> Vec<String> {
    prose_lines(text)
        .into_iter()
        .flat_map(|line| line.split('`').skip(1).step_by(2).map(str::to_string))
        .collect()
}

/// `span` up to its first `(` (a call's arguments), if it is a dotted or `::` path of
/// identifiers joined by `sep`.
fn code_path(span: &str, sep: &str) -> Option<Vec<String>> {
    let head = span.split('(').next()?.trim();
    let segs: Vec<String> = head.split(sep).map(str::to_string).collect();
    let ident = |s: &String| {
        s.chars()
            .next()
            .is_some_and(|c| c.is_alphabetic() || c == '_')
            && s.chars().all(|c| c.is_alphanumeric() || c == '_')
    };
    (segs.len() > 1 && segs.iter().all(ident)).then_some(segs)
}

/// Whether `text` defines `name`: an item (`fn`, `struct`, …, `def`, `class`), an assignment
/// or annotation at the start of a line, an enum variant, or a Python name given in Rust.
fn defines(text: &str, name: &str) -> bool {
    let item = [
        "fn ",
        "struct ",
        "enum ",
        "trait ",
        "mod ",
        "type ",
        "const ",
        "static ",
        "macro_rules! ",
        "def ",
        "class ",
    ];
    let word_at = |rest: &str| {
        rest.strip_prefix(name)
            .is_some_and(|r| !r.starts_with(|c: char| c.is_alphanumeric() || c == '_'))
    };
    text.lines().any(|line| {
        let t = line.trim_start();
        let t = t
            .strip_prefix("pub(crate) ")
            .or(t.strip_prefix("pub "))
            .unwrap_or(t);
        let t = t.strip_prefix("async ").unwrap_or(t);
        item.iter().any(|k| t.strip_prefix(k).is_some_and(word_at))
            || (word_at(t) && {
                let r = t[name.len()..].trim_start();
                r.starts_with([',', '(', '{', '=', ':'])
            })
            || line.contains(&format!("name = \"{name}\""))
    })
}

#[test]
fn every_code_name_of_the_guide_pages_exists_in_the_code() {
    // A Rust path (`compare::study_name`, `Controller::control_team`) names an item of the
    // crate: its last segment is defined in the module its path names (any module when the
    // path goes through a type). A Python name (`shepherd.gym.multi.parallel_env`) is defined
    // in the package or given to Python by the native module.
    let read = |ps: &[PathBuf]| -> Vec<(PathBuf, String)> {
        ps.iter()
            .map(|p| (p.clone(), std::fs::read_to_string(p).unwrap()))
            .collect()
    };
    let mut rs = Vec::new();
    for d in ["src", "python/src", "benches", "examples"] {
        files(&Path::new(ROOT).join(d), "rs", &mut rs);
    }
    let rust = read(&rs);
    let mut py = Vec::new();
    files(&Path::new(ROOT).join("python/shepherd"), "py", &mut py);
    files(&Path::new(ROOT).join("python/shepherd"), "pyi", &mut py);
    let python = read(&py);
    let in_module = |seg: &str, p: &Path| {
        p.file_stem().is_some_and(|s| s == seg)
            || p.parent()
                .is_some_and(|d| d.components().any(|c| c.as_os_str() == seg))
    };
    let is_module =
        |seg: &str, set: &[(PathBuf, String)]| set.iter().any(|(p, _)| in_module(seg, p));
    let (mut bad, mut checked) = (Vec::new(), 0);
    for page in ["architecture.md", "extending.md", "python.md"] {
        let text = std::fs::read_to_string(Path::new(ROOT).join("docs/guide").join(page)).unwrap();
        for span in code_spans(&text) {
            let found = if let Some(segs) = code_path(&span, "::") {
                let segs: Vec<&str> = segs
                    .iter()
                    .map(String::as_str)
                    .filter(|s| !["shepherd", "crate", "self", "super", "std"].contains(s))
                    .collect();
                let Some((last, mods)) = segs.split_last() else {
                    continue;
                };
                // The innermost module the path names, else the whole tree.
                let scope: Vec<&(PathBuf, String)> =
                    match mods.iter().rev().find(|m| is_module(m, &rust)) {
                        Some(m) => rust.iter().filter(|(p, _)| in_module(m, p)).collect(),
                        None => rust.iter().collect(),
                    };
                scope.iter().any(|(_, t)| defines(t, last)) || is_module(last, &rust)
            } else if let Some(segs) = code_path(&span, ".").filter(|s| s[0] == "shepherd") {
                let last = segs.last().unwrap();
                python.iter().any(|(_, t)| defines(t, last))
                    || is_module(last, &python)
                    || rust.iter().any(|(p, t)| {
                        p.starts_with(Path::new(ROOT).join("python/src")) && defines(t, last)
                    })
            } else {
                continue;
            };
            checked += 1;
            if !found {
                bad.push(format!("{page}: `{span}`"));
            }
        }
    }
    assert!(
        checked > 40,
        "only {checked} code names found: is the scan broken?"
    );
    assert!(
        bad.is_empty(),
        "code names that do not exist:\n{}",
        bad.join("\n")
    );
}

/// The source files of the tree (the root's own, such as build.rs, and every `.rs`, `.py`,
/// `.pyi` and `.sh` under its top folders), as paths relative to the root.
fn source_files() -> Vec<String> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(ROOT)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.is_file())
        .collect();
    for d in TOPS {
        for ext in ["rs", "py", "pyi", "sh"] {
            files(&Path::new(ROOT).join(d), ext, &mut paths);
        }
    }
    paths
        .iter()
        .map(|p| p.strip_prefix(ROOT).unwrap().to_string_lossy().into_owned())
        .collect()
}

/// The tree's top folders, as a page names a path in them.
const TOPS: [&str; 9] = [
    "src/",
    "python/",
    "tests/",
    "benches/",
    "examples/",
    "scripts/",
    "experiments/",
    "docs/",
    ".ci/",
];

/// Every inline code span of the pages that describe the tree as it is, with its page.
fn current_spans() -> Vec<(String, String)> {
    current_pages()
        .iter()
        .flat_map(|page| {
            let name = page.strip_prefix(ROOT).unwrap().display().to_string();
            let text = std::fs::read_to_string(page).unwrap();
            code_spans(&text)
                .into_iter()
                .map(move |span| (name.clone(), span))
        })
        .collect()
}

#[test]
fn every_file_the_pages_name_exists() {
    // A code span that is a path in the tree (`src/study/sweep/status.rs`, `scripts/x.sh`)
    // names a file or folder that is there; a bare source file name (`files.rs`) or a path
    // inside a folder (`sweep/figures.rs`) names one that is somewhere in the tree. Spans that
    // are patterns (`*`, `{…}`, `<…>`, `…`) or commands (a space) are not names.
    let tree = source_files();
    let source = [".rs", ".py", ".pyi", ".sh"];
    let (mut bad, mut checked) = (Vec::new(), 0);
    for (name, span) in current_spans() {
        let s = span.trim_end_matches([',', '.', ':']);
        if s.is_empty() || s.contains([' ', '*', '{', '<', '…', '=', '|']) {
            continue;
        }
        let s = s.trim_end_matches('/');
        let found = if TOPS.iter().any(|t| s.starts_with(t)) {
            Path::new(ROOT).join(s).exists()
        } else if source.iter().any(|e| s.ends_with(e)) && !s.starts_with('.') {
            tree.iter().any(|f| f == s || f.ends_with(&format!("/{s}")))
        } else {
            continue;
        };
        checked += 1;
        if !found {
            bad.push(format!("{name}: `{span}`"));
        }
    }
    assert!(
        checked > 100,
        "only {checked} file names found: is the scan broken?"
    );
    assert!(
        bad.is_empty(),
        "files that are not there:\n{}",
        bad.join("\n")
    );
}

#[test]
fn every_flag_the_pages_name_is_a_flag_of_a_command() {
    // A code span that starts with a long flag (`--record-failures`, `--until 'x<1'`) names a
    // flag that some `shepherd` command takes, or one of a script under scripts/ (argparse's
    // `add_argument("--name"`), or sbatch's `--array` (the Slurm section).
    let mut flags = vec![
        "--help".to_string(),
        "--version".to_string(),
        "--array".to_string(),
    ];
    let mut scripts = Vec::new();
    files(&Path::new(ROOT).join("scripts"), "py", &mut scripts);
    for p in &scripts {
        let text = std::fs::read_to_string(p).unwrap();
        for part in text.split("add_argument(").skip(1) {
            let arg = part.trim_start().trim_start_matches(['"', '\'']);
            if let Some(name) = arg.strip_prefix("--") {
                let name: String = name
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '-')
                    .collect();
                flags.push(format!("--{name}"));
            }
        }
    }
    fn collect(c: &clap::Command, out: &mut Vec<String>) {
        out.extend(
            c.get_arguments()
                .filter_map(|a| a.get_long())
                .map(|l| format!("--{l}")),
        );
        for sub in c.get_subcommands() {
            collect(sub, out);
        }
    }
    collect(&shepherd::cli::command(), &mut flags);
    let (mut bad, mut checked) = (Vec::new(), 0);
    for (name, span) in current_spans() {
        let Some(rest) = span.strip_prefix("--") else {
            continue;
        };
        let flag: String = rest
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '-')
            .collect();
        if flag.is_empty() {
            continue;
        }
        checked += 1;
        if !flags.contains(&format!("--{flag}")) {
            bad.push(format!("{name}: `{span}`"));
        }
    }
    assert!(
        checked > 30,
        "only {checked} flags found: is the scan broken?"
    );
    assert!(
        bad.is_empty(),
        "flags no command takes:\n{}",
        bad.join("\n")
    );
}
