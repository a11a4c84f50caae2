//! The URScript a pick-and-place cell sends a UR controller, both ways: written by the client
//! from typed instructions, and read back into them, strictly (its round trip is tested and
//! fuzzed; the twin itself runs whatever it is sent in [`crate::script`]'s interpreter). The
//! subset is what the cell needs: `def … end` programs (or one bare statement, as the
//! secondary interface also runs), `movej`, `movel`, `stopj`, the digital outputs, `sleep` and
//! `textmsg`, with list and pose literals and keyword arguments. Anything else is refused with
//! its line.

use std::fmt::Write;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}: {reason}")]
pub struct ScriptError {
    pub line: usize,
    pub reason: String,
}

/// Where a move goes: joint positions (rad) or a pose `p[x, y, z, rx, ry, rz]` (m, rotation
/// vector in rad), either of which `movej` and `movel` take.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Target {
    Joints([f64; 6]),
    Pose([f64; 6]),
}

#[derive(Debug, Clone, PartialEq)]
pub enum Instruction {
    /// Linear in joint space: `a` rad/s², `v` rad/s of the leading axis; `t` s overrides them
    /// when above 0; `r` a blend radius, m.
    MoveJ {
        target: Target,
        a: f64,
        v: f64,
        t: f64,
        r: f64,
    },
    /// Linear in tool space: `a` m/s², `v` m/s.
    MoveL {
        target: Target,
        a: f64,
        v: f64,
        t: f64,
        r: f64,
    },
    /// Decelerate the joints to rest, rad/s².
    StopJ {
        a: f64,
    },
    /// `set_digital_out` (0–9, 8 and 9 being the tool's), `set_standard_digital_out` (0–7) or
    /// `set_tool_digital_out` (0–1).
    DigitalOut {
        bank: OutputBank,
        pin: u8,
        on: bool,
    },
    /// `set_standard_analog_out(n, f)`: output 0–1 at `fraction` of its range, [0, 1] (what
    /// sets a gripper's force on a cell wired that way).
    AnalogOut {
        pin: u8,
        fraction: f64,
    },
    Sleep {
        seconds: f64,
    },
    TextMsg(String),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputBank {
    /// `set_digital_out`: the deprecated call, pins 0–9.
    Digital,
    Standard,
    Tool,
}

impl OutputBank {
    fn function(self) -> &'static str {
        match self {
            OutputBank::Digital => "set_digital_out",
            OutputBank::Standard => "set_standard_digital_out",
            OutputBank::Tool => "set_tool_digital_out",
        }
    }

    fn pins(self) -> u8 {
        match self {
            OutputBank::Digital => 10,
            OutputBank::Standard => 8,
            OutputBank::Tool => 2,
        }
    }
}

/// One program: its name (`None` for a bare statement) and its instructions with their lines.
#[derive(Debug, Clone, PartialEq)]
pub struct Program {
    pub name: Option<String>,
    pub body: Vec<(usize, Instruction)>,
}

const FUNCTIONS: &str = "movej, movel, stopj, set_digital_out, set_standard_digital_out, set_tool_digital_out, set_standard_analog_out, sleep, textmsg";

fn number(v: f64) -> String {
    // Round trips exactly: Rust prints the shortest text that parses back to the same f64.
    if v.is_finite() && v == v.trunc() && v.abs() < 1e15 {
        format!("{v:.1}")
    } else {
        format!("{v}")
    }
}

fn six(v: &[f64; 6]) -> String {
    v.iter().map(|x| number(*x)).collect::<Vec<_>>().join(", ")
}

fn target(t: &Target) -> String {
    match t {
        Target::Joints(q) => format!("[{}]", six(q)),
        Target::Pose(p) => format!("p[{}]", six(p)),
    }
}

fn quoted(s: &str) -> String {
    format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""))
}

impl Instruction {
    /// As one line of URScript.
    pub fn to_script(&self) -> String {
        match self {
            Instruction::MoveJ {
                target: g,
                a,
                v,
                t,
                r,
            } => format!(
                "movej({}, a={}, v={}, t={}, r={})",
                target(g),
                number(*a),
                number(*v),
                number(*t),
                number(*r)
            ),
            Instruction::MoveL {
                target: g,
                a,
                v,
                t,
                r,
            } => format!(
                "movel({}, a={}, v={}, t={}, r={})",
                target(g),
                number(*a),
                number(*v),
                number(*t),
                number(*r)
            ),
            Instruction::StopJ { a } => format!("stopj({})", number(*a)),
            Instruction::DigitalOut { bank, pin, on } => format!(
                "{}({pin}, {})",
                bank.function(),
                if *on { "True" } else { "False" }
            ),
            Instruction::AnalogOut { pin, fraction } => {
                format!("set_standard_analog_out({pin}, {})", number(*fraction))
            }
            Instruction::Sleep { seconds } => format!("sleep({})", number(*seconds)),
            Instruction::TextMsg(s) => format!("textmsg({})", quoted(s)),
        }
    }
}

