//! The logos lexer, adapted to lalrpop's `(start, token, end)` triples.
//!
//! Numbers follow SPEC §2: `..` is its own token and a number never swallows a
//! `.` that another `.` follows, so `0..8` lexes as `0`, `..`, `8`.

use logos::Logos;
use std::fmt;

#[derive(Logos, Clone, Copy, Debug, PartialEq)]
#[logos(skip r"[ \t\r\n\f\u{feff}]+")]
#[logos(skip(r"//[^\n]*", allow_greedy = true))]
pub enum Tok<'src> {
    #[token("fn")]
    Fn,
    #[token("param")]
    Param,
    #[token("const")]
    Const,
    #[token("let")]
    Let,
    #[token("var")]
    Var,
    #[token("return")]
    Return,
    #[token("if")]
    If,
    #[token("else")]
    Else,
    #[token("for")]
    For,
    #[token("in")]
    In,
    #[token("true")]
    True,
    #[token("false")]
    False,

    #[regex(r"[A-Za-z_][A-Za-z0-9_]*")]
    Ident(&'src str),
    #[regex(r"[0-9]+", priority = 3)]
    Int(&'src str),
    // `1.` only when no second `.` follows (checked in the callback).
    #[regex(r"[0-9]+\.[0-9]+([eE][+-]?[0-9]+)?")]
    #[regex(r"\.[0-9]+([eE][+-]?[0-9]+)?")]
    #[regex(r"[0-9]+[eE][+-]?[0-9]+")]
    Float(&'src str),
    /// `12.` — a float literal unless it is the start of `12..`.
    #[regex(r"[0-9]+\.")]
    TrailingDotFloat(&'src str),

    #[token("/*", block_comment)]
    BlockComment,

    #[token("(")]
    LParen,
    #[token(")")]
    RParen,
    #[token("{")]
    LBrace,
    #[token("}")]
    RBrace,
    #[token(",")]
    Comma,
    #[token(";")]
    Semi,
    #[token(":")]
    Colon,
    #[token("->")]
    Arrow,
    #[token("..")]
    DotDot,
    #[token(".")]
    Dot,
    #[token("?")]
    Question,
    #[token("=")]
    Assign,
    #[token("+=")]
    PlusAssign,
    #[token("-=")]
    MinusAssign,
    #[token("*=")]
    StarAssign,
    #[token("/=")]
    SlashAssign,
    #[token("||")]
    OrOr,
    #[token("&&")]
    AndAnd,
    #[token("==")]
    EqEq,
    #[token("!=")]
    NotEq,
    #[token("<")]
    Lt,
    #[token("<=")]
    Le,
    #[token(">")]
    Gt,
    #[token(">=")]
    Ge,
    #[token("+")]
    Plus,
    #[token("-")]
    Minus,
    #[token("*")]
    Star,
    #[token("/")]
    Slash,
    #[token("%")]
    Percent,
    #[token("!")]
    Bang,
}

/// Skips to the end of a `/* … */` comment (not nested).
fn block_comment<'s>(lex: &mut logos::Lexer<'s, Tok<'s>>) -> logos::FilterResult<(), ()> {
    match lex.remainder().find("*/") {
        Some(end) => {
            lex.bump(end + 2);
            logos::FilterResult::Skip
        }
        None => {
            lex.bump(lex.remainder().len());
            logos::FilterResult::Error(())
        }
    }
}

impl fmt::Display for Tok<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let text = match self {
            Tok::Ident(s) | Tok::Int(s) | Tok::Float(s) | Tok::TrailingDotFloat(s) => s,
            Tok::Fn => "fn",
            Tok::Param => "param",
            Tok::Const => "const",
            Tok::Let => "let",
            Tok::Var => "var",
            Tok::Return => "return",
            Tok::If => "if",
            Tok::Else => "else",
            Tok::For => "for",
            Tok::In => "in",
            Tok::True => "true",
            Tok::False => "false",
            Tok::BlockComment => "/*",
            Tok::LParen => "(",
            Tok::RParen => ")",
            Tok::LBrace => "{",
            Tok::RBrace => "}",
            Tok::Comma => ",",
            Tok::Semi => ";",
            Tok::Colon => ":",
            Tok::Arrow => "->",
            Tok::DotDot => "..",
            Tok::Dot => ".",
            Tok::Question => "?",
            Tok::Assign => "=",
            Tok::PlusAssign => "+=",
            Tok::MinusAssign => "-=",
            Tok::StarAssign => "*=",
            Tok::SlashAssign => "/=",
            Tok::OrOr => "||",
            Tok::AndAnd => "&&",
            Tok::EqEq => "==",
            Tok::NotEq => "!=",
            Tok::Lt => "<",
            Tok::Le => "<=",
            Tok::Gt => ">",
            Tok::Ge => ">=",
            Tok::Plus => "+",
            Tok::Minus => "-",
            Tok::Star => "*",
            Tok::Slash => "/",
            Tok::Percent => "%",
            Tok::Bang => "!",
        };
        f.write_str(text)
    }
}

