//! URScript's grammar, read by recursive descent: a `def` or `sec` program, or bare statements.
//! Blocks open with `:` and close with `end`; indentation and line ends mean nothing to it.

use super::ScriptError;
use super::ast::{
    Arg, BinaryOp, Expr, Function, Kind, Place, Program, ProgramKind, Qualifier, Statement, UnaryOp,
};
use super::lexer::{Lexeme, Token, tokens};

const KEYWORDS: [&str; 25] = [
    "def",
    "sec",
    "thread",
    "end",
    "if",
    "elif",
    "else",
    "while",
    "for",
    "in",
    "return",
    "break",
    "continue",
    "halt",
    "global",
    "local",
    "run",
    "join",
    "kill",
    "enter_critical",
    "exit_critical",
    "and",
    "or",
    "xor",
    "not",
];

pub fn is_keyword(name: &str) -> bool {
    KEYWORDS.contains(&name)
}

/// Reads a whole script.
pub fn parse_program(text: &str) -> Result<Program, ScriptError> {
    let mut p = Parser {
        lexemes: tokens(text)?,
        at: 0,
        depth: 0,
    };
    let program = match p.peek_name() {
        Some(k @ ("def" | "sec")) => {
            let kind = if k == "def" {
                ProgramKind::Def
            } else {
                ProgramKind::Sec
            };
            let f = p.function()?;
            if let Some(l) = p.peek() {
                return Err(ScriptError::at(
                    l.line,
                    format!("{} after the program's end", describe(&l.token)),
                ));
            }
            Program {
                kind,
                name: f.name,
                body: f.body,
            }
        }
        _ => Program {
            kind: ProgramKind::Bare,
            name: "statement".into(),
            body: p.block(&[], 0)?,
        },
    };
    Ok(program)
}

/// How deep expressions and blocks may nest: far past any real program, and short of the
/// reader's own stack.
const MAX_DEPTH: usize = 200;

struct Parser {
    lexemes: Vec<Lexeme>,
    at: usize,
    depth: usize,
}

fn describe(t: &Token) -> String {
    match t {
        Token::Name(n) => format!("`{n}`"),
        Token::Int(v) => format!("`{v}`"),
        Token::Float(v) => format!("`{v}`"),
        Token::Str(s) => format!("the string {s:?}"),
        Token::Mark(m) => format!("`{m}`"),
    }
}

impl Parser {
    fn peek(&self) -> Option<&Lexeme> {
        self.lexemes.get(self.at)
    }

    fn peek_at(&self, ahead: usize) -> Option<&Token> {
        self.lexemes.get(self.at + ahead).map(|l| &l.token)
    }

    fn peek_name(&self) -> Option<&str> {
        match self.peek_at(0) {
            Some(Token::Name(n)) => Some(n),
            _ => None,
        }
    }

    fn peek_mark(&self, mark: &str) -> bool {
        matches!(self.peek_at(0), Some(Token::Mark(m)) if *m == mark)
    }

    /// The line of the next token, or of the last one at the end.
    fn line(&self) -> usize {
        self.peek().or(self.lexemes.last()).map_or(1, |l| l.line)
    }

    fn next(&mut self) -> Option<Lexeme> {
        let l = self.lexemes.get(self.at).cloned();
        self.at += usize::from(l.is_some());
        l
    }

    fn unexpected(&self, wanted: &str) -> ScriptError {
        match self.peek() {
            Some(l) => ScriptError::at(
                l.line,
                format!("expected {wanted}, found {}", describe(&l.token)),
            ),
            None => ScriptError::at(self.line(), format!("expected {wanted}, found the end")),
        }
    }

    fn expect_mark(&mut self, mark: &str) -> Result<(), ScriptError> {
        if self.peek_mark(mark) {
            self.at += 1;
            Ok(())
        } else {
            Err(self.unexpected(&format!("`{mark}`")))
        }
    }

    fn expect_keyword(&mut self, word: &str) -> Result<(), ScriptError> {
        if self.peek_name() == Some(word) {
            self.at += 1;
            Ok(())
        } else {
            Err(self.unexpected(&format!("`{word}`")))
        }
    }

    /// A name that is not a keyword.
    fn identifier(&mut self) -> Result<String, ScriptError> {
        match self.peek_name() {
            Some(n) if !is_keyword(n) => {
                let n = n.to_string();
                self.at += 1;
                Ok(n)
            }
            _ => Err(self.unexpected("a name")),
        }
    }

