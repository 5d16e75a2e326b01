//! Diagnostics: errors that point at `FILE:LINE:COL` in a manifest and show the offending
//! line, collected so that every problem in a file is reported at once.

use std::fmt;
use std::path::{Path, PathBuf};

use serde_saphyr::Location;

/// One problem found in a manifest.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Diagnostic {
    /// The manifest file.
    pub file: PathBuf,
    /// 1-based line, or 0 when the problem concerns the whole file.
    pub line: u64,
    /// 1-based column, or 0 when unknown.
    pub column: u64,
    /// What is wrong and, where possible, what to do about it.
    pub message: String,
    /// The text of line `line`, shown under the message.
    pub source_line: Option<String>,
}

impl fmt::Display for Diagnostic {
    /// `FILE:LINE:COL: error: message`, then the offending line with a caret under the column.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}: error: {}", self.file.display(), self.line.max(1), self.column.max(1), self.message)?;
        if let Some(text) = &self.source_line {
            let gutter = self.line.to_string();
            let pad = " ".repeat(gutter.len());
            // The caret goes under the column's character, counting characters, not bytes.
            let lead: String = text.chars().take(self.column.saturating_sub(1) as usize).map(|c| if c == '\t' { '\t' } else { ' ' }).collect();
            write!(f, "\n{pad} |\n{gutter} | {text}\n{pad} | {lead}^")?;
        }
        Ok(())
    }
}

/// Every problem found in one or more manifests; the error type of loading and validation.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Diagnostics(pub Vec<Diagnostic>);

impl fmt::Display for Diagnostics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, d) in self.0.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            writeln!(f, "{d}")?;
        }
        let n = self.0.len();
        write!(f, "{n} error{}", if n == 1 { "" } else { "s" })
    }
}

impl std::error::Error for Diagnostics {}

/// The source text of a manifest with its name, for turning locations into diagnostics.
#[derive(Debug, Clone)]
pub struct Source {
    /// The manifest file as given by the user.
    pub file: PathBuf,
    /// Its text.
    pub text: String,
}

/// Longest line shown under a message; longer lines are cut (a minified or binary file
/// would otherwise flood the terminal).
const MAX_SHOWN_LINE: usize = 200;

impl Source {
    /// A diagnostic at `line:column` (1-based; 0 = unknown).
    pub fn at(&self, line: u64, column: u64, message: impl Into<String>) -> Diagnostic {
        let source_line = (line > 0)
            .then(|| self.text.lines().nth(line as usize - 1))
            .flatten()
            .map(|l| if l.chars().count() > MAX_SHOWN_LINE { l.chars().take(MAX_SHOWN_LINE).chain("…".chars()).collect() } else { l.to_string() });
        Diagnostic { file: self.file.clone(), line, column, message: message.into(), source_line }
    }

    /// A diagnostic at a serde-saphyr location.
    pub fn at_location(&self, at: &Location, message: impl Into<String>) -> Diagnostic {
        self.at(at.line(), at.column(), message)
    }

    /// A diagnostic about the whole file.
    pub fn whole(file: &Path, message: impl Into<String>) -> Diagnostic {
        Diagnostic { file: file.to_path_buf(), line: 0, column: 0, message: message.into(), source_line: None }
    }
}

/// `" (did you mean `x`?)"` when one of `known` is close to `got`, else `""`.
pub fn did_you_mean<'a>(got: &str, known: impl IntoIterator<Item = &'a str>) -> String {
    known
        .into_iter()
        .map(|k| (strsim::jaro_winkler(got, k), k))
        .filter(|(score, _)| *score > 0.8)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, k)| format!(" (did you mean `{k}`?)"))
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_file_line_col_and_caret() {
        let src = Source { file: "e.yaml".into(), text: "version: 1\nfoo: 2\n".into() };
        let d = src.at(2, 1, "unknown key `foo`");
        assert_eq!(d.to_string(), "e.yaml:2:1: error: unknown key `foo`\n  |\n2 | foo: 2\n  | ^");
    }

    #[test]
    fn suggests_only_close_names() {
        assert_eq!(did_you_mean("sweeep", ["sweep", "report"]), " (did you mean `sweep`?)");
        assert_eq!(did_you_mean("zzz", ["sweep", "report"]), "");
    }

    #[test]
    fn long_lines_are_cut() {
        let src = Source { file: "e.yaml".into(), text: "x".repeat(10_000) };
        assert!(src.at(1, 1, "m").source_line.unwrap().chars().count() <= MAX_SHOWN_LINE + 1);
    }
}
