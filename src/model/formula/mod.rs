//! The formula language of declared models ([`super::declared`]): parsed once, checked, specialised
//! and compiled to flat stack programs.
//!
//! **Syntax.** Numbers (`0.5`, `1e-3`); names (model parameters, noise parameters, `mu.<state>`,
//! `a.<state>.<param>`); `+ − * /`; `^` with an integer literal exponent (`x^2`, `x^-1`);
//! parentheses; `min(x, y)`, `max(x, y)`, `clamp(x, lo, hi)`, `exp`, `log`, `sqrt`, `abs`; one
//! comparison `< <= == >= >` giving 1 or 0. Precedence, loosest first: comparison, `+ −`, `* /`,
//! unary minus, `^`. Nothing else: no loops, no user functions. Errors name the column.
//!
//! **Compilation.** Parameters are constants; for each feedback ã and noise outcome e the action
//! and noise parameters are substituted too, and constants folded, so that what runs is a program
//! in μ alone (a few operations for a typical rate). Folding keeps the order of the arithmetic as
//! written, so a declared model computes the same bits as a hand-written one that follows its
//! formulas.
//!
//! **Analysis.** [`Expr::degree`] is the polynomial degree in μ (∞ for anything else), which decides
//! whether the Lipschitz constants can be certified by the vertex argument; [`Expr::eval_dual`]
//! evaluates value and gradient in interval arithmetic over a box of μ, for the certified bounds of
//! proofs/theorem2.md T9; [`Expr::is_continuous`] is false when a comparison depends on μ.

use std::collections::HashMap;

mod interval;
pub use interval::{IDual, Interval};

/// A parse or name error, with the column (1-based) where it was found.
#[derive(Debug, Clone, PartialEq)]
pub struct FormulaError {
    /// The column.
    pub column: usize,
    /// What is wrong.
    pub message: String,
}

impl std::fmt::Display for FormulaError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "column {}: {}", self.column, self.message)
    }
}

/// The built-in functions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Func {
    /// min(x, y).
    Min,
    /// max(x, y).
    Max,
    /// clamp(x, lo, hi) = min(max(x, lo), hi).
    Clamp,
    /// eˣ.
    Exp,
    /// ln x.
    Log,
    /// √x.
    Sqrt,
    /// |x|.
    Abs,
}

impl Func {
    fn by_name(s: &str) -> Option<(Func, usize)> {
        Some(match s {
            "min" => (Func::Min, 2),
            "max" => (Func::Max, 2),
            "clamp" => (Func::Clamp, 3),
            "exp" => (Func::Exp, 1),
            "log" => (Func::Log, 1),
            "sqrt" => (Func::Sqrt, 1),
            "abs" => (Func::Abs, 1),
            _ => return None,
        })
    }
}

/// A comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cmp {
    /// <
    Lt,
    /// <=
    Le,
    /// ==
    Eq,
    /// >=
    Ge,
    /// >
    Gt,
}

/// A binary arithmetic operator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bin {
    /// +
    Add,
    /// −
    Sub,
    /// *
    Mul,
    /// /
    Div,
}

/// A parsed formula. Names are resolved to [`Expr::Var`] slots by [`parse`]'s resolver.
#[derive(Debug, Clone, PartialEq)]
pub enum Expr {
    /// A number.
    Const(f64),
    /// A variable slot.
    Var(usize),
    /// x op y.
    Bin(Bin, Box<Expr>, Box<Expr>),
    /// −x.
    Neg(Box<Expr>),
    /// x^k.
    PowI(Box<Expr>, i32),
    /// f(args).
    Call(Func, Vec<Expr>),
    /// x cmp y (1 or 0).
    Cmp(Cmp, Box<Expr>, Box<Expr>),
}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Num(f64),
    Name(String),
    Op(&'static str),
    LParen,
    RParen,
    Comma,
}

