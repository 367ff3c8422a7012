//! Scene errors: each names the file, line, column and key, and says what would be valid.

use std::fmt;
use std::ops::Range;

/// One problem in a scene file.
#[derive(Debug, Clone, thiserror::Error)]
pub enum SceneError {
    /// The file is not valid TOML.
    #[error("{message}")]
    Syntax {
        /// Parser message.
        message: String,
        /// Byte range in the source.
        span: Option<Range<usize>>,
    },
    /// A key the engine does not know.
    #[error("unknown key `{key}`{context}")]
    UnknownKey {
        /// The key as written.
        key: String,
        /// Where it was found, e.g. " in \[\[material\]\]" (the enclosing table header).
        context: String,
        /// Byte range of the key.
        span: Option<Range<usize>>,
        /// Closest valid key, if one is close.
        suggestion: Option<String>,
        /// Every valid key at that place.
        valid: Vec<String>,
    },
    /// A key holds a value of the wrong type or a missing required key.
    #[error("{message}")]
    Type {
        /// Parser message.
        message: String,
        /// Byte range.
        span: Option<Range<usize>>,
    },
    /// A value that is well formed but physically or logically wrong.
    #[error("`{key}`: {reason}")]
    Invalid {
        /// Dotted key path, e.g. `material[0].restitution`.
        key: String,
        /// What is wrong and what would be valid.
        reason: String,
        /// Byte range of the value (or key).
        span: Option<Range<usize>>,
    },
}

impl SceneError {
    /// Byte range of the offending text, if known.
    pub fn span(&self) -> Option<Range<usize>> {
        match self {
            SceneError::Syntax { span, .. }
            | SceneError::UnknownKey { span, .. }
            | SceneError::Type { span, .. }
            | SceneError::Invalid { span, .. } => span.clone(),
        }
    }

    /// The key concerned, if any.
    pub fn key(&self) -> Option<&str> {
        match self {
            SceneError::UnknownKey { key, .. } | SceneError::Invalid { key, .. } => Some(key),
            _ => None,
        }
    }

    fn help(&self) -> Option<String> {
        match self {
            SceneError::UnknownKey { suggestion: Some(s), .. } => Some(format!("did you mean `{s}`?")),
            SceneError::UnknownKey { valid, .. } if !valid.is_empty() => {
                Some(format!("valid keys here: {}", valid.iter().map(|v| format!("`{v}`")).collect::<Vec<_>>().join(", ")))
            }
            _ => None,
        }
    }
}

/// All problems found in one scene file, with the text needed to show where they are.
#[derive(Debug, Clone)]
pub struct SceneErrors {
    /// The file as named by the user.
    pub file: String,
    /// The text that was parsed.
    pub source: String,
    /// The problems, in file order where known.
    pub errors: Vec<SceneError>,
}

impl std::error::Error for SceneErrors {}

/// 1-based line and column of a byte offset.
pub fn line_col(src: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(src.len());
    let before = &src[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map(|l| l.chars().count()).unwrap_or(0) + 1;
    (line, col)
}

impl SceneErrors {
    /// Location (line, column) of error `k`, if known.
    pub fn location(&self, k: usize) -> Option<(usize, usize)> {
        self.errors[k].span().map(|s| line_col(&self.source, s.start))
    }
}

impl fmt::Display for SceneErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (k, e) in self.errors.iter().enumerate() {
            if k > 0 {
                writeln!(f)?;
            }
            writeln!(f, "error: {e}")?;
            match e.span() {
                Some(s) => {
                    let (line, col) = line_col(&self.source, s.start);
                    writeln!(f, "  --> {}:{}:{}", self.file, line, col)?;
                    let text = self.source.lines().nth(line - 1).unwrap_or("");
                    let width = self.source[s.clone()].lines().next().map(|l| l.chars().count()).unwrap_or(1).max(1);
                    let pad = " ".repeat(line.to_string().len());
                    // a long line is shown as a window of 100 characters around the column
                    let chars: Vec<char> = text.chars().collect();
                    let from = if chars.len() > 100 { (col - 1).saturating_sub(40).min(chars.len().saturating_sub(100)) } else { 0 };
                    let shown: String = chars.iter().skip(from).take(100).collect();
                    let (pre, post) = (if from > 0 { "..." } else { "" }, if from + 100 < chars.len() { "..." } else { "" });
                    writeln!(f, "{pad} |")?;
                    writeln!(f, "{line} | {pre}{shown}{post}")?;
                    let caret_col = col - 1 - from + pre.len();
                    writeln!(f, "{pad} | {}{}", " ".repeat(caret_col), "^".repeat(width.min(100 - (col - 1 - from).min(99))))?;
                }
                None => writeln!(f, "  --> {}", self.file)?,
            }
            if let Some(h) = e.help() {
                writeln!(f, "  help: {h}")?;
            }
        }
        Ok(())
    }
}