/// A lexing error at a byte range.
#[derive(Clone, Debug, PartialEq)]
pub struct LexError {
    pub start: usize,
    pub end: usize,
    pub unterminated_comment: bool,
}

/// Lexes all of `source`, splitting `12..` into `12` `..` as the spec asks.
pub fn tokenize(source: &str) -> Result<Vec<(usize, Tok<'_>, usize)>, LexError> {
    let mut out = Vec::new();
    let mut base = 0;
    'restart: while base <= source.len() {
        let rest = source.get(base..).unwrap_or("");
        let mut lex = Tok::lexer(rest);
        while let Some(item) = lex.next() {
            let span = lex.span();
            let (start, end) = (base + span.start, base + span.end);
            match item {
                Ok(Tok::TrailingDotFloat(text)) => {
                    if source.as_bytes().get(end) == Some(&b'.') {
                        // `12..`: the int, then `..`, then lex on after it.
                        let digits = text.get(..text.len() - 1).unwrap_or(text);
                        out.push((start, Tok::Int(digits), end - 1));
                        out.push((end - 1, Tok::DotDot, end + 1));
                        base = end + 1;
                        continue 'restart;
                    }
                    out.push((start, Tok::Float(text), end));
                }
                Ok(tok) => out.push((start, tok, end)),
                Err(()) => {
                    let unterminated = source.get(start..).is_some_and(|s| s.starts_with("/*"));
                    let end = if unterminated {
                        start + 2
                    } else {
                        // One whole character, for a readable caret.
                        start
                            + source
                                .get(start..)
                                .and_then(|s| s.chars().next())
                                .map_or(1, char::len_utf8)
                    };
                    return Err(LexError {
                        start,
                        end,
                        unterminated_comment: unterminated,
                    });
                }
            }
        }
        break;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kinds(src: &str) -> Vec<String> {
        tokenize(src)
            .map(|t| t.into_iter().map(|(_, t, _)| t.to_string()).collect())
            .unwrap_or_else(|e| vec![format!("error at {}", e.start)])
    }

    #[test]
    fn ranges_do_not_swallow_dots() {
        assert_eq!(kinds("0..8"), ["0", "..", "8"]);
        assert_eq!(kinds("1.0..2.5"), ["1.0", "..", "2.5"]);
        assert_eq!(
            kinds("1. .5 2e-3 1.0e3 12"),
            ["1.", ".5", "2e-3", "1.0e3", "12"]
        );
        assert_eq!(kinds("a..b"), ["a", "..", "b"]);
        assert_eq!(kinds("x.y"), ["x", ".", "y"]);
    }

    #[test]
    fn comments_are_skipped() {
        assert_eq!(kinds("a // b\n c /* d \n e */ f"), ["a", "c", "f"]);
        assert_eq!(kinds("a /* open"), ["error at 2"]);
        assert_eq!(kinds("let @"), ["error at 4"]);
    }
}