fn lex(src: &str) -> Result<Vec<(Tok, usize)>, FormulaError> {
    let b: Vec<char> = src.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    let err = |i: usize, m: String| FormulaError {
        column: i + 1,
        message: m,
    };
    while i < b.len() {
        let c = b[i];
        if c.is_whitespace() {
            i += 1;
            continue;
        }
        let start = i;
        if c.is_ascii_digit() || (c == '.' && b.get(i + 1).is_some_and(|d| d.is_ascii_digit())) {
            while i < b.len() && (b[i].is_ascii_digit() || b[i] == '.') {
                i += 1;
            }
            if i < b.len() && (b[i] == 'e' || b[i] == 'E') {
                let mut j = i + 1;
                if j < b.len() && (b[j] == '+' || b[j] == '-') {
                    j += 1;
                }
                if j < b.len() && b[j].is_ascii_digit() {
                    i = j;
                    while i < b.len() && b[i].is_ascii_digit() {
                        i += 1;
                    }
                }
            }
            let s: String = b[start..i].iter().collect();
            let v: f64 = s
                .parse()
                .map_err(|_| err(start, format!("`{s}` is not a number")))?;
            if !v.is_finite() {
                return Err(err(start, format!("`{s}` is not a finite number")));
            }
            out.push((Tok::Num(v), start));
            continue;
        }
        if c.is_ascii_alphabetic() || c == '_' {
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == '_' || b[i] == '.') {
                i += 1;
            }
            let s: String = b[start..i].iter().collect();
            if s.ends_with('.') || s.contains("..") {
                return Err(err(start, format!("`{s}` is not a name")));
            }
            out.push((Tok::Name(s), start));
            continue;
        }
        let two: String = b[i..(i + 2).min(b.len())].iter().collect();
        let op2 = ["<=", ">=", "=="].iter().find(|o| **o == two);
        if let Some(o) = op2 {
            out.push((Tok::Op(o), start));
            i += 2;
            continue;
        }
        let t = match c {
            '+' => Tok::Op("+"),
            '-' | '−' => Tok::Op("-"),
            '*' => Tok::Op("*"),
            '/' => Tok::Op("/"),
            '^' => Tok::Op("^"),
            '<' => Tok::Op("<"),
            '>' => Tok::Op(">"),
            '(' => Tok::LParen,
            ')' => Tok::RParen,
            ',' => Tok::Comma,
            _ => return Err(err(start, format!("unexpected `{c}`"))),
        };
        out.push((t, start));
        i += 1;
    }
    Ok(out)
}

struct Parser<'a> {
    toks: Vec<(Tok, usize)>,
    pos: usize,
    end: usize,
    resolve: &'a dyn Fn(&str) -> Option<usize>,
    depth: usize,
}