    /// Statements up to one of `until` (not consumed) or the end of the text; `opened` is the
    /// line of what the block belongs to, for the error when its `end` never comes.
    fn block(&mut self, until: &[&str], opened: usize) -> Result<Vec<Statement>, ScriptError> {
        let mut body = Vec::new();
        loop {
            match self.peek_name() {
                Some(n) if until.contains(&n) => return Ok(body),
                _ => {}
            }
            if self.peek().is_none() {
                if until.is_empty() {
                    return Ok(body);
                }
                return Err(ScriptError::at(
                    opened,
                    format!(
                        "no `end` for the block opened here (expected {})",
                        until.join(" or ")
                    ),
                ));
            }
            body.push(self.statement()?);
        }
    }

    /// `name(params): body end`, after `def`, `sec` or `thread`.
    fn function(&mut self) -> Result<Function, ScriptError> {
        let line = self.line();
        self.next();
        let name = self.identifier()?;
        self.expect_mark("(")?;
        let mut params = Vec::new();
        if !self.peek_mark(")") {
            loop {
                let p = self.identifier()?;
                let default = if self.peek_mark("=") {
                    self.at += 1;
                    Some(self.expr()?)
                } else {
                    None
                };
                params.push((p, default));
                if self.peek_mark(",") {
                    self.at += 1;
                } else {
                    break;
                }
            }
        }
        self.expect_mark(")")?;
        self.expect_mark(":")?;
        let body = self.block(&["end"], line)?;
        self.expect_keyword("end")?;
        Ok(Function {
            name,
            params,
            body,
            line,
        })
    }

    fn statement(&mut self) -> Result<Statement, ScriptError> {
        self.nest()?;
        let s = self.statement_inner();
        self.depth -= 1;
        s
    }

