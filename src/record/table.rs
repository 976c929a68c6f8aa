//! CSV tables: a file's columns are one list of (name, field of a row), so its header and its
//! rows come from the same place and cannot drift apart. Every CSV file shepherd writes (a run's
//! time series, a study's results, outcomes and thresholds) is a [`Table`]. A table's
//! [`Values`] are the file before it is text: what the Python module hands over as typed rows,
//! so a caller gets what the file holds without reading it back.

use std::borrow::Cow;
use std::fmt::{self, Display, Write as _};

/// One field of a row, formatted the way every shepherd CSV formats it.
#[derive(Debug, Clone, PartialEq)]
pub enum Field {
    /// A number in Rust's shortest round-trip form (`0.05`, `187.216991`).
    Num(f64),
    /// A number in scientific notation (`1e-6`, `2.5e1`): tolerances, errors, step sizes.
    Sci(f64),
    /// A whole number.
    Int(u64),
    /// A flag, `true` or `false`.
    Bool(bool),
    /// Text written as it is (names, labels, lists without commas).
    Text(Cow<'static, str>),
    /// Text that may hold commas or quotes: always quoted, inner quotes doubled (RFC 4180).
    Quoted(Cow<'static, str>),
    /// A value as its TOML text (a varied key's value: `1.5`, `"rkc"`), written without a
    /// string's quotes ([`plain`]); a reader of [`Values`] parses it back to the value.
    Toml(Cow<'static, str>),
    /// An empty field (a value this row does not have).
    Empty,
}

/// A TOML value's text as a label or a CSV field shows it: a string without its quotes.
pub fn plain(value: &str) -> &str {
    value
        .strip_prefix('"')
        .and_then(|v| v.strip_suffix('"'))
        .unwrap_or(value)
}

impl Field {
    /// A text field copied from `s`.
    pub fn text(s: &str) -> Self {
        Field::Text(Cow::Owned(s.to_owned()))
    }

    /// A quoted text field copied from `s`.
    pub fn quoted(s: &str) -> Self {
        Field::Quoted(Cow::Owned(s.to_owned()))
    }

    /// [`Field::Sci`] of a value, or an empty field.
    pub fn sci_or_empty(v: Option<f64>) -> Self {
        v.map_or(Field::Empty, Field::Sci)
    }

    /// [`Field::Num`] of a value, or an empty field.
    pub fn num_or_empty(v: Option<f64>) -> Self {
        v.map_or(Field::Empty, Field::Num)
    }

    /// [`Field::Int`] of a count, or an empty field.
    pub fn int_or_empty(v: Option<u64>) -> Self {
        v.map_or(Field::Empty, Field::Int)
    }
}

impl From<&'static str> for Field {
    fn from(s: &'static str) -> Self {
        Field::Text(Cow::Borrowed(s))
    }
}

impl From<String> for Field {
    fn from(s: String) -> Self {
        Field::Text(Cow::Owned(s))
    }
}

impl Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Field::Num(x) => write!(f, "{x}"),
            Field::Sci(x) => write!(f, "{x:e}"),
            Field::Int(n) => write!(f, "{n}"),
            Field::Bool(b) => write!(f, "{b}"),
            Field::Text(s) => f.write_str(s),
            Field::Quoted(s) => write!(f, "\"{}\"", s.replace('"', "\"\"")),
            Field::Toml(s) => f.write_str(plain(s)),
            Field::Empty => Ok(()),
        }
    }
}

/// `Send`, so that a recorder holding a table can move with its episode.
type Getter<'c, R> = Box<dyn Fn(&R) -> Field + Send + 'c>;

/// The columns of a CSV file whose rows are `R`s.
///
/// ```
/// use shepherd::record::{Field, Table};
/// struct Row { n: u64, error: f64 }
/// let table = Table::new()
///     .column("n_sheep", |r: &Row| Field::Int(r.n))
///     .column("error", |r: &Row| Field::Sci(r.error));
/// let rows = [Row { n: 10, error: 2.5e-7 }, Row { n: 200, error: 1e-6 }];
/// assert_eq!(table.render(&rows), "n_sheep,error\n10,2.5e-7\n200,1e-6\n");
/// ```
pub struct Table<'c, R> {
    columns: Vec<(Cow<'c, str>, Getter<'c, R>)>,
}

impl<R> Default for Table<'_, R> {
    fn default() -> Self {
        Table {
            columns: Vec::new(),
        }
    }
}