impl Parser<'_> {
    fn col(&self) -> usize {
        self.toks.get(self.pos).map_or(self.end, |t| t.1) + 1
    }
    fn err<T>(&self, m: impl Into<String>) -> Result<T, FormulaError> {
        Err(FormulaError {
            column: self.col(),
            message: m.into(),
        })
    }
    fn peek(&self) -> Option<&Tok> {
        self.toks.get(self.pos).map(|t| &t.0)
    }
    fn next(&mut self) -> Option<Tok> {
        let t = self.toks.get(self.pos).map(|t| t.0.clone());
        self.pos += 1;
        t
    }
    fn expect(&mut self, t: Tok, what: &str) -> Result<(), FormulaError> {
        if self.peek() == Some(&t) {
            self.pos += 1;
            Ok(())
        } else {
            self.err(format!("expected {what}"))
        }
    }
    fn guard(&mut self) -> Result<(), FormulaError> {
        self.depth += 1;
        if self.depth > 64 {
            return self.err("the formula is nested too deeply (64 levels)");
        }
        Ok(())
    }
    fn expr(&mut self) -> Result<Expr, FormulaError> {
        self.guard()?;
        let lhs = self.add()?;
        let op = match self.peek() {
            Some(Tok::Op("<")) => Some(Cmp::Lt),
            Some(Tok::Op("<=")) => Some(Cmp::Le),
            Some(Tok::Op("==")) => Some(Cmp::Eq),
            Some(Tok::Op(">=")) => Some(Cmp::Ge),
            Some(Tok::Op(">")) => Some(Cmp::Gt),
            _ => None,
        };
        let out = match op {
            Some(c) => {
                self.pos += 1;
                let rhs = self.add()?;
                if matches!(self.peek(), Some(Tok::Op("<" | "<=" | "==" | ">=" | ">"))) {
                    return self.err("comparisons do not chain: use parentheses");
                }
                Expr::Cmp(c, Box::new(lhs), Box::new(rhs))
            }
            None => lhs,
        };
        self.depth -= 1;
        Ok(out)
    }
    fn add(&mut self) -> Result<Expr, FormulaError> {
        let mut e = self.mul()?;
        loop {
            let op = match self.peek() {
                Some(Tok::Op("+")) => Bin::Add,
                Some(Tok::Op("-")) => Bin::Sub,
                _ => return Ok(e),
            };
            self.pos += 1;
            e = Expr::Bin(op, Box::new(e), Box::new(self.mul()?));
        }
    }
    fn mul(&mut self) -> Result<Expr, FormulaError> {
        let mut e = self.unary()?;
        loop {
            let op = match self.peek() {
                Some(Tok::Op("*")) => Bin::Mul,
                Some(Tok::Op("/")) => Bin::Div,
                _ => return Ok(e),
            };
            self.pos += 1;
            e = Expr::Bin(op, Box::new(e), Box::new(self.unary()?));
        }
    }
    fn unary(&mut self) -> Result<Expr, FormulaError> {
        if self.peek() == Some(&Tok::Op("-")) {
            self.pos += 1;
            self.guard()?;
            let e = Expr::Neg(Box::new(self.unary()?));
            self.depth -= 1;
            return Ok(e);
        }
        self.pow()
    }
    fn pow(&mut self) -> Result<Expr, FormulaError> {
        let base = self.atom()?;
        if self.peek() != Some(&Tok::Op("^")) {
            return Ok(base);
        }
        self.pos += 1;
        let neg = if self.peek() == Some(&Tok::Op("-")) {
            self.pos += 1;
            true
        } else {
            false
        };
        match self.next() {
            Some(Tok::Num(v)) if v.fract() == 0.0 && v.abs() <= 64.0 => {
                let k = v as i32;
                Ok(Expr::PowI(Box::new(base), if neg { -k } else { k }))
            }
            _ => {
                self.pos -= 1;
                self.err("the exponent of ^ must be an integer literal between −64 and 64")
            }
        }
    }
    fn atom(&mut self) -> Result<Expr, FormulaError> {
        let col = self.col();
        match self.next() {
            Some(Tok::Num(v)) => Ok(Expr::Const(v)),
            Some(Tok::LParen) => {
                let e = self.expr()?;
                self.expect(Tok::RParen, "`)`")?;
                Ok(e)
            }
            Some(Tok::Name(n)) => {
                if self.peek() == Some(&Tok::LParen) {
                    let Some((f, arity)) = Func::by_name(&n) else {
                        self.pos -= 1;
                        return Err(FormulaError {
                            column: col,
                            message: format!(
                                "unknown function `{n}`: the functions are min, max, clamp, exp, log, sqrt, abs"
                            ),
                        });
                    };
                    self.pos += 1;
                    let mut args = vec![self.expr()?];
                    while self.peek() == Some(&Tok::Comma) {
                        self.pos += 1;
                        args.push(self.expr()?);
                    }
                    self.expect(Tok::RParen, "`)` or `,`")?;
                    if args.len() != arity {
                        return Err(FormulaError {
                            column: col,
                            message: format!("{n} takes {arity} argument(s), not {}", args.len()),
                        });
                    }
                    return Ok(Expr::Call(f, args));
                }
                match (self.resolve)(&n) {
                    Some(slot) => Ok(Expr::Var(slot)),
                    None => Err(FormulaError {
                        column: col,
                        message: format!("unknown name `{n}`"),
                    }),
                }
            }
            Some(_) => {
                self.pos -= 1;
                self.err("expected a number, a name, a function or `(`")
            }
            None => self.err("unexpected end of the formula"),
        }
    }
}

/// The most tokens a formula may have (the tree is walked recursively: this bounds its depth).
pub const MAX_TOKENS: usize = 2000;

