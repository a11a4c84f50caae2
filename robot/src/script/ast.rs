//! A URScript program as the parser reads it: statements with the line each starts on.

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UnaryOp {
    Negate,
    Not,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BinaryOp {
    Or,
    Xor,
    And,
    Equal,
    NotEqual,
    Less,
    LessEqual,
    Greater,
    GreaterEqual,
    Add,
    Subtract,
    Multiply,
    Divide,
    Remainder,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Expr {
    Int(i64),
    Float(f64),
    Bool(bool),
    Str(String),
    Name(String),
    /// `[a, b, ...]`: an array.
    List(Vec<Expr>),
    /// `p[x, y, z, rx, ry, rz]`.
    Pose(Box<[Expr; 6]>),
    Index {
        of: Box<Expr>,
        at: Box<Expr>,
    },
    Call {
        name: String,
        args: Vec<Arg>,
    },
    Unary(UnaryOp, Box<Expr>),
    Binary(BinaryOp, Box<Expr>, Box<Expr>),
    /// `run name()`: starts a thread, its handle the value.
    Run(String),
}

/// A call's argument, by position or by name (`a=1.2`).
#[derive(Debug, Clone, PartialEq)]
pub struct Arg {
    pub name: Option<String>,
    pub value: Expr,
}

/// Where an assignment stores: a variable, or an element of one (`q[0] = 1`).
#[derive(Debug, Clone, PartialEq)]
pub struct Place {
    pub name: String,
    pub indices: Vec<Expr>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Qualifier {
    Global,
    Local,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Function {
    pub name: String,
    /// Each parameter with its default, if it has one.
    pub params: Vec<(String, Option<Expr>)>,
    pub body: Vec<Statement>,
    pub line: usize,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Kind {
    Assign {
        place: Place,
        value: Expr,
        qualifier: Option<Qualifier>,
    },
    Expr(Expr),
    If {
        /// `if` and each `elif`, in order.
        branches: Vec<(Expr, Vec<Statement>)>,
        otherwise: Vec<Statement>,
    },
    While {
        condition: Expr,
        body: Vec<Statement>,
    },
    /// `for i in range(start, stop, step):`, `stop` exclusive.
    For {
        variable: String,
        start: Expr,
        stop: Expr,
        step: Expr,
        body: Vec<Statement>,
    },
    Return(Option<Expr>),
    Break,
    Continue,
    Halt,
    Def(Function),
    Thread(Function),
    Kill(Expr),
    Join(Expr),
    EnterCritical,
    ExitCritical,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Statement {
    pub kind: Kind,
    pub line: usize,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProgramKind {
    /// `def name(): ... end`: replaces the running program.
    Def,
    /// `sec name(): ... end`: runs beside it, no motion or physical time allowed.
    Sec,
    /// Bare statements, run as a program of their own.
    Bare,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Program {
    pub kind: ProgramKind,
    pub name: String,
    pub body: Vec<Statement>,
}
