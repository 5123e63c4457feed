//! Diagnostics as data, and their rustc-style rendering.
//!
//! Every phase reports [`Diagnostic`]s carrying spans; nothing prints. Spans
//! are byte offsets into one virtual address space: the user's file starts at
//! 0 and each prelude file at its own base ([`PRELUDE_BASE`] and up), so a span
//! alone says which file it points into.

use crate::ir::Span;
use codespan_reporting::diagnostic as cs;
use codespan_reporting::files::SimpleFiles;
use codespan_reporting::term;

/// Where the first prelude file's spans start in the virtual address space.
pub const PRELUDE_BASE: u32 = 1 << 30;

/// How bad a diagnostic is: errors stop compilation, warnings do not.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Severity {
    Error,
    Warning,
}

/// A span with a message, underlined in the rendered source.
#[derive(Clone, Debug, PartialEq)]
pub struct Label {
    pub span: Span,
    pub message: String,
    /// The primary label is the one the `-->` location points at.
    pub primary: bool,
}

/// One error or warning: a message, the spans it points at, help and notes.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    pub severity: Severity,
    /// The headline (`error: <message>`).
    pub message: String,
    /// The first primary label is the diagnostic's location.
    pub labels: Vec<Label>,
    /// Trailing `help: …` lines.
    pub help: Vec<String>,
    /// Trailing `note: …` lines.
    pub notes: Vec<String>,
}

impl Diagnostic {
    /// An error with one primary label.
    pub fn error(message: impl Into<String>, span: Span, label: impl Into<String>) -> Self {
        Diagnostic {
            severity: Severity::Error,
            message: message.into(),
            labels: vec![Label {
                span,
                message: label.into(),
                primary: true,
            }],
            help: Vec::new(),
            notes: Vec::new(),
        }
    }

    /// Adds a secondary label (rendered with `-` underlines).
    pub fn with_secondary(mut self, span: Span, label: impl Into<String>) -> Self {
        self.labels.push(Label {
            span,
            message: label.into(),
            primary: false,
        });
        self
    }

    /// Adds a `help: …` line.
    pub fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help.push(help.into());
        self
    }

    /// Adds a `note: …` line.
    pub fn with_note(mut self, note: impl Into<String>) -> Self {
        self.notes.push(note.into());
        self
    }

    /// The primary span, if any.
    pub fn span(&self) -> Option<Span> {
        self.labels
            .iter()
            .find(|l| l.primary)
            .or(self.labels.first())
            .map(|l| l.span)
    }

    /// Where the primary span is, resolved against the files it points into.
    pub fn location(&self, sources: &SourceMap) -> Option<Location> {
        sources.location(self.span()?)
    }

    /// This diagnostic alone, rendered like rustc (see [`render`]).
    pub fn render(&self, sources: &SourceMap) -> String {
        render(std::slice::from_ref(self), sources)
    }
}

/// A span resolved to its file and 1-based line/column positions, for
/// tools that report diagnostics as data (editors, CI annotations).
///
/// `end_line`/`end_column` is the position just past the span's last
/// character, so a one-character span on column 5 ends at column 6.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// The name the file was compiled under (a prelude file's own name
    /// when the span points into the prelude).
    pub file: String,
    pub line: usize,
    pub column: usize,
    pub end_line: usize,
    pub end_column: usize,
}

/// A source file known to the renderer.
#[derive(Clone, Debug)]
pub struct SourceFile {
    pub name: String,
    pub text: String,
    /// Offset of this file's first byte in the virtual span space.
    pub base: u32,
    /// The byte offset where each line starts, and whether the line is
    /// ASCII (its columns are then byte offsets): a diagnostic's line and
    /// column are a binary search, not a scan from the top of the file
    /// (JSON output of 20,000 errors took a second on that scan).
    lines: Vec<(usize, bool)>,
}

impl SourceFile {
    pub fn new(name: &str, text: &str, base: u32) -> Self {
        let mut lines = Vec::new();
        let mut start = 0;
        for line in text.split_inclusive('\n') {
            lines.push((start, line.is_ascii()));
            start += line.len();
        }
        if lines.is_empty() || text.ends_with('\n') {
            lines.push((start, true));
        }
        SourceFile {
            name: name.to_string(),
            text: text.to_string(),
            base,
            lines,
        }
    }

    /// 1-based line and column (in characters) of byte `offset`.
    fn line_col(&self, offset: usize) -> Option<(usize, usize)> {
        let line = self.lines.partition_point(|&(start, _)| start <= offset);
        let &(start, ascii) = self.lines.get(line.checked_sub(1)?)?;
        let column = if ascii {
            offset - start
        } else {
            self.text.get(start..offset)?.chars().count()
        };
        Some((line, column + 1))
    }
}