/// Parses `src`, resolving each name to a variable slot with `resolve` (None: unknown name).
pub fn parse(src: &str, resolve: &dyn Fn(&str) -> Option<usize>) -> Result<Expr, FormulaError> {
    let toks = lex(src)?;
    if toks.len() > MAX_TOKENS {
        return Err(FormulaError {
            column: toks[MAX_TOKENS].1 + 1,
            message: format!("the formula is too long (more than {MAX_TOKENS} tokens)"),
        });
    }
    if toks.is_empty() {
        return Err(FormulaError {
            column: 1,
            message: "empty formula".into(),
        });
    }
    let mut p = Parser {
        end: src.chars().count(),
        toks,
        pos: 0,
        resolve,
        depth: 0,
    };
    let e = p.expr()?;
    if p.pos < p.toks.len() {
        return p.err("unexpected text after the formula");
    }
    Ok(e)
}

fn apply_func(f: Func, a: &[f64]) -> f64 {
    match f {
        Func::Min => a[0].min(a[1]),
        Func::Max => a[0].max(a[1]),
        Func::Clamp => a[0].max(a[1]).min(a[2]),
        Func::Exp => a[0].exp(),
        Func::Log => a[0].ln(),
        Func::Sqrt => a[0].sqrt(),
        Func::Abs => a[0].abs(),
    }
}

#[inline(always)]
fn apply_bin(op: Bin, x: f64, y: f64) -> f64 {
    match op {
        Bin::Add => x + y,
        Bin::Sub => x - y,
        Bin::Mul => x * y,
        Bin::Div => x / y,
    }
}

fn apply_cmp(c: Cmp, x: f64, y: f64) -> f64 {
    // the formula's comparison is exact by definition (`==` gives 1 only for equal numbers)
    #[allow(clippy::float_cmp)]
    let b = match c {
        Cmp::Lt => x < y,
        Cmp::Le => x <= y,
        Cmp::Eq => x == y,
        Cmp::Ge => x >= y,
        Cmp::Gt => x > y,
    };
    if b {
        1.0
    } else {
        0.0
    }
}

impl Expr {
    /// Substitutes `values[slot]` for every slot where it is Some, and folds constants (the order
    /// of the remaining arithmetic is kept).
    pub fn substitute(&self, values: &[Option<f64>]) -> Expr {
        match self {
            Expr::Const(v) => Expr::Const(*v),
            Expr::Var(k) => match values.get(*k).copied().flatten() {
                Some(v) => Expr::Const(v),
                None => Expr::Var(*k),
            },
            Expr::Bin(op, a, b) => {
                let (a, b) = (a.substitute(values), b.substitute(values));
                match (&a, &b) {
                    (Expr::Const(x), Expr::Const(y)) => Expr::Const(apply_bin(*op, *x, *y)),
                    _ => Expr::Bin(*op, Box::new(a), Box::new(b)),
                }
            }
            Expr::Neg(a) => match a.substitute(values) {
                Expr::Const(x) => Expr::Const(-x),
                e => Expr::Neg(Box::new(e)),
            },
            Expr::PowI(a, k) => match a.substitute(values) {
                Expr::Const(x) => Expr::Const(x.powi(*k)),
                e => Expr::PowI(Box::new(e), *k),
            },
            Expr::Call(f, args) => {
                let args: Vec<Expr> = args.iter().map(|a| a.substitute(values)).collect();
                if let Some(c) = args
                    .iter()
                    .map(|a| match a {
                        Expr::Const(x) => Some(*x),
                        _ => None,
                    })
                    .collect::<Option<Vec<f64>>>()
                {
                    Expr::Const(apply_func(*f, &c))
                } else {
                    Expr::Call(*f, args)
                }
            }
            Expr::Cmp(c, a, b) => {
                let (a, b) = (a.substitute(values), b.substitute(values));
                match (&a, &b) {
                    (Expr::Const(x), Expr::Const(y)) => Expr::Const(apply_cmp(*c, *x, *y)),
                    _ => Expr::Cmp(*c, Box::new(a), Box::new(b)),
                }
            }
        }
    }

    /// The value with `env[slot]` for every variable.
    pub fn eval(&self, env: &[f64]) -> f64 {
        match self {
            Expr::Const(v) => *v,
            Expr::Var(k) => env[*k],
            Expr::Bin(op, a, b) => apply_bin(*op, a.eval(env), b.eval(env)),
            Expr::Neg(a) => -a.eval(env),
            Expr::PowI(a, k) => a.eval(env).powi(*k),
            Expr::Call(f, args) => {
                let v: Vec<f64> = args.iter().map(|a| a.eval(env)).collect();
                apply_func(*f, &v)
            }
            Expr::Cmp(c, a, b) => apply_cmp(*c, a.eval(env), b.eval(env)),
        }
    }