impl Program {
    /// As the secondary interface takes it: `def NAME():`, the body indented, `end`, and a
    /// final newline (the controller runs a program once it has read its `end` line).
    pub fn to_script(&self) -> String {
        let mut out = String::new();
        match &self.name {
            Some(name) => {
                let _ = writeln!(out, "def {name}():");
                for (_, i) in &self.body {
                    let _ = writeln!(out, "  {}", i.to_script());
                }
                out.push_str("end\n");
            }
            None => {
                for (_, i) in &self.body {
                    let _ = writeln!(out, "{}", i.to_script());
                }
            }
        }
        out
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Token {
    Name(String),
    Number(f64),
    Text(String),
    Open,
    Close,
    OpenList,
    PoseOpen,
    CloseList,
    Comma,
    Equals,
    Colon,
}

fn lex(line: &str, n: usize) -> Result<Vec<Token>, ScriptError> {
    let err = |reason: String| ScriptError { line: n, reason };
    let chars: Vec<char> = line.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        match c {
            '#' => break,
            c if c.is_whitespace() => i += 1,
            '(' | ')' | '[' | ']' | ',' | '=' | ':' => {
                out.push(match c {
                    '(' => Token::Open,
                    ')' => Token::Close,
                    '[' => Token::OpenList,
                    ']' => Token::CloseList,
                    ',' => Token::Comma,
                    '=' => Token::Equals,
                    _ => Token::Colon,
                });
                i += 1;
            }
            '"' | '\'' => {
                let mut s = String::new();
                i += 1;
                loop {
                    match chars.get(i) {
                        None => return Err(err("a string that does not end".into())),
                        Some('\\') => {
                            if let Some(&e) = chars.get(i + 1) {
                                s.push(e);
                            }
                            i += 2;
                        }
                        Some(&q) if q == c => {
                            i += 1;
                            break;
                        }
                        Some(&ch) => {
                            s.push(ch);
                            i += 1;
                        }
                    }
                }
                out.push(Token::Text(s));
            }
            c if c.is_ascii_digit() || c == '-' || c == '+' || c == '.' => {
                let start = i;
                i += 1;
                while i < chars.len()
                    && (chars[i].is_ascii_digit()
                        || chars[i] == '.'
                        || chars[i] == 'e'
                        || chars[i] == 'E'
                        || ((chars[i] == '-' || chars[i] == '+')
                            && matches!(chars[i - 1], 'e' | 'E')))
                {
                    i += 1;
                }
                let text: String = chars[start..i].iter().collect();
                let v: f64 = text
                    .parse()
                    .map_err(|_| err(format!("expected a number, got {text:?}")))?;
                if !v.is_finite() {
                    return Err(err(format!("{text} is not a finite number")));
                }
                out.push(Token::Number(v));
            }
            c if c.is_ascii_alphabetic() || c == '_' => {
                let start = i;
                while i < chars.len() && (chars[i].is_ascii_alphanumeric() || chars[i] == '_') {
                    i += 1;
                }
                let name: String = chars[start..i].iter().collect();
                if name == "p" && chars.get(i) == Some(&'[') {
                    out.push(Token::PoseOpen);
                    i += 1;
                } else {
                    out.push(Token::Name(name));
                }
            }
            other => return Err(err(format!("unexpected character {other:?}"))),
        }
    }
    Ok(out)
}

/// An argument's value.
#[derive(Debug, Clone, PartialEq)]
enum Arg {
    Number(f64),
    Bool(bool),
    Text(String),
    List(Vec<f64>),
    Pose(Vec<f64>),
}

struct Call {
    name: String,
    positional: Vec<Arg>,
    keyword: Vec<(String, Arg)>,
}

fn parse_call(tokens: &[Token], n: usize) -> Result<Call, ScriptError> {
    let err = |reason: String| ScriptError { line: n, reason };
    let mut it = tokens.iter().peekable();
    let Some(Token::Name(name)) = it.next() else {
        return Err(err("expected a function call".into()));
    };
    if it.next() != Some(&Token::Open) {
        return Err(err(format!("expected ( after {name}")));
    }
    let mut call = Call {
        name: name.clone(),
        positional: Vec::new(),
        keyword: Vec::new(),
    };
    let list = |it: &mut std::iter::Peekable<std::slice::Iter<'_, Token>>| {
        let mut values = Vec::new();
        loop {
            match it.next() {
                Some(Token::Number(v)) => values.push(*v),
                Some(Token::CloseList) if values.is_empty() => return Ok(values),
                other => return Err(err(format!("expected a number in a list, got {other:?}"))),
            }
            match it.next() {
                Some(Token::Comma) => {}
                Some(Token::CloseList) => return Ok(values),
                other => return Err(err(format!("expected , or ] in a list, got {other:?}"))),
            }
        }
    };
    if it.peek() == Some(&&Token::Close) {
        it.next();
    } else {
        loop {
            let key = match (it.next(), it.peek()) {
                (Some(Token::Name(k)), Some(Token::Equals)) => {
                    it.next();
                    Some(k.clone())
                }
                (Some(t), _) => {
                    let arg = match t {
                        Token::Number(v) => Arg::Number(*v),
                        Token::Text(s) => Arg::Text(s.clone()),
                        Token::Name(b) if b == "True" => Arg::Bool(true),
                        Token::Name(b) if b == "False" => Arg::Bool(false),
                        Token::OpenList => Arg::List(list(&mut it)?),
                        Token::PoseOpen => Arg::Pose(list(&mut it)?),
                        other => return Err(err(format!("unexpected {other:?} in {name}(…)"))),
                    };
                    if !call.keyword.is_empty() {
                        return Err(err(format!(
                            "{name}: a positional argument after a keyword one"
                        )));
                    }
                    call.positional.push(arg);
                    None
                }
                (None, _) => return Err(err(format!("{name}( is not closed"))),
            };
            if let Some(key) = key {
                let arg = match it.next() {
                    Some(Token::Number(v)) => Arg::Number(*v),
                    other => {
                        return Err(err(format!(
                            "{name}: {key}= expects a number, got {other:?}"
                        )));
                    }
                };
                call.keyword.push((key, arg));
            }
            match it.next() {
                Some(Token::Comma) => {}
                Some(Token::Close) => break,
                None => return Err(err(format!("{name}( is not closed"))),
                Some(other) => {
                    return Err(err(format!("expected , or ) in {name}(…), got {other:?}")));
                }
            }
        }
    }
    if let Some(extra) = it.next() {
        return Err(err(format!("unexpected {extra:?} after {name}(…)")));
    }
    Ok(call)
}

