//! The formula language of declared models (src/model/formula): the lexer and parser (values,
//! precedence, every error with its column, the nesting and length limits), constant folding,
//! the polynomial degree and continuity that decide which certificates a declared model gets, and
//! the compiled stack programs, which must give the same bits as the tree they come from. Each
//! expected value is written out by hand, or is the same arithmetic in Rust.

use mfrl::model::formula::{parse, Bin, Expr, FormulaError, Names, Op, Program, Shape, MAX_TOKENS};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// x, y, z, w are slots 0..4; `mu.S` is slot 4.
fn slot(s: &str) -> Option<usize> {
    ["x", "y", "z", "w", "mu.S"].iter().position(|n| *n == s)
}

fn p(src: &str) -> Expr {
    parse(src, &slot).unwrap_or_else(|e| panic!("`{src}`: {e}"))
}

fn err(src: &str) -> FormulaError {
    match parse(src, &slot) {
        Err(e) => e,
        Ok(e) => panic!("`{src}` parsed as {e:?}"),
    }
}

fn ev(src: &str, env: &[f64]) -> f64 {
    p(src).eval(env)
}

const ENV: [f64; 5] = [2.0, 3.0, 0.25, -1.5, 0.8];

#[test]
fn numbers_lex_as_written() {
    for (src, want) in [
        ("0.5", 0.5),
        (".5", 0.5),
        ("7", 7.0),
        ("1e-3", 1e-3),
        ("1E3", 1e3),
        ("1.5e+2", 150.0),
        ("2.5E-1", 0.25),
        ("12.", 12.0),
    ] {
        assert_eq!(p(src), Expr::Const(want), "{src}");
    }
    // an `e` not followed by a digit is not an exponent: `2e` is the number 2 and a name
    let e = err("2e");
    assert_eq!(
        (e.column, e.message.as_str()),
        (2, "unexpected text after the formula")
    );
    assert_eq!(err("2e+").column, 2);
    let e = err("1.2.3");
    assert_eq!(e.column, 1);
    assert!(
        e.message.contains("`1.2.3` is not a number"),
        "{}",
        e.message
    );
    let e = err("x + 1e999");
    assert_eq!(e.column, 5);
    assert!(e.message.contains("not a finite number"), "{}", e.message);
}

#[test]
fn names_and_operators_lex() {
    assert_eq!(p("mu.S"), Expr::Var(4));
    assert_eq!(p("\tx\n"), Expr::Var(0));
    let r = |s: &str| (s == "_a1.b_2").then_some(7);
    assert_eq!(parse("_a1.b_2", &r), Ok(Expr::Var(7)));
    for bad in ["mu.", "mu..S"] {
        let e = err(bad);
        assert_eq!(e.column, 1, "{bad}");
        assert!(e.message.contains("is not a name"), "{bad}: {}", e.message);
    }
    // the Unicode minus is a minus
    assert_eq!(p("x − y"), p("x - y"));
    // the two-character comparisons, and each single one
    for (src, want) in [
        ("x < y", 1.0),
        ("x <= y", 1.0),
        ("x == y", 0.0),
        ("x >= y", 0.0),
        ("x > y", 0.0),
        ("y<=y", 1.0),
        ("y>=y", 1.0),
        ("y==y", 1.0),
        ("y<y", 0.0),
        ("y>y", 0.0),
        ("y > x", 1.0),
        ("y >= x", 1.0),
    ] {
        assert_eq!(ev(src, &ENV), want, "{src}");
    }
    let e = err("x = y");
    assert_eq!(e.column, 3);
    assert!(e.message.contains("unexpected `=`"), "{}", e.message);
    // columns count characters, not bytes
    assert_eq!(err("−x + q").column, 6);
}

#[test]
fn precedence_and_associativity() {
    for (src, want) in [
        ("1 + 2 * 3", 7.0),
        ("(1 + 2) * 3", 9.0),
        ("2 * 3 ^ 2", 18.0),
        ("-2 ^ 2", -4.0),
        ("--2", 2.0),
        ("1 - 2 - 3", -4.0),
        ("8 / 4 / 2", 1.0),
        ("2 ^ -1", 0.5),
        ("1 < 2 + 3", 1.0),
        ("4 < 2 + 3", 1.0),
        ("6 < 2 + 3", 0.0),
        ("(1 < 2) + 1", 2.0),
        ("1 + 2 * 3 >= 7", 1.0),
        ("x - -y", 5.0),
    ] {
        assert_eq!(ev(src, &ENV), want, "{src}");
    }
}

