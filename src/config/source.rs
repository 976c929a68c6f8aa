//! An experiment's text: where it comes from ([`Source`]: a file or the embedded default),
//! read into a table and a typed spec with one-line errors naming the line or the key.

use std::path::{Path, PathBuf};

use toml::Table;

use super::spec::ExperimentSpec;
use super::{Override, DEFAULT_EXPERIMENT};
use crate::error::ConfigError;

/// Parse TOML text into a table, with a one-line error naming the line.
pub fn parse_table(text: &str, origin: &str) -> Result<Table, ConfigError> {
    text.parse::<Table>().map_err(|e| {
        let line = e.span().map(|s| text[..s.start].matches('\n').count() + 1);
        let msg = e.message().trim().replace('\n', " ");
        match line {
            Some(l) => ConfigError::new(format!("{origin}:{l}: {msg}")),
            None => ConfigError::new(format!("{origin}: {msg}")),
        }
    })
}

/// The first number in `table` that is NaN or infinite, as its dotted key and value. No key
/// takes one, and a key the chosen law or method ignores must not hide one either (it would
/// mean something once the law changes).
pub(super) fn non_finite(table: &Table) -> Option<(String, f64)> {
    fn walk(prefix: &str, v: &toml::Value) -> Option<(String, f64)> {
        match v {
            toml::Value::Float(f) if !f.is_finite() => Some((prefix.to_string(), *f)),
            toml::Value::Table(t) => t.iter().find_map(|(k, v)| {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                walk(&key, v)
            }),
            toml::Value::Array(a) => a
                .iter()
                .enumerate()
                .find_map(|(i, v)| walk(&format!("{prefix}[{i}]"), v)),
            _ => None,
        }
    }
    table.iter().find_map(|(k, v)| walk(k, v))
}

/// Reads a typed spec from a table; errors name the section and key: `[run] t_max: …`.
pub fn spec_from_table(table: Table, origin: &str) -> Result<ExperimentSpec, ConfigError> {
    if let Some((key, v)) = non_finite(&table) {
        let section = key.split('.').next().unwrap_or_default().to_string();
        let name = key.split(['.', '[']).take(2).collect::<Vec<_>>().join(".");
        return Err(ConfigError::at(
            &name,
            format!("{origin}: {key} = {v}: not a finite number (in [{section}])"),
        ));
    }
    serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
        let mut path: Vec<String> = e.path().iter().map(|s| s.to_string()).collect();
        let msg = e.inner().to_string().replace('\n', " ");
        let msg = msg.trim();
        // TOML's own message ends with the dotted key (`… in `run.t_max``); kept, it names
        // the key as validation errors do.
        let mut msg = in_words(msg);
        if let Some(rest) = msg.strip_prefix("unknown field") {
            // The path ends with the unknown key itself, which the message names.
            let unknown = path.pop().unwrap_or_default();
            let what = if path.is_empty() {
                "section or key"
            } else {
                "key"
            };
            msg = format!("unknown {what}{rest}{}", did_you_mean(&unknown, rest));
            let key = match path.first() {
                Some(section) => format!("{section}.{unknown}"),
                None => unknown,
            };
            return ConfigError::at(
                &key,
                match path.first() {
                    Some(section) => format!("{origin}: [{section}] {msg}"),
                    None => format!("{origin}: {msg}"),
                },
            );
        }
        match path.split_first() {
            None => ConfigError::new(format!("{origin}: {msg}")),
            Some((section, [])) => ConfigError::new(format!("{origin}: [{section}] {msg}")),
            Some((section, rest)) => {
                let key = format!("{section}.{}", rest[0]);
                // A count's type error names its real range (0 is refused too).
                if let Some(max) = super::count_max(&key) {
                    msg = msg.replace(
                        WHOLE_NUMBER,
                        &format!("expected a whole number from 1 to {max}"),
                    );
                }
                ConfigError::at(
                    &key,
                    format!(
                        "{origin}: [{section}] {}: {msg}",
                        rest.join(".").replace(".[", "[")
                    ),
                )
            }
        }
    })
}

/// What an unsigned key expects, in a user's words.
const WHOLE_NUMBER: &str = "expected a whole number ≥ 0";