impl<'c, R> Table<'c, R> {
    /// A table with no columns yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a column: its name in the header and how a row gives its field.
    pub fn column(
        mut self,
        name: impl Into<Cow<'c, str>>,
        field: impl Fn(&R) -> Field + Send + 'c,
    ) -> Self {
        self.columns.push((name.into(), Box::new(field)));
        self
    }

    /// Adds a column only `if present` (an optional column of a file).
    pub fn column_if(
        self,
        present: bool,
        name: impl Into<Cow<'c, str>>,
        field: impl Fn(&R) -> Field + Send + 'c,
    ) -> Self {
        if present {
            self.column(name, field)
        } else {
            self
        }
    }

    /// The header line, with its newline.
    pub fn header(&self) -> String {
        let mut s = String::new();
        for (k, (name, _)) in self.columns.iter().enumerate() {
            if k > 0 {
                s.push(',');
            }
            s.push_str(name);
        }
        s.push('\n');
        s
    }

    /// Appends one row, with its newline, to `out`.
    pub fn write_row(&self, row: &R, out: &mut String) {
        for (k, (_, field)) in self.columns.iter().enumerate() {
            if k > 0 {
                out.push(',');
            }
            let _ = write!(out, "{}", field(row));
        }
        out.push('\n');
    }

    /// The whole file: the header, then a line per row.
    pub fn render<'a>(&self, rows: impl IntoIterator<Item = &'a R>) -> String
    where
        R: 'a,
    {
        let mut s = self.header();
        for r in rows {
            self.write_row(r, &mut s);
        }
        s
    }

    /// The file's values: its column names and each row's fields, as [`Table::render`]
    /// writes them.
    pub fn values<'a>(&self, rows: impl IntoIterator<Item = &'a R>) -> Values
    where
        R: 'a,
    {
        Values {
            columns: self.columns.iter().map(|(n, _)| n.to_string()).collect(),
            rows: rows
                .into_iter()
                .map(|r| self.columns.iter().map(|(_, f)| f(r)).collect())
                .collect(),
        }
    }
}

/// A table's contents before they are text: the column names and, per row, one field per
/// column.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Values {
    /// The header's names, in order.
    pub columns: Vec<String>,
    /// The rows, each as long as `columns`.
    pub rows: Vec<Vec<Field>>,
}

impl Values {
    /// A CSV file shepherd wrote, read back for a terminal: numbers as numbers, an empty field
    /// as empty, anything else as text (RFC 4180 quotes undone). `None` if it has no header.
    pub fn from_csv(text: &str) -> Option<Values> {
        fn fields(line: &str) -> Vec<String> {
            let (mut out, mut cur, mut quoted) = (Vec::new(), String::new(), false);
            let mut chars = line.chars().peekable();
            while let Some(c) = chars.next() {
                match (c, quoted) {
                    ('"', true) if chars.peek() == Some(&'"') => {
                        cur.push('"');
                        chars.next();
                    }
                    ('"', _) => quoted = !quoted,
                    (',', false) => out.push(std::mem::take(&mut cur)),
                    (c, _) => cur.push(c),
                }
            }
            out.push(cur);
            out
        }
        let mut lines = text.lines();
        let columns = fields(lines.next()?);
        let rows = lines
            .map(|l| {
                fields(l)
                    .into_iter()
                    .map(|f| match f.parse::<f64>() {
                        _ if f.is_empty() => Field::Empty,
                        Ok(x) if f.contains(['e', 'E']) && !f.contains("NaN") => Field::Sci(x),
                        Ok(x) => Field::Num(x),
                        Err(_) => Field::Text(Cow::Owned(f)),
                    })
                    .collect()
            })
            .collect();
        Some(Values { columns, rows })
    }