fn instruction(call: Call, n: usize) -> Result<Instruction, ScriptError> {
    let name = call.name.as_str();
    let err = |reason: String| ScriptError { line: n, reason };
    let positional = |k: usize| call.positional.get(k);
    let keyword = |key: &str, k: usize, default: f64| -> Result<f64, ScriptError> {
        match (call.keyword.iter().find(|(n, _)| n == key), positional(k)) {
            (Some((_, Arg::Number(v))), None) | (None, Some(Arg::Number(v))) => Ok(*v),
            (None, None) => Ok(default),
            (Some(_), Some(_)) => Err(err(format!("{name}: {key} given twice"))),
            _ => Err(err(format!("{name}: {key} must be a number"))),
        }
    };
    let known_keywords = |keys: &[&str]| -> Result<(), ScriptError> {
        match call
            .keyword
            .iter()
            .find(|(k, _)| !keys.contains(&k.as_str()))
        {
            Some((k, _)) => Err(err(format!("{name}: no argument {k}"))),
            None => Ok(()),
        }
    };
    let six = |v: &[f64]| -> Result<[f64; 6], ScriptError> {
        <[f64; 6]>::try_from(v)
            .map_err(|_| err(format!("{name}: expected 6 values, got {}", v.len())))
    };
    let at_most = |count: usize| -> Result<(), ScriptError> {
        if call.positional.len() > count {
            Err(err(format!(
                "{name}: at most {count} arguments, got {}",
                call.positional.len()
            )))
        } else {
            Ok(())
        }
    };
    Ok(match name {
        "movej" | "movel" => {
            at_most(5)?;
            known_keywords(&["a", "v", "t", "r"])?;
            let target = match positional(0) {
                Some(Arg::List(q)) => Target::Joints(six(q)?),
                Some(Arg::Pose(p)) => Target::Pose(six(p)?),
                _ => {
                    return Err(err(format!(
                        "{name}: expected joint positions [...] or a pose p[...] first"
                    )));
                }
            };
            let (a0, v0) = if name == "movej" {
                (1.4, 1.05)
            } else {
                (1.2, 0.25)
            };
            let (a, v, t, r) = (
                keyword("a", 1, a0)?,
                keyword("v", 2, v0)?,
                keyword("t", 3, 0.0)?,
                keyword("r", 4, 0.0)?,
            );
            if a <= 0.0 || v <= 0.0 || t < 0.0 || r < 0.0 {
                return Err(err(format!(
                    "{name}: a and v must be above 0, t and r not below, got a={a} v={v} t={t} r={r}"
                )));
            }
            if name == "movej" {
                Instruction::MoveJ { target, a, v, t, r }
            } else {
                Instruction::MoveL { target, a, v, t, r }
            }
        }
        "stopj" => {
            at_most(1)?;
            known_keywords(&["a"])?;
            let a = keyword("a", 0, f64::NAN)?;
            if a.is_nan() || a <= 0.0 {
                return Err(err(format!(
                    "stopj: expected a deceleration above 0, got {a}"
                )));
            }
            Instruction::StopJ { a }
        }
        "set_digital_out" | "set_standard_digital_out" | "set_tool_digital_out" => {
            let bank = match name {
                "set_digital_out" => OutputBank::Digital,
                "set_standard_digital_out" => OutputBank::Standard,
                _ => OutputBank::Tool,
            };
            known_keywords(&[])?;
            match call.positional.as_slice() {
                [Arg::Number(p), Arg::Bool(on)]
                    if *p >= 0.0 && *p == p.trunc() && *p < f64::from(bank.pins()) =>
                {
                    Instruction::DigitalOut {
                        bank,
                        pin: *p as u8,
                        on: *on,
                    }
                }
                _ => {
                    return Err(err(format!(
                        "{name}: expected a pin 0..{} and True or False",
                        bank.pins() - 1
                    )));
                }
            }
        }
        "set_standard_analog_out" => {
            known_keywords(&[])?;
            match call.positional.as_slice() {
                [Arg::Number(p), Arg::Number(f)]
                    if (*p == 0.0 || *p == 1.0) && (0.0..=1.0).contains(f) =>
                {
                    Instruction::AnalogOut {
                        pin: *p as u8,
                        fraction: *f,
                    }
                }
                _ => {
                    return Err(err(
                        "set_standard_analog_out: expected a pin 0..1 and a fraction in [0, 1]"
                            .into(),
                    ));
                }
            }
        }
        "sleep" => {
            at_most(1)?;
            known_keywords(&[])?;
            match positional(0) {
                Some(Arg::Number(s)) if *s >= 0.0 => Instruction::Sleep { seconds: *s },
                _ => return Err(err("sleep: expected seconds, not below 0".into())),
            }
        }
        "textmsg" => {
            known_keywords(&[])?;
            let text: Vec<String> = call
                .positional
                .iter()
                .map(|a| match a {
                    Arg::Text(s) => Ok(s.clone()),
                    Arg::Number(v) => Ok(number(*v)),
                    _ => Err(err("textmsg: expected one or two strings".into())),
                })
                .collect::<Result<_, _>>()?;
            if text.is_empty() || text.len() > 2 {
                return Err(err("textmsg: expected one or two strings".into()));
            }
            Instruction::TextMsg(text.concat())
        }
        other => {
            return Err(err(format!(
                "unknown function {other}: the twin runs {FUNCTIONS}"
            )));
        }
    })
}