    /// The polynomial degree in the variables (None: not a polynomial).
    pub fn degree(&self) -> Option<u32> {
        match self {
            Expr::Const(_) => Some(0),
            Expr::Var(_) => Some(1),
            Expr::Bin(Bin::Add | Bin::Sub, a, b) => Some(a.degree()?.max(b.degree()?)),
            Expr::Bin(Bin::Mul, a, b) => Some(a.degree()? + b.degree()?),
            Expr::Bin(Bin::Div, a, b) => (b.degree()? == 0).then_some(a.degree()?),
            Expr::Neg(a) => a.degree(),
            Expr::PowI(a, k) => {
                let d = a.degree()?;
                if *k >= 0 {
                    Some(d * *k as u32)
                } else {
                    (d == 0).then_some(0)
                }
            }
            Expr::Call(..) | Expr::Cmp(..) => self.is_constant().then_some(0),
        }
    }

    fn is_constant(&self) -> bool {
        match self {
            Expr::Const(_) => true,
            Expr::Var(_) => false,
            Expr::Bin(_, a, b) | Expr::Cmp(_, a, b) => a.is_constant() && b.is_constant(),
            Expr::Neg(a) | Expr::PowI(a, _) => a.is_constant(),
            Expr::Call(_, args) => args.iter().all(Expr::is_constant),
        }
    }

    /// Whether the formula is continuous in its variables: false when a comparison depends on
    /// them (min, max, clamp and abs are Lipschitz).
    pub fn is_continuous(&self) -> bool {
        match self {
            Expr::Const(_) | Expr::Var(_) => true,
            Expr::Cmp(_, a, b) => a.is_constant() && b.is_constant(),
            Expr::Bin(_, a, b) => a.is_continuous() && b.is_continuous(),
            Expr::Neg(a) | Expr::PowI(a, _) => a.is_continuous(),
            Expr::Call(_, args) => args.iter().all(Expr::is_continuous),
        }
    }

    /// Compiles to a flat stack program.
    pub fn compile(&self) -> Program {
        let mut ops = Vec::new();
        let mut depth = 0usize;
        let mut max = 0usize;
        self.emit(&mut ops, &mut depth, &mut max);
        let affine = matches!(
            ops.first(),
            Some(Op::Const(_) | Op::Var(_) | Op::MulConstVar(..))
        ) && ops[1..]
            .iter()
            .all(|o| matches!(o, Op::AddMulConstVar(..) | Op::SubMulConstVar(..)));
        let shape = match ops.as_slice() {
            [Op::Const(c)] => Shape::Const(*c),
            [Op::Var(k)] => Shape::Var(*k),
            [Op::MulConstVar(c, k)] => Shape::MulConstVar(*c, *k),
            _ if affine => Shape::Affine,
            [x, y, Op::Bin(b)] if leaf(x) && leaf(y) => Shape::BinLeaves(*b),
            _ => Shape::General,
        };
        Program {
            ops,
            stack: max,
            shape,
        }
    }

