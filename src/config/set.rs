//! Overrides, `--set path=value`, at any depth: the path is a TOML dotted key
//! (`run.t_max`, `sweep.methods.farthest`, `sweep.vary."model.K1"`), the value is TOML
//! (numbers, booleans, arrays, inline tables, quoted strings) or else a bare string. A flag
//! such as `--sheep 20` is the same override with a typed value.

use toml::{Table, Value};

use super::keys::SECTIONS;
use crate::error::ConfigError;

/// One override: a key path and its new value.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// The key path, one segment per table level.
    pub path: Vec<String>,
    /// The value.
    pub value: Value,
}

impl Override {
    /// `path` (dotted, no quoting needed) set to `value`.
    pub fn new(path: &str, value: impl Into<Value>) -> Self {
        Override {
            path: path.split('.').map(str::to_string).collect(),
            value: value.into(),
        }
    }

    /// Parses `path=value`.
    pub fn parse(assignment: &str) -> Result<Self, ConfigError> {
        let usage = || {
            ConfigError::new(format!(
                "--set {assignment}: expected section.key=value (e.g. run.t_max=50)"
            ))
        };
        let (path, value) = split_assignment(assignment).ok_or_else(usage)?;
        // The path is read by TOML's own dotted-key grammar, so quoted segments work.
        let probe: Table = format!("{path} = 0").parse().map_err(|_| usage())?;
        let mut segments = Vec::new();
        let mut at = &probe;
        loop {
            let (k, v) = at.iter().next().ok_or_else(usage)?;
            segments.push(k.clone());
            match v {
                Value::Table(t) => at = t,
                _ => break,
            }
        }
        let value = match format!("v = {value}").parse::<Table>() {
            Ok(mut t) => t.remove("v").ok_or_else(usage)?,
            Err(_) => Value::String(value.to_string()),
        };
        let o = Override {
            path: segments,
            value,
        };
        match o.path.as_slice() {
            [name] if name == "name" => Ok(o),
            [_] => Err(usage()),
            [section, ..] if !SECTIONS.iter().any(|(s, _)| s == section) => {
                Err(ConfigError::new(format!(
                    "--set {assignment}: unknown section [{section}]{} (sections: {})",
                    super::source::nearest(section, SECTIONS.iter().map(|(s, _)| *s))
                        .map_or(String::new(), |n| format!(" (did you mean [{n}]?)")),
                    SECTIONS
                        .iter()
                        .map(|(s, _)| *s)
                        .collect::<Vec<_>>()
                        .join(", ")
                )))
            }
            _ => Ok(o),
        }
    }

    /// The path as written, dotted.
    pub fn dotted(&self) -> String {
        self.path.join(".")
    }

    /// Sets the value in `table`, creating tables along the path.
    pub fn apply(&self, table: &mut Table) -> Result<(), ConfigError> {
        let (last, parents) = self.path.split_last().expect("a path has a key");
        let mut at = table;
        for (i, p) in parents.iter().enumerate() {
            let entry = at
                .entry(p.clone())
                .or_insert_with(|| Value::Table(Table::new()));
            at = match entry {
                Value::Table(t) => t,
                _ => {
                    return Err(ConfigError::new(format!(
                        "--set {}: {} is not a table",
                        self.dotted(),
                        self.path[..=i].join(".")
                    )))
                }
            };
        }
        at.insert(last.clone(), self.value.clone());
        Ok(())
    }
}

/// Splits at the first `=` outside quotes.
fn split_assignment(s: &str) -> Option<(&str, &str)> {
    let mut quote = None;
    for (i, c) in s.char_indices() {
        match (quote, c) {
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), c) if c == q => quote = None,
            (None, '=') => {
                let (path, value) = (s[..i].trim(), s[i + 1..].trim());
                return (!path.is_empty()).then_some((path, value));
            }
            _ => {}
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(assignments: &[&str]) -> Result<Table, ConfigError> {
        let mut t = Table::new();
        for a in assignments {
            Override::parse(a)?.apply(&mut t)?;
        }
        Ok(t)
    }

    #[test]
    fn overrides_reach_any_depth_and_read_values_as_toml() {
        let t = set(&[
            "sweep.methods.farthest=rkc",
            "sweep.seeds=[1, 10]",
            "name=run-7",
            "scenario.target_start=[1.5,2]",
            r#"sweep.vary."model.K1"=[1.5, 2]"#,
            "run.t_max = 50",
        ])
        .unwrap();
        let sweep = t["sweep"].as_table().unwrap();
        assert_eq!(sweep["methods"]["farthest"].as_str(), Some("rkc"));
        assert_eq!(sweep["seeds"].as_array().unwrap().len(), 2);
        assert_eq!(sweep["vary"]["model.K1"].as_array().unwrap().len(), 2);
        assert_eq!(t["name"].as_str(), Some("run-7"));
        assert_eq!(t["run"]["t_max"].as_integer(), Some(50));
    }

    #[test]
    fn bad_overrides_name_the_problem() {
        for (a, needle) in [
            ("t_max=5", "expected section.key=value"),
            ("run.t_max", "expected section.key=value"),
            ("sim.t_max=5", "unknown section [sim]"),
            ("=5", "expected section.key=value"),
        ] {
            let e = set(&[a]).unwrap_err().to_string();
            assert!(e.contains(needle), "{a}: {e}");
        }
        let e = set(&["run.t_max=5", "run.t_max.x=1"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("run.t_max is not a table"), "{e}");
    }
}