/// A script as the secondary interface receives it: one `def NAME(): … end` program, or bare
/// statements, one per line.
pub fn parse(script: &str) -> Result<Program, ScriptError> {
    let mut name = None;
    let mut body = Vec::new();
    let mut ended = false;
    for (k, raw) in script.lines().enumerate() {
        let n = k + 1;
        let tokens = lex(raw, n)?;
        if tokens.is_empty() {
            continue;
        }
        if ended {
            return Err(ScriptError {
                line: n,
                reason: "text after the program's end".into(),
            });
        }
        match tokens.as_slice() {
            [
                Token::Name(d),
                Token::Name(p),
                Token::Open,
                Token::Close,
                Token::Colon,
            ] if d == "def" => {
                if name.is_some() || !body.is_empty() {
                    return Err(ScriptError {
                        line: n,
                        reason: "one program at a time: def inside a program".into(),
                    });
                }
                name = Some(p.clone());
            }
            [Token::Name(e)] if e == "end" => {
                if name.is_none() {
                    return Err(ScriptError {
                        line: n,
                        reason: "end without def".into(),
                    });
                }
                ended = true;
            }
            _ => body.push((n, instruction(parse_call(&tokens, n)?, n)?)),
        }
    }
    if name.is_some() && !ended {
        return Err(ScriptError {
            line: script.lines().count(),
            reason: "the program has no end".into(),
        });
    }
    Ok(Program { name, body })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn a_pick_program_reads_back_as_written() {
        let program = Program {
            name: Some("twinpick_move".into()),
            body: vec![
                (
                    2,
                    Instruction::DigitalOut {
                        bank: OutputBank::Tool,
                        pin: 0,
                        on: false,
                    },
                ),
                (
                    3,
                    Instruction::MoveJ {
                        target: Target::Joints([0.0, -FRAC_PI_2, 1.2, -1.2, -FRAC_PI_2, 0.0]),
                        a: 1.4,
                        v: 0.63,
                        t: 0.0,
                        r: 0.0,
                    },
                ),
                (
                    4,
                    Instruction::MoveL {
                        target: Target::Pose([0.7, -0.1, 0.25, PI, 0.0, 0.0]),
                        a: 1.0,
                        v: 0.15,
                        t: 0.0,
                        r: 0.0,
                    },
                ),
                (5, Instruction::Sleep { seconds: 0.25 }),
                (6, Instruction::TextMsg("picked \"bottle\"".into())),
                (7, Instruction::StopJ { a: 2.0 }),
                (
                    8,
                    Instruction::AnalogOut {
                        pin: 0,
                        fraction: 0.4,
                    },
                ),
            ],
        };
        let text = program.to_script();
        assert!(
            text.starts_with("def twinpick_move():\n") && text.ends_with("end\n"),
            "{text}"
        );
        assert_eq!(parse(&text).unwrap(), program);
    }

    #[test]
    fn defaults_positional_arguments_and_comments_are_read_as_a_controller_does() {
        let p = parse("movel(p[0.5, 0, 0.3, 0, 3.1, 0])  # down\nmovej([0,0,0,0,0,0], 2.0, 1.0)\ntextmsg(\"q \", 3)").unwrap();
        assert_eq!(p.name, None);
        assert_eq!(
            p.body[0].1,
            Instruction::MoveL {
                target: Target::Pose([0.5, 0.0, 0.3, 0.0, 3.1, 0.0]),
                a: 1.2,
                v: 0.25,
                t: 0.0,
                r: 0.0
            }
        );
        assert_eq!(
            p.body[1].1,
            Instruction::MoveJ {
                target: Target::Joints([0.0; 6]),
                a: 2.0,
                v: 1.0,
                t: 0.0,
                r: 0.0
            }
        );
        assert_eq!(p.body[2].1, Instruction::TextMsg("q 3.0".into()));
    }

    #[test]
    fn anything_else_is_refused_with_its_line() {
        let cases = [
            (
                "def p():\n  servoj([0,0,0,0,0,0])\nend\n",
                2,
                "unknown function servoj",
            ),
            ("movej([0,0,0])", 1, "expected 6 values"),
            ("movej([0,0,0,0,0,0], a=-1)", 1, "above 0"),
            ("movej([0,0,0,0,0,0], speed=1)", 1, "no argument speed"),
            ("set_tool_digital_out(2, True)", 1, "pin 0..1"),
            ("def p():\n  sleep(1)\n", 2, "no end"),
            ("end", 1, "end without def"),
            ("textmsg(\"open", 1, "does not end"),
            ("movej([0,0,0,0,0,0]", 1, "not closed"),
            ("x = 3", 1, "expected ( after x"),
            ("def p():\nend\nsleep(1)", 3, "after the program's end"),
            ("stopj()", 1, "deceleration"),
            ("set_standard_analog_out(0, 1.5)", 1, "fraction in [0, 1]"),
        ];
        for (script, line, words) in cases {
            let e = parse(script).expect_err(script);
            assert_eq!(e.line, line, "{script}: {e}");
            assert!(e.reason.contains(words), "{script}: {e}");
        }
    }

    proptest! {
        #[test]
        fn moves_round_trip(q in proptest::array::uniform6(-6.3f64..6.3), a in 0.01f64..10.0, v in 0.01f64..3.0, pose in any::<bool>()) {
            let target = if pose { Target::Pose(q) } else { Target::Joints(q) };
            let i = Instruction::MoveL { target, a, v, t: 0.0, r: 0.0 };
            let back = parse(&i.to_script()).unwrap();
            prop_assert_eq!(&back.body[0].1, &i);
        }

        #[test]
        fn no_text_panics_the_reader(s in "\\PC{0,80}") {
            let _ = parse(&s);
        }
    }
}