    /// The `columns` of the table that it has (in the order given), as aligned text for a
    /// terminal: numbers right-aligned and shortened (`0.333`, `1.23e-6`), text left-aligned,
    /// an empty field as `–`.
    pub fn text(&self, columns: &[&str]) -> String {
        let at: Vec<usize> = columns
            .iter()
            .filter_map(|c| self.columns.iter().position(|n| n == c))
            .collect();
        let short = |f: &Field| match f {
            Field::Num(x) if x.is_finite() && x.fract() == 0.0 && x.abs() < 1e15 => {
                format!("{x}")
            }
            Field::Num(x) if x.is_finite() => format!("{x:.3}"),
            Field::Sci(x) => format!("{x:.2e}"),
            Field::Empty => "–".into(),
            other => other.to_string(),
        };
        let numeric = |f: &Field| matches!(f, Field::Num(_) | Field::Sci(_) | Field::Int(_));
        let cells: Vec<Vec<(String, bool)>> = self
            .rows
            .iter()
            .map(|r| at.iter().map(|&k| (short(&r[k]), numeric(&r[k]))).collect())
            .collect();
        let widths: Vec<usize> = at
            .iter()
            .enumerate()
            .map(|(i, &k)| {
                cells
                    .iter()
                    .map(|r| r[i].0.chars().count())
                    .chain([self.columns[k].chars().count()])
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        let mut s = String::new();
        let line = |s: &mut String, row: &[(String, bool)]| {
            let parts: Vec<String> = row
                .iter()
                .zip(&widths)
                .map(|((t, num), &w)| {
                    if *num {
                        format!("{t:>w$}")
                    } else {
                        format!("{t:<w$}")
                    }
                })
                .collect();
            s.push_str(parts.join("  ").trim_end());
            s.push('\n');
        };
        // A column of numbers is right-aligned, its name and empty fields with it.
        let num: Vec<bool> = (0..at.len())
            .map(|i| cells.iter().any(|r| r[i].1))
            .collect();
        let aligned = |row: Vec<String>| -> Vec<(String, bool)> {
            row.into_iter().zip(num.iter().copied()).collect()
        };
        line(
            &mut s,
            &aligned(at.iter().map(|&k| self.columns[k].clone()).collect()),
        );
        for r in cells {
            line(&mut s, &aligned(r.into_iter().map(|(t, _)| t).collect()));
        }
        s
    }

    /// The CSV file: byte for byte what [`Table::render`] writes for the same rows.
    pub fn csv(&self) -> String {
        let mut s = self.columns.join(",");
        s.push('\n');
        for row in &self.rows {
            for (k, field) in row.iter().enumerate() {
                if k > 0 {
                    s.push(',');
                }
                let _ = write!(s, "{field}");
            }
            s.push('\n');
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_format_as_the_files_always_did() {
        let f = |x: Field| x.to_string();
        assert_eq!(f(Field::Num(0.05)), "0.05");
        assert_eq!(f(Field::Num(3.0)), "3");
        assert_eq!(f(Field::Sci(1e-6)), "1e-6");
        assert_eq!(f(Field::Sci(25.0)), "2.5e1");
        assert_eq!(f(Field::sci_or_empty(None)), "");
        assert_eq!(
            f(Field::quoted(r#"say "hi", then go"#)),
            r#""say ""hi"", then go""#
        );
        assert_eq!(f(Field::Bool(true)), "true");
        assert_eq!(f(Field::Toml("\"rkc\"".into())), "rkc");
        assert_eq!(f(Field::Toml("1.0".into())), "1.0");
    }

    #[test]
    fn values_write_the_file_render_writes() {
        let t = Table::new()
            .column("n", |r: &(u64, Option<f64>, &str)| Field::Int(r.0))
            .column("e", |r: &(u64, Option<f64>, &str)| Field::sci_or_empty(r.1))
            .column("s", |r: &(u64, Option<f64>, &str)| Field::quoted(r.2));
        let rows = [(1, Some(2.5e-7), "a, \"b\""), (20, None, "")];
        let v = t.values(&rows);
        assert_eq!(v.csv(), t.render(&rows));
        assert_eq!(v.columns, ["n", "e", "s"]);
        assert_eq!(v.rows[1][1], Field::Empty);
        assert_eq!(t.values(&[]).csv(), t.header());
        let text = v.text(&["e", "n", "absent"]);
        assert_eq!(text, "      e   n\n2.50e-7   1\n      –  20\n");
    }

    #[test]
    fn optional_columns_leave_header_and_rows_aligned() {
        for present in [false, true] {
            let t = Table::new()
                .column("a", |r: &(u64, &str)| Field::Int(r.0))
                .column_if(present, "b", |r: &(u64, &str)| Field::quoted(r.1));
            let s = t.render(&[(1, "x,y"), (2, "z")]);
            let widths: Vec<usize> = s
                .lines()
                .map(|l| l.split(',').count() - usize::from(l.contains("x,y")))
                .collect();
            assert_eq!(widths, vec![1 + usize::from(present); 3], "{s}");
        }
    }
}
