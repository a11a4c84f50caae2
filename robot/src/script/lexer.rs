//! URScript's tokens. Line ends are white space to the grammar (a statement ends where the next
//! cannot continue it: `x = 1 y = 2` is two statements, as ur_rtde's own control script relies
//! on), so tokens only carry the line they start on, for error messages. `#` comments run to
//! the end of their line.

use super::ScriptError;

#[derive(Debug, Clone, PartialEq)]
pub enum Token {
    Name(String),
    Int(i64),
    Float(f64),
    Str(String),
    /// An operator or punctuation mark: `+ - * / % ( ) [ ] , : = == != < <= > >=`.
    Mark(&'static str),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Lexeme {
    pub token: Token,
    pub line: usize,
}

/// Two-character marks first, so that `<=` is not read as `<` then `=`.
const MARKS: [&str; 18] = [
    "==", "!=", "<=", ">=", "+", "-", "*", "/", "%", "(", ")", "[", "]", ",", ":", "=", "<", ">",
];

pub fn tokens(text: &str) -> Result<Vec<Lexeme>, ScriptError> {
    let bytes = text.as_bytes();
    let mut out = Vec::new();
    let mut line = 1;
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        match c {
            b'\n' => {
                line += 1;
                i += 1;
            }
            b' ' | b'\t' | b'\r' => i += 1,
            b'#' => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
            }
            b'"' | b'\'' => {
                let start_line = line;
                let mut s: Vec<u8> = Vec::new();
                i += 1;
                loop {
                    let Some(&b) = bytes.get(i) else {
                        return Err(ScriptError::at(start_line, "string not closed"));
                    };
                    i += 1;
                    match b {
                        _ if b == c => break,
                        b'\n' => {
                            return Err(ScriptError::at(
                                start_line,
                                "string not closed on its line",
                            ));
                        }
                        b'\\' => {
                            let escaped = bytes.get(i).copied().unwrap_or(b'\\');
                            i += 1;
                            s.push(match escaped {
                                b'n' => b'\n',
                                b't' => b'\t',
                                other => other,
                            });
                        }
                        _ => s.push(b),
                    }
                }
                out.push(Lexeme {
                    token: Token::Str(String::from_utf8_lossy(&s).into_owned()),
                    line: start_line,
                });
            }
            b'0'..=b'9' | b'.' if c != b'.' || bytes.get(i + 1).is_some_and(u8::is_ascii_digit) => {
                let start = i;
                let mut float = false;
                while i < bytes.len() {
                    match bytes[i] {
                        b'0'..=b'9' => i += 1,
                        b'.' if !float => {
                            float = true;
                            i += 1;
                        }
                        b'e' | b'E'
                            if bytes.get(i + 1).is_some_and(|b| {
                                b.is_ascii_digit()
                                    || ((*b == b'-' || *b == b'+')
                                        && bytes.get(i + 2).is_some_and(u8::is_ascii_digit))
                            }) =>
                        {
                            float = true;
                            i += 2;
                        }
                        _ => break,
                    }
                }
                let text = &text[start..i];
                let token =
                    if float {
                        Token::Float(text.parse().map_err(|_| {
                            ScriptError::at(line, format!("{text:?} is not a number"))
                        })?)
                    } else {
                        match text.parse::<i64>() {
                            Ok(v) => Token::Int(v),
                            Err(_) => Token::Float(text.parse().map_err(|_| {
                                ScriptError::at(line, format!("{text:?} is not a number"))
                            })?),
                        }
                    };
                out.push(Lexeme { token, line });
            }
            b'a'..=b'z' | b'A'..=b'Z' | b'_' => {
                let start = i;
                while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                    i += 1;
                }
                out.push(Lexeme {
                    token: Token::Name(text[start..i].to_string()),
                    line,
                });
            }
            _ => {
                let rest = &text[i..];
                let Some(mark) = MARKS.iter().find(|m| rest.starts_with(**m)) else {
                    let shown = rest.chars().next().unwrap_or(' ');
                    return Err(ScriptError::at(
                        line,
                        format!("unexpected character {shown:?}"),
                    ));
                };
                i += mark.len();
                out.push(Lexeme {
                    token: Token::Mark(mark),
                    line,
                });
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kinds(text: &str) -> Vec<Token> {
        tokens(text)
            .expect("lexes")
            .into_iter()
            .map(|l| l.token)
            .collect()
    }

    #[test]
    fn numbers_names_strings_and_marks() {
        assert_eq!(
            kinds("x = 0.0000000001 + 65536 * 1e-3 # note\n  s = \"a b\""),
            vec![
                Token::Name("x".into()),
                Token::Mark("="),
                Token::Float(1e-10),
                Token::Mark("+"),
                Token::Int(65536),
                Token::Mark("*"),
                Token::Float(1e-3),
                Token::Name("s".into()),
                Token::Mark("="),
                Token::Str("a b".into()),
            ]
        );
        assert_eq!(
            kinds("a>=b>c!=d<=e"),
            vec![
                Token::Name("a".into()),
                Token::Mark(">="),
                Token::Name("b".into()),
                Token::Mark(">"),
                Token::Name("c".into()),
                Token::Mark("!="),
                Token::Name("d".into()),
                Token::Mark("<="),
                Token::Name("e".into()),
            ]
        );
    }

    #[test]
    fn lines_are_counted_and_errors_name_theirs() {
        let t = tokens("a\n\n  b # c\nd").expect("lexes");
        assert_eq!(t.iter().map(|l| l.line).collect::<Vec<_>>(), vec![1, 3, 4]);
        assert_eq!(tokens("x = 1\ny = $").unwrap_err().line, 2);
        assert_eq!(tokens("x = \"open\ny").unwrap_err().line, 1);
    }
}