    fn emit(&self, ops: &mut Vec<Op>, depth: &mut usize, max: &mut usize) {
        fn push(ops: &mut Vec<Op>, op: Op, depth: &mut usize, max: &mut usize, delta: isize) {
            ops.push(op);
            *depth = (*depth as isize + delta) as usize;
            *max = (*max).max(*depth);
        }
        match self {
            Expr::Const(v) => push(ops, Op::Const(*v), depth, max, 1),
            Expr::Var(k) => push(ops, Op::Var(*k), depth, max, 1),
            Expr::Bin(op, a, b) => {
                // a constant times a variable is the common case of a rate: one op
                if let (Bin::Mul, Expr::Const(c), Expr::Var(k)) = (op, a.as_ref(), b.as_ref()) {
                    return push(ops, Op::MulConstVar(*c, *k), depth, max, 1);
                }
                // x ± c·μ_k (an affine formula, term by term): one op on the top, the same
                // floating-point operations in the same order
                if let (Bin::Add | Bin::Sub, Expr::Bin(Bin::Mul, c, v)) = (op, b.as_ref()) {
                    if let (Expr::Const(c), Expr::Var(k)) = (c.as_ref(), v.as_ref()) {
                        a.emit(ops, depth, max);
                        let fused = if *op == Bin::Add {
                            Op::AddMulConstVar(*c, *k)
                        } else {
                            Op::SubMulConstVar(*c, *k)
                        };
                        return push(ops, fused, depth, max, 0);
                    }
                }
                // μ_i op μ_j: one op
                if let (Expr::Var(i), Expr::Var(j)) = (a.as_ref(), b.as_ref()) {
                    return push(ops, Op::VarVar(*op, *i, *j), depth, max, 1);
                }
                // c·(μ_i op μ_j): one op
                if let (Bin::Mul, Expr::Const(c), Expr::Bin(inner, x, y)) =
                    (op, a.as_ref(), b.as_ref())
                {
                    if let (Expr::Var(i), Expr::Var(j)) = (x.as_ref(), y.as_ref()) {
                        return push(ops, Op::ScaledPair(*c, *inner, *i, *j), depth, max, 1);
                    }
                }
                // c·(x): multiplication is commutative in IEEE arithmetic, so x·c has the same bits
                if let (Bin::Mul, Expr::Const(c)) = (op, a.as_ref()) {
                    b.emit(ops, depth, max);
                    return push(ops, Op::MulConst(*c), depth, max, 0);
                }
                a.emit(ops, depth, max);
                b.emit(ops, depth, max);
                push(ops, Op::Bin(*op), depth, max, -1);
            }
            Expr::Neg(a) => {
                a.emit(ops, depth, max);
                push(ops, Op::Neg, depth, max, 0);
            }
            Expr::PowI(a, k) => {
                a.emit(ops, depth, max);
                push(ops, Op::PowI(*k), depth, max, 0);
            }
            Expr::Call(f, args) => {
                for a in args {
                    a.emit(ops, depth, max);
                }
                push(ops, Op::Call(*f), depth, max, 1 - args.len() as isize);
            }
            Expr::Cmp(c, a, b) => {
                a.emit(ops, depth, max);
                b.emit(ops, depth, max);
                push(ops, Op::Cmp(*c), depth, max, -1);
            }
        }
    }
}

/// One instruction of a [`Program`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Op {
    /// Push a constant.
    Const(f64),
    /// Push a variable.
    Var(usize),
    /// Push c·env\[k\] (a fused constant times a variable).
    MulConstVar(f64, usize),
    /// top ← top + c·env\[k\].
    AddMulConstVar(f64, usize),
    /// top ← top − c·env\[k\].
    SubMulConstVar(f64, usize),
    /// top ← c·top.
    MulConst(f64),
    /// Push env\[i\] op env\[j\].
    VarVar(Bin, usize, usize),
    /// Push c·(env\[i\] op env\[j\]).
    ScaledPair(f64, Bin, usize, usize),
    /// Pop y, x; push x op y.
    Bin(Bin),
    /// Negate the top.
    Neg,
    /// Raise the top to an integer power.
    PowI(i32),
    /// Apply a function to the top arguments.
    Call(Func),
    /// Compare the top two.
    Cmp(Cmp),
}

/// A compiled formula: a flat stack program.
#[derive(Debug, Clone, PartialEq)]
pub struct Program {
    /// The instructions.
    pub ops: Vec<Op>,
    /// The stack depth it needs.
    pub stack: usize,
    /// What the program is, decided once at compile time so that evaluation dispatches once.
    pub shape: Shape,
}

/// An op that pushes one value and reads nothing from the stack.
fn leaf(o: &Op) -> bool {
    matches!(
        o,
        Op::Const(_) | Op::Var(_) | Op::MulConstVar(..) | Op::VarVar(..) | Op::ScaledPair(..)
    )
}

/// The value a [`leaf`] op pushes.
#[inline(always)]
fn leaf_value(o: &Op, env: &[f64]) -> f64 {
    match *o {
        Op::Const(c) => c,
        Op::Var(k) => env[k],
        Op::MulConstVar(c, k) => c * env[k],
        Op::VarVar(b, i, j) => apply_bin(b, env[i], env[j]),
        Op::ScaledPair(c, b, i, j) => c * apply_bin(b, env[i], env[j]),
        _ => unreachable!("a leaf op"),
    }
}

