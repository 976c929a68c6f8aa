//! The claims report written: each claim's verdict, what was run and its numbers, as Markdown.

use std::fmt::Write as _;
use std::path::Path;

use super::Claim;
use crate::error::Error;
use crate::record::write_atomic;

/// The report as Markdown.
pub fn to_markdown(claims: &[Claim]) -> String {
    let mut s = String::from("# Claims of the paper, checked by fresh simulations\n\n");
    for c in claims {
        let _ = writeln!(s, "## {} — **{}**\n", c.id, c.verdict.as_str());
        let _ = writeln!(s, "*Claim.* {}\n", c.claim);
        let _ = writeln!(s, "*Ran.* {}\n", c.ran);
        for n in &c.numbers {
            let _ = writeln!(s, "- {n}");
        }
        if !c.cases.is_empty() {
            let _ = writeln!(s, "\n*Cases.*\n");
            for k in &c.cases {
                let _ = writeln!(s, "- {k}");
            }
        }
        s.push('\n');
    }
    s
}

/// Writes the Markdown report atomically.
pub fn write_report(path: &Path, claims: &[Claim]) -> Result<(), Error> {
    Ok(write_atomic(path, to_markdown(claims).as_bytes())?)
}