#[test]
fn unary_minus_binds_looser_than_power_and_tighter_than_products() {
    // (−x)·y and −(x·y) have the same bits, so the trees are compared
    let neg = |e: Expr| Expr::Neg(Box::new(e));
    let bin = |op, a: Expr, b: Expr| Expr::Bin(op, Box::new(a), Box::new(b));
    assert_eq!(p("-x * y"), bin(Bin::Mul, neg(Expr::Var(0)), Expr::Var(1)));
    assert_eq!(p("-x ^ 2"), neg(Expr::PowI(Box::new(Expr::Var(0)), 2)));
    assert_eq!(p("x - -y"), bin(Bin::Sub, Expr::Var(0), neg(Expr::Var(1))));
}

#[test]
fn functions_match_the_standard_library_bit_for_bit() {
    let (x, y, z, w) = (ENV[0], ENV[1], ENV[2], ENV[3]);
    for (src, want) in [
        ("min(x, y)", x.min(y)),
        ("min(y, x)", y.min(x)),
        ("max(x, y)", x.max(y)),
        ("max(w, z)", w.max(z)),
        ("clamp(w, z, x)", w.max(z).min(x)),
        ("clamp(y, z, x)", y.max(z).min(x)),
        ("clamp(z, w, x)", z.max(w).min(x)),
        ("exp(z)", z.exp()),
        ("log(y)", y.ln()),
        ("sqrt(y)", y.sqrt()),
        ("abs(w)", w.abs()),
        ("abs(x)", x),
        ("x^3", x.powi(3)),
        ("y^-2", y.powi(-2)),
        ("y^0", 1.0),
        ("w^64", w.powi(64)),
        ("x^-64", x.powi(-64)),
        ("-w", -w),
        ("x / y - z * w", x / y - z * w),
    ] {
        assert_eq!(ev(src, &ENV).to_bits(), want.to_bits(), "{src}");
    }
}

#[test]
fn errors_name_the_column_and_the_fault() {
    for (src, col, msg) in [
        ("", 1, "empty formula"),
        ("   ", 1, "empty formula"),
        ("x + q", 5, "unknown name `q`"),
        ("foo(x)", 1, "unknown function `foo`"),
        (" x * bar(1)", 6, "unknown function `bar`"),
        ("min(x)", 1, "min takes 2 argument(s), not 1"),
        ("1 + clamp(x, 1)", 5, "clamp takes 3 argument(s), not 2"),
        ("exp(x, y)", 1, "exp takes 1 argument(s), not 2"),
        ("min(x y)", 7, "expected `)` or `,`"),
        ("x + (y", 7, "expected `)`"),
        ("x +", 4, "unexpected end of the formula"),
        ("x )", 3, "unexpected text after the formula"),
        ("x , y", 3, "unexpected text after the formula"),
        ("* x", 1, "expected a number, a name, a function or `(`"),
        ("x < y < 1", 7, "comparisons do not chain"),
        ("(x < y) == (y > x)", 0, ""),
        ("x ^ y", 5, "integer literal between −64 and 64"),
        ("x ^ 0.5", 5, "integer literal"),
        ("x ^ 65", 5, "integer literal"),
        ("x ^ -65", 6, "integer literal"),
        ("x $ y", 3, "unexpected `$`"),
    ] {
        match parse(src, &slot) {
            Ok(_) if col == 0 => {}
            Ok(e) => panic!("`{src}` parsed as {e:?}"),
            Err(e) => {
                assert_eq!(e.column, col, "`{src}`: {e}");
                assert!(e.message.contains(msg), "`{src}`: {e}");
                assert_eq!(e.to_string(), format!("column {}: {}", e.column, e.message));
            }
        }
    }
    // the exponent's bounds are inclusive
    assert_eq!(p("x^64"), Expr::PowI(Box::new(Expr::Var(0)), 64));
    assert_eq!(p("x^-64"), Expr::PowI(Box::new(Expr::Var(0)), -64));
}