    fn nest(&mut self) -> Result<(), ScriptError> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            self.depth -= 1;
            return Err(ScriptError::at(
                self.line(),
                format!("nested deeper than {MAX_DEPTH} levels"),
            ));
        }
        Ok(())
    }

    fn statement_inner(&mut self) -> Result<Statement, ScriptError> {
        let line = self.line();
        let word = self.peek_name().map(str::to_string);
        let kind = match word.as_deref() {
            Some("def") => Kind::Def(self.function()?),
            Some("thread") => Kind::Thread(self.function()?),
            Some("sec") => {
                return Err(ScriptError::at(
                    line,
                    "a secondary program is a script of its own, not a statement",
                ));
            }
            Some("if") => {
                self.at += 1;
                let mut branches = Vec::new();
                let condition = self.expr()?;
                self.expect_mark(":")?;
                branches.push((condition, self.block(&["elif", "else", "end"], line)?));
                let mut otherwise = Vec::new();
                loop {
                    match self.peek_name() {
                        Some("elif") => {
                            self.at += 1;
                            let condition = self.expr()?;
                            self.expect_mark(":")?;
                            branches.push((condition, self.block(&["elif", "else", "end"], line)?));
                        }
                        Some("else") => {
                            self.at += 1;
                            self.expect_mark(":")?;
                            otherwise = self.block(&["end"], line)?;
                        }
                        _ => break,
                    }
                }
                self.expect_keyword("end")?;
                Kind::If {
                    branches,
                    otherwise,
                }
            }
            Some("while") => {
                self.at += 1;
                let condition = self.expr()?;
                self.expect_mark(":")?;
                let body = self.block(&["end"], line)?;
                self.expect_keyword("end")?;
                Kind::While { condition, body }
            }
            Some("for") => {
                self.at += 1;
                let variable = self.identifier()?;
                self.expect_keyword("in")?;
                if self.peek_name() != Some("range") {
                    return Err(self.unexpected("`range(...)`"));
                }
                self.at += 1;
                let args = self.call_args()?;
                if args.iter().any(|a| a.name.is_some()) || args.is_empty() || args.len() > 3 {
                    return Err(ScriptError::at(
                        line,
                        "range takes one to three arguments by position: (stop), (start, stop) or (start, stop, step)",
                    ));
                }
                let mut values: Vec<Expr> = args.into_iter().map(|a| a.value).collect();
                let (start, stop, step) = match values.len() {
                    1 => (Expr::Int(0), values.remove(0), Expr::Int(1)),
                    2 => {
                        let stop = values.remove(1);
                        (values.remove(0), stop, Expr::Int(1))
                    }
                    _ => {
                        let step = values.remove(2);
                        let stop = values.remove(1);
                        (values.remove(0), stop, step)
                    }
                };
                self.expect_mark(":")?;
                let body = self.block(&["end"], line)?;
                self.expect_keyword("end")?;
                Kind::For {
                    variable,
                    start,
                    stop,
                    step,
                    body,
                }
            }
            Some("return") => {
                self.at += 1;
                // The value must start on the return's own line: line ends are otherwise white
                // space, and `return` before `end` has none.
                let has_value = self.peek().is_some_and(|l| {
                    l.line == line
                        && !matches!(&l.token, Token::Name(n) if is_keyword(n) && !matches!(n.as_str(), "not" | "run"))
                });
                Kind::Return(if has_value { Some(self.expr()?) } else { None })
            }
            Some(w @ ("break" | "continue" | "halt" | "enter_critical" | "exit_critical")) => {
                self.at += 1;
                match w {
                    "break" => Kind::Break,
                    "continue" => Kind::Continue,
                    "halt" => Kind::Halt,
                    "enter_critical" => Kind::EnterCritical,
                    _ => Kind::ExitCritical,
                }
            }
            Some(w @ ("global" | "local")) => {
                self.at += 1;
                let qualifier = if w == "global" {
                    Qualifier::Global
                } else {
                    Qualifier::Local
                };
                let name = self.identifier()?;
                self.expect_mark("=")?;
                Kind::Assign {
                    place: Place {
                        name,
                        indices: Vec::new(),
                    },
                    value: self.expr()?,
                    qualifier: Some(qualifier),
                }
            }
            Some(w @ ("kill" | "join")) => {
                self.at += 1;
                let handle = self.expr()?;
                if w == "kill" {
                    Kind::Kill(handle)
                } else {
                    Kind::Join(handle)
                }
            }
            Some(w @ ("end" | "elif" | "else" | "in")) => {
                return Err(ScriptError::at(
                    line,
                    format!("`{w}` with nothing open to close"),
                ));
            }
            _ => {
                let target = self.expr()?;
                if self.peek_mark("=") {
                    self.at += 1;
                    let place = place_of(target).ok_or_else(|| {
                        ScriptError::at(
                            line,
                            "only a variable or an element of one can be assigned",
                        )
                    })?;
                    Kind::Assign {
                        place,
                        value: self.expr()?,
                        qualifier: None,
                    }
                } else {
                    Kind::Expr(target)
                }
            }
        };
        Ok(Statement { kind, line })
    }

    fn call_args(&mut self) -> Result<Vec<Arg>, ScriptError> {
        self.expect_mark("(")?;
        let mut args = Vec::new();
        if !self.peek_mark(")") {
            loop {
                let named = match (self.peek_at(0), self.peek_at(1)) {
                    (Some(Token::Name(n)), Some(Token::Mark("="))) if !is_keyword(n) => {
                        Some(n.clone())
                    }
                    _ => None,
                };
                if named.is_some() {
                    self.at += 2;
                }
                args.push(Arg {
                    name: named,
                    value: self.expr()?,
                });
                if self.peek_mark(",") {
                    self.at += 1;
                } else {
                    break;
                }
            }
        }
        self.expect_mark(")")?;
        Ok(args)
    }

    fn expr(&mut self) -> Result<Expr, ScriptError> {
        self.nest()?;
        let e = self.or_expr();
        self.depth -= 1;
        e
    }

    fn or_expr(&mut self) -> Result<Expr, ScriptError> {
        let mut left = self.and_expr()?;
        loop {
            let op = match self.peek_name() {
                Some("or") => BinaryOp::Or,
                Some("xor") => BinaryOp::Xor,
                _ => return Ok(left),
            };
            self.at += 1;
            left = Expr::Binary(op, Box::new(left), Box::new(self.and_expr()?));
        }
    }

    fn and_expr(&mut self) -> Result<Expr, ScriptError> {
        let mut left = self.not_expr()?;
        while self.peek_name() == Some("and") {
            self.at += 1;
            left = Expr::Binary(BinaryOp::And, Box::new(left), Box::new(self.not_expr()?));
        }
        Ok(left)
    }

    fn not_expr(&mut self) -> Result<Expr, ScriptError> {
        if self.peek_name() == Some("not") {
            self.at += 1;
            self.nest()?;
            let inner = self.not_expr();
            self.depth -= 1;
            return Ok(Expr::Unary(UnaryOp::Not, Box::new(inner?)));
        }
        self.comparison()
    }

    fn comparison(&mut self) -> Result<Expr, ScriptError> {
        let mut left = self.additive()?;
        loop {
            let op = match self.peek_at(0) {
                Some(Token::Mark("==")) => BinaryOp::Equal,
                Some(Token::Mark("!=")) => BinaryOp::NotEqual,
                Some(Token::Mark("<")) => BinaryOp::Less,
                Some(Token::Mark("<=")) => BinaryOp::LessEqual,
                Some(Token::Mark(">")) => BinaryOp::Greater,
                Some(Token::Mark(">=")) => BinaryOp::GreaterEqual,
                _ => return Ok(left),
            };
            self.at += 1;
            left = Expr::Binary(op, Box::new(left), Box::new(self.additive()?));
        }
    }

    fn additive(&mut self) -> Result<Expr, ScriptError> {
        let mut left = self.term()?;
        loop {
            let op = match self.peek_at(0) {
                Some(Token::Mark("+")) => BinaryOp::Add,
                Some(Token::Mark("-")) => BinaryOp::Subtract,
                _ => return Ok(left),
            };
            self.at += 1;
            left = Expr::Binary(op, Box::new(left), Box::new(self.term()?));
        }
    }

    fn term(&mut self) -> Result<Expr, ScriptError> {
        let mut left = self.unary()?;
        loop {
            let op = match self.peek_at(0) {
                Some(Token::Mark("*")) => BinaryOp::Multiply,
                Some(Token::Mark("/")) => BinaryOp::Divide,
                Some(Token::Mark("%")) => BinaryOp::Remainder,
                _ => return Ok(left),
            };
            self.at += 1;
            left = Expr::Binary(op, Box::new(left), Box::new(self.unary()?));
        }
    }

    fn unary(&mut self) -> Result<Expr, ScriptError> {
        if self.peek_mark("-") || self.peek_mark("+") {
            let negate = self.peek_mark("-");
            self.at += 1;
            self.nest()?;
            let inner = self.unary();
            self.depth -= 1;
            return Ok(match inner? {
                e if !negate => e,
                Expr::Int(v) => Expr::Int(v.wrapping_neg()),
                Expr::Float(v) => Expr::Float(-v),
                other => Expr::Unary(UnaryOp::Negate, Box::new(other)),
            });
        }
        let mut e = self.primary()?;
        while self.peek_mark("[") {
            self.at += 1;
            let at = self.expr()?;
            self.expect_mark("]")?;
            e = Expr::Index {
                of: Box::new(e),
                at: Box::new(at),
            };
        }
        Ok(e)
    }

    /// The elements of `[...]`, after the `[`.
    fn elements(&mut self) -> Result<Vec<Expr>, ScriptError> {
        let mut items = Vec::new();
        if !self.peek_mark("]") {
            loop {
                items.push(self.expr()?);
                if self.peek_mark(",") {
                    self.at += 1;
                } else {
                    break;
                }
            }
        }
        self.expect_mark("]")?;
        Ok(items)
    }

    fn primary(&mut self) -> Result<Expr, ScriptError> {
        let line = self.line();
        let Some(l) = self.peek().cloned() else {
            return Err(self.unexpected("an expression"));
        };
        match l.token {
            Token::Int(v) => {
                self.at += 1;
                Ok(Expr::Int(v))
            }
            Token::Float(v) => {
                self.at += 1;
                Ok(Expr::Float(v))
            }
            Token::Str(s) => {
                self.at += 1;
                Ok(Expr::Str(s))
            }
            Token::Mark("(") => {
                self.at += 1;
                let e = self.expr()?;
                self.expect_mark(")")?;
                Ok(e)
            }
            Token::Mark("[") => {
                self.at += 1;
                Ok(Expr::List(self.elements()?))
            }
            Token::Name(n) if n == "True" || n == "False" => {
                self.at += 1;
                Ok(Expr::Bool(n == "True"))
            }
            Token::Name(n) if n == "run" => {
                self.at += 1;
                let name = self.identifier()?;
                let args = self.call_args()?;
                if !args.is_empty() {
                    return Err(ScriptError::at(line, "a thread takes no arguments"));
                }
                Ok(Expr::Run(name))
            }
            Token::Name(n) if !is_keyword(&n) => {
                self.at += 1;
                if self.peek_mark("(") {
                    let args = self.call_args()?;
                    return Ok(Expr::Call { name: n, args });
                }
                // `p[...]` of six is a pose; of one, an element of a variable named `p`.
                if n == "p" && self.peek_mark("[") {
                    self.at += 1;
                    let items = self.elements()?;
                    return match <[Expr; 6]>::try_from(items) {
                        Ok(six) => Ok(Expr::Pose(Box::new(six))),
                        Err(items) if items.len() == 1 => Ok(Expr::Index {
                            of: Box::new(Expr::Name(n)),
                            at: Box::new(items.into_iter().next().unwrap_or(Expr::Int(0))),
                        }),
                        Err(items) => Err(ScriptError::at(
                            line,
                            format!("a pose has six elements, this one {}", items.len()),
                        )),
                    };
                }
                Ok(Expr::Name(n))
            }
            _ => Err(self.unexpected("an expression")),
        }
    }
}

fn place_of(target: Expr) -> Option<Place> {
    match target {
        Expr::Name(name) => Some(Place {
            name,
            indices: Vec::new(),
        }),
        Expr::Index { of, at } => {
            let mut place = place_of(*of)?;
            place.indices.push(*at);
            Some(place)
        }
        _ => None,
    }
}