/// The shape of a [`Program`]: the common small cases are evaluated inline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A constant.
    Const(f64),
    /// A variable.
    Var(usize),
    /// c·env\[k\].
    MulConstVar(f64, usize),
    /// c₀ ± c₁μ_i ± … (an accumulator, no stack).
    Affine,
    /// x op y with x and y single pushes (no stack).
    BinLeaves(Bin),
    /// Anything else (the stack machine).
    General,
}

/// The largest stack a program may use (a declared model refuses a formula that needs more: the
/// parser limits nesting to 64, and each level can hold several pending operands).
pub const MAX_STACK: usize = 160;

impl Program {
    /// Runs the program on `env`.
    #[inline(always)]
    pub fn eval(&self, env: &[f64]) -> f64 {
        match self.shape {
            Shape::Const(c) => c,
            Shape::Var(k) => env[k],
            Shape::MulConstVar(c, k) => c * env[k],
            Shape::Affine => self.eval_affine(env),
            Shape::BinLeaves(b) => apply_bin(
                b,
                leaf_value(&self.ops[0], env),
                leaf_value(&self.ops[1], env),
            ),
            Shape::General => self.eval_general(env),
        }
    }

    #[inline(always)]
    fn eval_affine(&self, env: &[f64]) -> f64 {
        let mut acc = match self.ops[0] {
            Op::Const(c) => c,
            Op::Var(k) => env[k],
            Op::MulConstVar(c, k) => c * env[k],
            _ => unreachable!("an affine program starts so"),
        };
        for o in &self.ops[1..] {
            match *o {
                Op::AddMulConstVar(c, k) => acc += c * env[k],
                Op::SubMulConstVar(c, k) => acc -= c * env[k],
                _ => unreachable!("an affine program continues so"),
            }
        }
        acc
    }

    #[inline(never)]
    fn eval_general(&self, env: &[f64]) -> f64 {
        if self.stack <= 4 {
            self.run_fixed::<4>(env)
        } else if self.stack <= 16 {
            self.run_fixed::<16>(env)
        } else {
            let mut st = vec![0.0f64; self.stack];
            self.run(env, &mut st)
        }
    }

    /// The stack machine on a stack of N (≥ the program's depth) on the machine stack.
    #[inline(always)]
    fn run_fixed<const N: usize>(&self, env: &[f64]) -> f64 {
        let mut st = [0.0f64; N];
        self.run(env, &mut st)
    }

    #[inline(always)]
    fn run(&self, env: &[f64], st: &mut [f64]) -> f64 {
        let mut sp = 0usize;
        for op in &self.ops {
            match *op {
                Op::Const(v) => {
                    st[sp] = v;
                    sp += 1;
                }
                Op::Var(k) => {
                    st[sp] = env[k];
                    sp += 1;
                }
                Op::MulConstVar(c, k) => {
                    st[sp] = c * env[k];
                    sp += 1;
                }
                Op::AddMulConstVar(c, k) => st[sp - 1] += c * env[k],
                Op::SubMulConstVar(c, k) => st[sp - 1] -= c * env[k],
                Op::MulConst(c) => st[sp - 1] *= c,
                Op::VarVar(b, i, j) => {
                    st[sp] = apply_bin(b, env[i], env[j]);
                    sp += 1;
                }
                Op::ScaledPair(c, b, i, j) => {
                    st[sp] = c * apply_bin(b, env[i], env[j]);
                    sp += 1;
                }
                Op::Bin(b) => {
                    sp -= 1;
                    st[sp - 1] = apply_bin(b, st[sp - 1], st[sp]);
                }
                Op::Neg => st[sp - 1] = -st[sp - 1],
                Op::PowI(k) => st[sp - 1] = st[sp - 1].powi(k),
                Op::Call(f) => {
                    let n = match f {
                        Func::Min | Func::Max => 2,
                        Func::Clamp => 3,
                        _ => 1,
                    };
                    let v = apply_func(f, &st[sp - n..sp]);
                    sp -= n - 1;
                    st[sp - 1] = v;
                }
                Op::Cmp(c) => {
                    sp -= 1;
                    st[sp - 1] = apply_cmp(c, st[sp - 1], st[sp]);
                }
            }
        }
        st[0]
    }
}