#[test]
fn nesting_and_length_limits_are_exact() {
    // each `(` and each unary minus is a level; the formula itself is the first of 64
    let nested = |k: usize| format!("{}x{}", "(".repeat(k), ")".repeat(k));
    assert_eq!(p(&nested(63)), Expr::Var(0));
    let e = err(&nested(64));
    assert!(e.message.contains("nested too deeply (64 levels)"), "{e}");
    assert_eq!(e.column, 65);
    assert_eq!(ev(&format!("{}x", "-".repeat(63)), &ENV), -ENV[0]);
    assert!(err(&format!("{}x", "-".repeat(64)))
        .message
        .contains("nested too deeply"));
    // the limit is on depth, not on count: a level is left when its group ends, so 100 groups,
    // negations or calls side by side parse (each is one level below the formula)
    for (term, value) in [("(x)", 2.0), ("-x", -2.0), ("min(x, 3)", 2.0)] {
        let src = vec![term; 100].join(" + ");
        assert_eq!(ev(&src, &ENV), 100.0 * value, "{src}");
    }
    // a sum at MAX_TOKENS tokens parses; one token more is refused at the first one past it
    let sum = |terms: usize| format!("-1{}", "+1".repeat(terms));
    assert_eq!(MAX_TOKENS, 2000);
    let ok = sum((MAX_TOKENS - 2) / 2);
    assert_eq!(ev(&ok, &ENV), (MAX_TOKENS / 2 - 2) as f64);
    let e = err(&format!("1{}", "+1".repeat(MAX_TOKENS / 2)));
    assert_eq!(e.column, MAX_TOKENS + 1);
    assert!(
        e.message.contains("too long (more than 2000 tokens)"),
        "{e}"
    );
}

#[test]
fn substitution_folds_constants_in_the_written_order() {
    // x, y known; z unknown
    let vals = [Some(2.0), Some(3.0), None];
    let s = p("x * z + y").substitute(&vals);
    let want = Expr::Bin(
        Bin::Add,
        Box::new(Expr::Bin(
            Bin::Mul,
            Box::new(Expr::Const(2.0)),
            Box::new(Expr::Var(2)),
        )),
        Box::new(Expr::Const(3.0)),
    );
    assert_eq!(s, want);
    // every node kind folds when its operands are known
    for (src, want) in [
        ("x - y", -1.0),
        ("x / y", 2.0 / 3.0),
        ("-x", -2.0),
        ("x^-2", 0.25),
        ("max(x, y)", 3.0),
        ("clamp(y, 0, x)", 2.0),
        ("x < y", 1.0),
        ("x >= y", 0.0),
    ] {
        assert_eq!(p(src).substitute(&vals), Expr::Const(want), "{src}");
    }
    // a node with an unknown operand stays, its known parts folded
    assert_eq!(
        p("-(z * (x + y))").substitute(&vals),
        Expr::Neg(Box::new(Expr::Bin(
            Bin::Mul,
            Box::new(Expr::Var(2)),
            Box::new(Expr::Const(5.0))
        )))
    );
    assert_eq!(
        p("(x + y)^2 * z^2").substitute(&vals),
        Expr::Bin(
            Bin::Mul,
            Box::new(Expr::Const(25.0)),
            Box::new(Expr::PowI(Box::new(Expr::Var(2)), 2))
        )
    );
    assert!(
        matches!(p("min(x, z)").substitute(&vals), Expr::Call(_, a) if a[0] == Expr::Const(2.0) && a[1] == Expr::Var(2))
    );
    assert!(
        matches!(p("z < x").substitute(&vals), Expr::Cmp(_, a, b) if *a == Expr::Var(2) && *b == Expr::Const(2.0))
    );
    // a slot past the values is unknown
    assert_eq!(p("w").substitute(&vals), Expr::Var(3));
    // folding keeps the bits: (0.1 + 0.2) + z is not 0.1 + (0.2 + z)
    let f = parse("a + b + z", &|s| {
        ["a", "b", "z"].iter().position(|n| *n == s)
    })
    .unwrap();
    let g = f.substitute(&[Some(0.1), Some(0.2), None]);
    let env = [0.0, 0.0, -0.3];
    assert_eq!(g.eval(&env).to_bits(), ((0.1f64 + 0.2) + -0.3).to_bits());
    assert_ne!(g.eval(&env).to_bits(), (0.1f64 + (0.2 + -0.3)).to_bits());
}