/// The files spans can point into: the user's, then the prelude's.
#[derive(Clone, Debug, Default)]
pub struct SourceMap {
    pub files: Vec<SourceFile>,
}

impl SourceMap {
    /// A map holding one file at base 0.
    pub fn new(name: &str, text: &str) -> Self {
        let mut map = SourceMap::default();
        map.add(name, text, 0);
        map
    }

    /// Adds a file whose spans start at `base`.
    pub fn add(&mut self, name: &str, text: &str, base: u32) {
        self.files.push(SourceFile::new(name, text, base));
    }

    /// The file a span points into and the span relative to that file.
    pub fn locate(&self, span: Span) -> Option<(usize, std::ops::Range<usize>)> {
        let (index, file) = self
            .files
            .iter()
            .enumerate()
            .filter(|(_, f)| f.base <= span.start)
            .max_by_key(|(_, f)| f.base)?;
        let start = (span.start - file.base) as usize;
        let end = ((span.end.max(span.start) - file.base) as usize).min(file.text.len());
        Some((index, start.min(end)..end))
    }

    /// Where `span` starts and ends, as 1-based lines and columns (columns
    /// count characters, not bytes); `None` for a span in no known file.
    pub fn location(&self, span: Span) -> Option<Location> {
        let (file, line, column) = self.line_col(span)?;
        let end = Span {
            start: span.end.max(span.start),
            end: span.end.max(span.start),
        };
        let (_, end_line, end_column) = self.line_col(end)?;
        Some(Location {
            file,
            line,
            column,
            end_line,
            end_column,
        })
    }

    /// 1-based line and column (in characters) of a span's start.
    pub fn line_col(&self, span: Span) -> Option<(String, usize, usize)> {
        let (index, range) = self.locate(span)?;
        let file = self.files.get(index)?;
        // An offset inside a character is no place (as before).
        file.text.get(..range.start)?;
        let (line, col) = file.line_col(range.start)?;
        Some((file.name.clone(), line, col))
    }
}

/// The most diagnostics [`render`] writes out; the rest are counted in a
/// closing line. Each rendering repeats its source line, so thousands of
/// errors on one long line would otherwise print gigabytes.
pub const MAX_RENDERED: usize = 100;

/// Once the report is this long, no further diagnostic is rendered (they
/// are counted instead): each repeats its whole source line, and a 1 MiB
/// one-line file with 200 errors printed 105 MB within [`MAX_RENDERED`].
pub const MAX_RENDERED_BYTES: usize = 1 << 20;

/// Renders diagnostics like rustc: `error: …`, `--> file:line:col`, the
/// source line with the span underlined, then help and notes (at most
/// [`MAX_RENDERED`] of them).
pub fn render(diagnostics: &[Diagnostic], sources: &SourceMap) -> String {
    let mut files = SimpleFiles::new();
    let shown: Vec<Printable> = sources
        .files
        .iter()
        .map(|f| Printable::new(&f.text))
        .collect();
    let ids: Vec<usize> = sources
        .files
        .iter()
        .zip(&shown)
        .map(|(f, p)| files.add(f.name.clone(), p.text.clone()))
        .collect();
    let config = term::Config {
        chars: term::Chars::ascii(),
        ..term::Config::default()
    };
    let mut out = String::new();
    let mut shown_count = 0;
    for d in diagnostics.iter().take(MAX_RENDERED) {
        if out.len() >= MAX_RENDERED_BYTES {
            break;
        }
        shown_count += 1;
        let mut diag = match d.severity {
            Severity::Error => cs::Diagnostic::error(),
            Severity::Warning => cs::Diagnostic::warning(),
        }
        .with_message(d.message.clone());
        let mut labels = Vec::new();
        for label in &d.labels {
            if let Some((index, range)) = sources.locate(label.span)
                && let Some(&id) = ids.get(index)
                && let Some(printable) = shown.get(index)
            {
                let range = printable.offset(range.start)..printable.offset(range.end);
                let style = if label.primary {
                    cs::LabelStyle::Primary
                } else {
                    cs::LabelStyle::Secondary
                };
                labels.push(cs::Label::new(style, id, range).with_message(label.message.clone()));
            }
        }
        diag = diag.with_labels(labels);
        let notes: Vec<String> = d
            .help
            .iter()
            .map(|h| format!("help: {h}"))
            .chain(d.notes.iter().map(|n| format!("note: {n}")))
            .collect();
        diag = diag.with_notes(notes);
        match term::emit_into_string(&config, &files, &diag) {
            Ok(text) => out.push_str(&text),
            Err(_) => {
                // A span the files cannot resolve: still say what went wrong.
                out.push_str(&format!("error: {}\n", d.message));
            }
        }
    }
    if let Some(hidden) = diagnostics.len().checked_sub(shown_count)
        && hidden > 0
    {
        out.push_str(&format!(
            "error: {hidden} more diagnostics not shown (only the first {shown_count} are)\n"
        ));
    }
    out
}