/// The names a formula may use and their slots, built by the model file's loader.
#[derive(Debug, Clone, Default)]
pub struct Names {
    slots: HashMap<String, usize>,
}

impl Names {
    /// Adds a name with the next slot (an existing name keeps its slot).
    pub fn add(&mut self, name: &str) -> usize {
        let n = self.slots.len();
        *self.slots.entry(name.to_string()).or_insert(n)
    }
    /// The slot of `name`.
    pub fn get(&self, name: &str) -> Option<usize> {
        self.slots.get(name).copied()
    }
    /// The number of slots.
    pub fn len(&self) -> usize {
        self.slots.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names() -> impl Fn(&str) -> Option<usize> {
        |s: &str| match s {
            "x" => Some(0),
            "y" => Some(1),
            "mu.S" => Some(2),
            _ => None,
        }
    }

    #[test]
    fn precedence_and_functions() {
        let r = names();
        let e = parse("-x^2 + 3*y - clamp(mu.S, 0, 0.5) / 2", &r).unwrap();
        let env = [2.0, 1.0, 0.8];
        let want = -(2.0f64.powi(2)) + 3.0 - 0.5 / 2.0;
        assert_eq!(e.eval(&env).to_bits(), want.to_bits());
        assert_eq!(e.compile().eval(&env).to_bits(), want.to_bits());
        assert!(
            (parse("(x < y) + (y <= 1) + max(x, y) * min(x, y)", &r)
                .unwrap()
                .eval(&env)
                - 3.0)
                .abs()
                < 1e-15
        );
        assert!(
            (parse("exp(log(x)) + sqrt(abs(-4)) + x^-1", &r)
                .unwrap()
                .eval(&env)
                - 4.5)
                .abs()
                < 1e-15
        );
    }

    #[test]
    fn errors_name_the_column() {
        let r = names();
        let e = parse("x + z", &r).unwrap_err();
        assert_eq!(e.column, 5);
        assert!(e.message.contains("unknown name `z`"));
        assert_eq!(parse("x + (y", &r).unwrap_err().column, 7);
        assert!(parse("x ^ y", &r).unwrap_err().message.contains("integer"));
        assert!(parse("foo(x)", &r)
            .unwrap_err()
            .message
            .contains("unknown function"));
        assert!(parse("min(x)", &r)
            .unwrap_err()
            .message
            .contains("2 argument"));
        assert!(parse("x < y < 1", &r)
            .unwrap_err()
            .message
            .contains("chain"));
        assert!(parse("", &r).is_err() && parse("x $ y", &r).is_err());
    }

    #[test]
    fn degree_and_folding() {
        let r = names();
        let e = parse("x*mu.S + y*mu.S^2", &r).unwrap();
        let s = e.substitute(&[Some(2.0), Some(3.0), None]);
        assert_eq!(s.degree(), Some(2));
        assert!(parse("exp(mu.S)", &r).unwrap().degree().is_none());
        assert_eq!(
            parse("exp(x)*mu.S", &r)
                .unwrap()
                .substitute(&[Some(0.0), None, None])
                .degree(),
            Some(1)
        );
        assert!(!parse("mu.S > 0.5", &r).unwrap().is_continuous());
    }

    #[test]
    fn dual_encloses_value_and_gradient() {
        let r = names();
        let e = parse("x*y + exp(x) - clamp(y, 0, 1)", &r).unwrap();
        let b = [
            Interval::new(0.5, 0.6),
            Interval::new(1.5, 2.0),
            Interval::point(0.0),
        ];
        let d = e.eval_dual(&b, &[0, 1]);
        for (x, y) in [(0.5, 1.5), (0.55, 1.7), (0.6, 2.0)] {
            let v = e.eval(&[x, y, 0.0]);
            assert!(d.v.lo <= v && v <= d.v.hi);
            let gx = y + f64::exp(x);
            assert!(d.g[0].lo <= gx && gx <= d.g[0].hi);
            assert!(d.g[1].lo <= x && x <= d.g[1].hi);
        }
    }
}