#[test]
fn degree_is_the_polynomial_degree() {
    for (src, want) in [
        ("2", Some(0)),
        ("x", Some(1)),
        ("x + y^2", Some(2)),
        ("x^3 * y - x", Some(4)),
        ("y^2 - x^3", Some(3)),
        ("(x * y)^2", Some(4)),
        ("x / 2", Some(1)),
        ("x / (1 + 2)", Some(1)),
        ("x / y", None),
        ("1 / y", None),
        ("-x^2", Some(2)),
        ("x^0", Some(0)),
        ("2^-1 * x", Some(1)),
        ("x^-1", None),
        ("exp(1) * x", Some(1)),
        ("exp(x)", None),
        ("max(1, 2) * x", Some(1)),
        ("max(1, x)", None),
        ("exp(-1) * x", Some(1)),
        ("exp(2^2) * x", Some(1)),
        ("exp(-x)", None),
        ("exp(x^2)", None),
        ("exp(1 + x)", None),
        ("exp(x + 1)", None),
        ("(1 < 2) * x", Some(1)),
        ("(x < 1)", None),
        ("(1 < x)", None),
        ("exp(1 < 2) * x", Some(1)),
    ] {
        assert_eq!(p(src).degree(), want, "{src}");
    }
}

#[test]
fn continuity_fails_exactly_where_a_comparison_depends_on_the_variables() {
    for (src, want) in [
        ("x", true),
        ("abs(x) + min(x, y) * clamp(y, 0, 1)", true),
        ("(1 < 2) * x", true),
        ("x < 0.5", false),
        ("0.5 < x", false),
        ("x + (x < y)", false),
        ("(x < y) + x", false),
        ("-(x < y)", false),
        ("(x < y)^2", false),
        ("exp(x < y)", false),
        ("max(1, x > y)", false),
        ("max(x > y, 1)", false),
        ("exp(-(1 < x))", false),
    ] {
        assert_eq!(p(src).is_continuous(), want, "{src}");
    }
}

/// Formulas that reach every instruction and every shape of the compiler.
const CORPUS: &[&str] = &[
    "0.5",
    "x",
    "2 * x",
    "1 + 2 * x - 3 * y",
    "x + 2 * y",
    "2 * x + 3 * y - 0.5 * mu.S",
    "x - 2 * y",
    "x * y - 2 * z",
    "x * y + 2 * z",
    "x * y",
    "x - y",
    "x / y",
    "x + y",
    "3 * (x - y)",
    "3 * (x + y)",
    "3 * (x * y)",
    "3 * (x / y)",
    "(x + y) * 3",
    "x / (2 * y)",
    "3 * (x + y + z)",
    "1 + 2 * x * y",
    "-x + y",
    "-(x * y) - z",
    "x^3 - y^-2 * z",
    "min(x, y) + clamp(z, 0, 1) * exp(w)",
    "max(w, z) - abs(w) / sqrt(y) + log(x)",
    "(x < y) * 2 + (x >= y) - (z == z) * (w > z) + (w <= z)",
    "clamp(w, z, x) * min(y, w)",
    "(x + y) * (z + w)",
    "x / (y / (z / w))",
    "x - (y - (z - (w - (x - y))))",
    "x - (y - (z - (w - (x - (y - (z - (w - (x - (y - (z - (w - (x - (y - (z - (w - (x - y))))))))))))))))",
    "x + (y * (z + (w * (x + (y * (z + (w * (x + (y * (z + (w * (x + (y * (z + (w * (x + (y * (z + w * x))))))))))))))))))",
];

fn envs() -> Vec<[f64; 5]> {
    let mut rng = Pcg64::seed_from_u64(20261224);
    let mut out = vec![ENV, [0.0; 5], [1.0, 1.0, 1.0, 1.0, 1.0]];
    for _ in 0..200 {
        let mut e = [0.0; 5];
        for v in &mut e {
            *v = rng.random_range(-4.0..4.0);
        }
        out.push(e);
    }
    out
}

#[test]
fn programs_give_the_trees_bits() {
    for src in CORPUS {
        let e = p(src);
        let prog = e.compile();
        for env in envs() {
            let (a, b) = (e.eval(&env), prog.eval(&env));
            assert!(
                a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
                "`{src}` at {env:?}: tree {a}, program {b} ({:?})",
                prog.ops
            );
        }
    }
}