/// A source as the terminal is shown it: each control character other
/// than tab and line breaks (NUL, ESC, DEL, C1) becomes a visible
/// replacement one column wide, the Unicode control picture (`␀`, `␛`) or
/// `�`, so the caret line underlines it and no escape sequence from a file
/// reaches the terminal. Spans are byte offsets into the original text;
/// [`Printable::offset`] moves them into this one.
struct Printable {
    text: String,
    /// (offset in the original text, bytes added before it by then).
    shifts: Vec<(usize, usize)>,
}

impl Printable {
    fn new(original: &str) -> Self {
        let mut text = String::with_capacity(original.len());
        let mut shifts = Vec::new();
        let mut added = 0;
        for (at, c) in original.char_indices() {
            let shown = match c {
                '\t' | '\n' | '\r' => c,
                '\u{0}'..='\u{1f}' => char::from_u32(0x2400 + c as u32).unwrap_or('\u{fffd}'),
                '\u{7f}' => '\u{2421}',
                '\u{80}'..='\u{9f}' => '\u{fffd}',
                _ => c,
            };
            text.push(shown);
            if shown != c {
                added += shown.len_utf8() - c.len_utf8();
                shifts.push((at + c.len_utf8(), added));
            }
        }
        Printable { text, shifts }
    }

    /// Where byte `offset` of the original text is in [`Printable::text`].
    fn offset(&self, offset: usize) -> usize {
        let before = self.shifts.partition_point(|&(at, _)| at <= offset);
        let added = before
            .checked_sub(1)
            .and_then(|i| self.shifts.get(i))
            .map_or(0, |&(_, added)| added);
        offset + added
    }
}

/// Edit distance for "did you mean" hints.
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev.get(j).copied().unwrap_or(0) + usize::from(ca != *cb);
            let del = prev.get(j + 1).copied().unwrap_or(0) + 1;
            let ins = cur.get(j).copied().unwrap_or(0) + 1;
            cur.push(sub.min(del).min(ins));
        }
        prev = cur;
    }
    prev.last().copied().unwrap_or(0)
}

/// The closest candidate to `name`, if it is close enough to be a typo.
pub fn suggest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    // One- and two-letter names have too many neighbours to guess from.
    let limit = name.chars().count() / 3;
    candidates
        .into_iter()
        .filter(|c| *c != name)
        .map(|c| (edit_distance(name, c), c))
        .filter(|(d, _)| *d <= limit && *d > 0)
        .min_by_key(|(d, c)| (*d, c.len()))
        .map(|(_, c)| c)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::indexing_slicing)]
mod tests {
    /// The indexed line and column agree with counting from the top of the
    /// file (the old way), at every byte offset of texts with multi-byte
    /// characters, CRLF, empty lines and no final newline.
    #[test]
    fn indexed_line_columns_match_a_scan_from_the_top() {
        fn scan(text: &str, offset: usize) -> Option<(usize, usize)> {
            let before = text.get(..offset)?;
            let line = before.matches('\n').count() + 1;
            let line_start = before.rfind('\n').map_or(0, |i| i + 1);
            Some((line, before.get(line_start..)?.chars().count() + 1))
        }
        for text in [
            "",
            "\n",
            "abc",
            "abc\n",
            "a\r\nbé\n\n→ x\ny",
            "é",
            "\n\nλ = 1;\n  μ\n",
        ] {
            let map = SourceMap::new("t.bump", text);
            for offset in 0..=text.len() {
                let span = Span::new(offset, offset);
                let got = map.line_col(span).map(|(_, l, c)| (l, c));
                assert_eq!(got, scan(text, offset), "{text:?} at {offset}");
            }
        }
    }

    use super::*;

    #[test]
    fn control_characters_are_shown_one_column_wide_and_spans_follow() {
        let original = "a\u{0}b\u{1b}[c\u{7f}\u{85}d\té";
        let shown = Printable::new(original);
        assert_eq!(shown.text, "a\u{2400}b\u{241b}[c\u{2421}\u{fffd}d\té");
        // Every character of the original maps to the same character.
        for (at, c) in original.char_indices() {
            let moved = shown.offset(at);
            let here = shown.text[moved..].chars().next().unwrap();
            let expected = Printable::new(&c.to_string()).text;
            assert_eq!(here.to_string(), expected, "at byte {at}");
        }
        assert_eq!(shown.offset(original.len()), shown.text.len());
    }
}
