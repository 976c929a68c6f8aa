//! The documentation stays true: the key reference is the key table's, every relative link
//! and image resolves, every TOML block of the guide loads as an experiment (or sweep), and
//! the architecture page names every source file.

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

/// The targets of `[text](target)` and `![alt](target)` in `text`, outside code blocks.
fn links(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced {
            continue;
        }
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
                a.by.split(|c: char| !c.is_alphanumeric())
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
                s.integrator.method = m;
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