#[test]
fn programs_have_their_documented_shapes_and_stacks() {
    let shape = |s: &str| p(s).compile().shape;
    assert_eq!(shape("0.5"), Shape::Const(0.5));
    assert_eq!(shape("y"), Shape::Var(1));
    assert_eq!(shape("2 * y"), Shape::MulConstVar(2.0, 1));
    for s in [
        "1 + 2 * x - 3 * y",
        "x + 2 * y",
        "2 * x + 3 * y",
        "x - 2 * y",
    ] {
        assert_eq!(shape(s), Shape::Affine, "{s}");
    }
    assert_eq!(shape("x / (2 * y)"), Shape::BinLeaves(Bin::Div));
    assert_eq!(shape("(x + y) * 3"), Shape::BinLeaves(Bin::Mul));
    assert_eq!(shape("2 - 3 * (x - y)"), Shape::BinLeaves(Bin::Sub));
    for s in [
        "x * y",
        "3 * (x + y + z)",
        "1 + 2 * x * y",
        "-x",
        "(x + y) * (z + w) - 1",
    ] {
        assert_eq!(shape(s), Shape::General, "{s}");
    }
    // the instructions of the fused forms
    let ops = |s: &str| p(s).compile().ops;
    assert_eq!(
        ops("3 * (x - y)"),
        vec![Op::ScaledPair(3.0, Bin::Sub, 0, 1)]
    );
    assert_eq!(ops("x / y"), vec![Op::VarVar(Bin::Div, 0, 1)]);
    // the fused forms also run on the stack machine, when the program starts otherwise
    assert_eq!(
        ops("x * y - 2 * z"),
        vec![Op::VarVar(Bin::Mul, 0, 1), Op::SubMulConstVar(2.0, 2)]
    );
    assert_eq!(shape("x * y - 2 * z"), Shape::General);
    assert_eq!(shape("x * y + 2 * z"), Shape::General);
    assert_eq!(
        ops("1 - 2 * x + 0.5 * y"),
        vec![
            Op::Const(1.0),
            Op::SubMulConstVar(2.0, 0),
            Op::AddMulConstVar(0.5, 1)
        ]
    );
    assert_eq!(
        ops("3 * (x + y + z)"),
        vec![
            Op::VarVar(Bin::Add, 0, 1),
            Op::Var(2),
            Op::Bin(Bin::Add),
            Op::MulConst(3.0)
        ]
    );
    // the stack depth is the deepest the program goes
    let stack = |s: &str| p(s).compile().stack;
    assert_eq!(stack("x"), 1);
    assert_eq!(stack("1 + 2 * x - 3 * y"), 1);
    assert_eq!(stack("(x + y) * (z + w)"), 2);
    assert_eq!(stack("x / (y / (z / w))"), 3);
    assert_eq!(stack("clamp(x, y, z)"), 3);
    // a comparison takes two and gives one
    assert_eq!(stack("x < y"), 2);
    assert_eq!(stack("(x < y) + (z < w)"), 3);
    assert_eq!(stack("clamp(x, y, z) + min(w, x)"), 3);
    assert_eq!(stack("-(-(-(x * y)))"), 1);
    // 4 variables pushed, then x − y in one op
    assert_eq!(stack("x - (y - (z - (w - (x - y))))"), 5);
    // 16 variables pushed, then x − y in one op; and 18 variables, then z and w·x
    assert_eq!(stack(CORPUS[CORPUS.len() - 2]), 17);
    assert_eq!(stack(CORPUS[CORPUS.len() - 1]), 20);
}

#[test]
fn a_hand_built_program_runs_on_the_heap_stack() {
    // deeper than the fixed stacks of 4 and 16: 20 pushes, then 19 additions
    let mut ops: Vec<Op> = (0..20).map(|k| Op::Const(k as f64)).collect();
    ops.extend(std::iter::repeat_n(Op::Bin(Bin::Add), 19));
    let prog = Program {
        ops,
        stack: 20,
        shape: Shape::General,
    };
    assert_eq!(prog.eval(&[]), 190.0);
}

#[test]
fn names_keep_their_first_slot() {
    let mut n = Names::default();
    assert!(n.is_empty());
    assert_eq!(n.add("x"), 0);
    assert_eq!(n.add("y"), 1);
    assert_eq!(n.add("x"), 0);
    assert_eq!((n.len(), n.is_empty()), (2, false));
    assert_eq!((n.get("y"), n.get("z")), (Some(1), None));
}