/// A deserialiser's message in a user's words: the types it expected named as a file's values
/// are (`expected a number`, not `expected f64`; a table, not `struct AdaptiveSpec` or a map;
/// a list, not a sequence), and no Rust type name left in it.
fn in_words(msg: &str) -> String {
    const WORDS: [(&str, &str); 16] = [
        ("expected f64", "expected a number"),
        ("expected f32", "expected a number"),
        ("expected u64", WHOLE_NUMBER),
        ("expected u32", WHOLE_NUMBER),
        ("expected usize", WHOLE_NUMBER),
        ("expected u8", WHOLE_NUMBER),
        ("expected i64", "expected a whole number"),
        ("expected i32", "expected a whole number"),
        ("invalid type: floating point", "invalid type: number"),
        ("invalid type: sequence", "invalid type: list"),
        ("invalid type: map", "invalid type: table"),
        ("expected a sequence", "expected a list [ … ]"),
        ("expected a map", "expected a table { … }"),
        ("expected fewer elements in array", "expected fewer"),
        ("expected an array of length", "expected a list of length"),
        ("invalid length", "a list of length"),
    ];
    let words = WORDS
        .iter()
        .fold(msg.to_string(), |m, (rust, words)| m.replace(rust, words));
    // `expected struct AdaptiveSpec` (a section of keys), `expected enum …`: the type's name
    // means nothing in a file.
    let mut out = String::new();
    let mut rest = words.as_str();
    while let Some(i) = rest
        .find("expected struct ")
        .or_else(|| rest.find("expected enum "))
    {
        let kind = if rest[i..].starts_with("expected struct ") {
            "expected a table { key = value, … }"
        } else {
            "expected one of its names"
        };
        out.push_str(&rest[..i]);
        out.push_str(kind);
        let after = &rest[i..];
        let skip = after
            .split_whitespace()
            .take(3)
            .map(str::len)
            .sum::<usize>()
            + 2;
        rest = &after[skip.min(after.len())..];
    }
    out.push_str(rest);
    out
}

/// ` (did you mean `gamma1`?)` when one of the names a message lists (`expected one of `a`,
/// `b``) is within a couple of edits of `unknown`; empty otherwise.
fn did_you_mean(unknown: &str, listed: &str) -> String {
    nearest(unknown, listed.split('`').skip(3).step_by(2))
        .map_or(String::new(), |n| format!(" (did you mean `{n}`?)"))
}

/// The name among `names` within a couple of edits of `unknown` (case aside), the nearest.
pub(crate) fn nearest<'a>(unknown: &str, names: impl Iterator<Item = &'a str>) -> Option<&'a str> {
    names
        .map(|n| (edits(&unknown.to_lowercase(), &n.to_lowercase()), n))
        .filter(|(d, n)| *d <= 2.max(n.chars().count() / 3) && *d < n.chars().count())
        .min_by_key(|(d, _)| *d)
        .map(|(_, n)| n)
}

/// The Levenshtein distance between two short names.
fn edits(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != *cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// The values an experiment's text stands for: read as a spec (every key it leaves out at
/// its default) and written back as a table. Two texts with the same values compare equal
/// however they are commented or laid out, and a text written before a key existed equals
/// one that gives the key its default: a study's manifest is compared so, and stays resumable
/// when the schema grows. `None` if the text is not an experiment.
pub fn spec_values(text: &str) -> Option<Table> {
    let table = text.parse::<Table>().ok()?;
    let spec = spec_from_table(table, "a study's manifest").ok()?;
    Table::try_from(&spec).ok()
}

/// An experiment's text, where it came from, its default name and its folder.
pub struct Source {
    /// The TOML text.
    pub text: String,
    /// For messages: the file, or "default experiment".
    pub origin: String,
    /// The name an experiment without `name` takes.
    pub stem: String,
    /// Relative paths in the experiment are taken from here.
    pub base_dir: PathBuf,
}

impl Source {
    /// A file, or the embedded default experiment if `None`.
    pub fn read(path: Option<&Path>) -> Result<Self, ConfigError> {
        Self::read_or(path, DEFAULT_EXPERIMENT, "fig1a", "experiment")
    }

    /// A file, or an embedded text `default` named `stem` if `None`; `what` names the kind of
    /// file in messages.
    pub fn read_or(
        path: Option<&Path>,
        default: &str,
        stem: &str,
        what: &str,
    ) -> Result<Self, ConfigError> {
        Ok(match path {
            None => Source {
                text: default.to_string(),
                origin: format!("default {what}"),
                stem: stem.to_string(),
                base_dir: PathBuf::from("."),
            },
            Some(p) => Source {
                text: std::fs::read_to_string(p).map_err(|e| {
                    ConfigError::new(format!("cannot read {what} {}: {e}", p.display()))
                })?,
                origin: p.display().to_string(),
                stem: p
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| what.to_string()),
                base_dir: p.parent().map(Path::to_path_buf).unwrap_or_default(),
            },
        })
    }

    /// The spec with `overrides` applied, and the table it was read from.
    pub fn spec(&self, overrides: &[Override]) -> Result<(ExperimentSpec, Table), ConfigError> {
        let mut table = parse_table(&self.text, &self.origin)?;
        for o in overrides {
            o.apply(&mut table)?;
        }
        match spec_from_table(table.clone(), &self.origin) {
            Ok(spec) => Ok((spec, table)),
            Err(e) => Err(blame_override(e, &self.origin, overrides)),
        }
    }
}

/// An error of a key an override set, told as the override's (`--set model.K1=abc: …`), not
/// the file's: the user typed it there.
fn blame_override(e: ConfigError, origin: &str, overrides: &[Override]) -> ConfigError {
    let Some(key) = e.key.clone() else { return e };
    let by = overrides.iter().rev().find(|o| {
        let d = o.dotted();
        d == key || key.starts_with(&format!("{d}.")) || d.starts_with(&format!("{key}."))
    });
    match (by, e.message.strip_prefix(&format!("{origin}: "))) {
        (Some(o), Some(rest)) => {
            ConfigError::at(&key, format!("--set {}={}: {rest}", o.dotted(), o.value))
        }
        _ => e,
    }
}
