//! A model file's TOML parsed into a [`Spec`], before compilation, one function per section of
//! the file in the order they are read: the top-level keys, `name`, `states`, `[params]`,
//! `[noise]`, `[actions]`, `gamma` or `discount`, `[dynamics]` (its kind, Δt, scheme and
//! formulas, then their order and completeness), `[reward]`, `starts`. Each checks its names,
//! types, list lengths and probabilities and names the file and the key in its errors; the first
//! error in that order is the one returned. Formulas are parsed here ([`formula::parse`]) against
//! the slots μ (0..d), then the parameters, the noise parameters and the action parameters.

use super::{merr, Kind};
use crate::error::{Error, Result};
use crate::model::cyber::Scheme;
use crate::model::formula::{self, Expr};
use crate::simplex::MAX_STATES;

/// Where a formula goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Target {
    /// next.<y>
    Next(usize),
    /// P.<x>.<y> or rate.<x>.<y>
    Entry(usize, usize),
}

#[derive(Debug, Clone)]
pub(super) struct Formula {
    pub(super) key: String,
    pub(super) target: Target,
    pub(super) expr: Expr,
}

/// The parsed file, before compilation (kept to rebuild under overrides).
#[derive(Debug, Clone)]
pub(super) struct Spec {
    pub(super) origin: String,
    pub(super) name: String,
    pub(super) states: Vec<String>,
    pub(super) gamma: Option<f64>,
    pub(super) discount: Option<f64>,
    pub(super) kind: Kind,
    pub(super) dt: f64,
    pub(super) dt_given: bool,
    pub(super) scheme: Scheme,
    /// Slot values of the parameters (slots d..d+P).
    pub(super) params: Vec<f64>,
    /// Noise parameters: names and values per outcome (slots after the parameters).
    pub(super) noise: Vec<(String, Vec<f64>)>,
    pub(super) probs: Vec<f64>,
    /// Per state: its action parameters (name, values per option).
    pub(super) actions: Vec<Vec<(String, Vec<f64>)>>,
    pub(super) formulas: Vec<Formula>,
    pub(super) reward: Formula,
    pub(super) reward_is_cost: bool,
    pub(super) starts: Option<Vec<Vec<f64>>>,
    /// `[robust]`: the ambiguity set on the noise law, if declared.
    pub(super) robust: Option<super::RobustDecl>,
}

fn is_ident(s: &str) -> bool {
    let mut c = s.chars();
    matches!(c.next(), Some(x) if x.is_ascii_alphabetic() || x == '_')
        && c.all(|x| x.is_ascii_alphanumeric() || x == '_')
}

const RESERVED: [&str; 9] = [
    "mu", "a", "min", "max", "clamp", "exp", "log", "sqrt", "abs",
];

fn number(origin: &str, key: &str, v: &toml::Value) -> Result<f64> {
    let x = match v {
        toml::Value::Integer(i) => *i as f64,
        toml::Value::Float(f) => *f,
        _ => {
            return Err(merr(
                origin,
                key,
                format!("expected a number, found {}", v.type_str()),
            ))
        }
    };
    if !x.is_finite() {
        return Err(merr(origin, key, format!("{x} is not a finite number")));
    }
    Ok(x)
}

fn number_list(origin: &str, key: &str, v: &toml::Value) -> Result<Vec<f64>> {
    let arr = v.as_array().ok_or_else(|| {
        merr(
            origin,
            key,
            format!("expected a list of numbers, found {}", v.type_str()),
        )
    })?;
    if arr.is_empty() {
        return Err(merr(origin, key, "the list is empty"));
    }
    arr.iter()
        .enumerate()
        .map(|(i, x)| number(origin, &format!("{key}[{i}]"), x))
        .collect()
}

fn table<'a>(origin: &str, key: &str, v: &'a toml::Value) -> Result<&'a toml::Table> {
    v.as_table().ok_or_else(|| {
        merr(
            origin,
            key,
            format!("expected a table, found {}", v.type_str()),
        )
    })
}

fn formula_text(origin: &str, key: &str, v: &toml::Value) -> Result<String> {
    match v {
        toml::Value::String(s) => Ok(s.clone()),
        toml::Value::Integer(_) | toml::Value::Float(_) => Ok(number(origin, key, v)?.to_string()),
        _ => Err(merr(
            origin,
            key,
            format!(
                "expected a formula (a string) or a number, found {}",
                v.type_str()
            ),
        )),
    }
}

fn unknown_keys(origin: &str, section: &str, t: &toml::Table, allowed: &[&str]) -> Result<()> {
    for k in t.keys() {
        if !allowed.contains(&k.as_str()) {
            let key = if section.is_empty() {
                k.clone()
            } else {
                format!("{section}.{k}")
            };
            return Err(merr(
                origin,
                &key,
                format!("unknown key: expected one of {}", allowed.join(", ")),
            ));
        }
    }
    Ok(())
}

impl Spec {
    /// Parses model-file text, section by section; `origin` names it in errors.
    pub(super) fn parse(text: &str, origin: &str) -> Result<Spec> {
        let doc: toml::Table = toml::from_str(text).map_err(|e| Error::Config {
            path: origin.to_string(),
            message: e.to_string(),
        })?;
        unknown_keys(
            origin,
            "",
            &doc,
            &[
                "name",
                "source",
                "description",
                "states",
                "gamma",
                "discount",
                "params",
                "noise",
                "actions",
                "dynamics",
                "reward",
                "starts",
                "robust",
            ],
        )?;
        let name = parse_name(origin, &doc)?;
        let states = parse_states(origin, &doc)?;
        let d = states.len();
        let mut names = formula::Names::default();
        for s in &states {
            names.add(&format!("mu.{s}"));
        }
        let mut declared: Vec<String> = Vec::new();
        let params = parse_params(origin, &doc, &mut names, &mut declared)?;
        let (noise, probs) = parse_noise(origin, &doc, &mut names, &mut declared)?;
        let actions = parse_actions(origin, &doc, &states, &mut names)?;
        let (gamma, discount) = parse_discount(origin, &doc)?;
        let Dynamics {
            kind,
            dt,
            dt_given,
            scheme,
            formulas,
        } = parse_dynamics(origin, &doc, &states, &names)?;
        let (reward, is_cost) = parse_reward(origin, &doc, &states, &names)?;
        let starts = parse_starts(origin, &doc, d)?;
        let robust = parse_robust(origin, &doc, &noise, probs.len())?;
        Ok(Spec {
            origin: origin.to_string(),
            name,
            states,
            gamma,
            discount,
            kind,
            dt,
            dt_given,
            scheme,
            params,
            noise,
            probs,
            actions,
            formulas,
            reward,
            reward_is_cost: is_cost,
            starts,
            robust,
        })
    }
}

/// `name`: a non-empty string.
fn parse_name(origin: &str, doc: &toml::Table) -> Result<String> {
    let name = match doc.get("name") {
        Some(toml::Value::String(s)) if !s.is_empty() => s.clone(),
        Some(v) => {
            return Err(merr(
                origin,
                "name",
                format!("expected a non-empty string, found {v}"),
            ))
        }
        None => return Err(merr(origin, "name", "missing: the model's name")),
    };
    Ok(name)
}

/// `states`: 2 to [`MAX_STATES`] distinct names, in the simplex's coordinate order.
fn parse_states(origin: &str, doc: &toml::Table) -> Result<Vec<String>> {
    let states: Vec<String> = match doc.get("states").and_then(|v| v.as_array()) {
        Some(a) => a
            .iter()
            .enumerate()
            .map(|(i, v)| match v.as_str() {
                Some(s) if is_ident(s) && !RESERVED.contains(&s) => Ok(s.to_string()),
                _ => Err(merr(
                    origin,
                    &format!("states[{i}]"),
                    format!("{v} is not a state name (letters, digits and _, not starting with a digit, not mu, a or a function name)"),
                )),
            })
            .collect::<Result<_>>()?,
        None => return Err(merr(origin, "states", "missing: a list of state names, e.g. [\"S\", \"I\"]")),
    };
    let d = states.len();
    if !(2..=MAX_STATES).contains(&d) {
        return Err(merr(
            origin,
            "states",
            format!("{d} states: allowed 2 to {MAX_STATES}"),
        ));
    }
    for (i, s) in states.iter().enumerate() {
        if states[..i].contains(s) {
            return Err(merr(
                origin,
                &format!("states[{i}]"),
                format!("`{s}` is named twice"),
            ));
        }
    }
    Ok(states)
}

/// A name of `[params]` or `[noise]`: an identifier, not reserved, not declared before.
fn check_name(origin: &str, sec: &str, k: &str, declared: &[String]) -> Result<()> {
    if !is_ident(k) || RESERVED.contains(&k) {
        return Err(merr(origin, &format!("{sec}.{k}"), "not a parameter name (letters, digits and _, not starting with a digit, not mu, a or a function name)"));
    }
    if declared.iter().any(|x| x == k) {
        return Err(merr(
            origin,
            &format!("{sec}.{k}"),
            "this name is already a parameter or a noise parameter",
        ));
    }
    Ok(())
}

/// Named lists of values (a parameter's name and its value per noise outcome or per option).
type Named = Vec<(String, Vec<f64>)>;

/// `[params]`: named constants, each given the next slot.
fn parse_params(
    origin: &str,
    doc: &toml::Table,
    names: &mut formula::Names,
    declared: &mut Vec<String>,
) -> Result<Vec<f64>> {
    let mut params = Vec::new();
    if let Some(v) = doc.get("params") {
        for (k, x) in table(origin, "params", v)? {
            check_name(origin, "params", k, declared)?;
            params.push(number(origin, &format!("params.{k}"), x)?);
            names.add(k);
            declared.push(k.clone());
        }
    }
    Ok(params)
}

/// `[noise]`: the outcomes' probabilities `prob` and the noise parameters' values per outcome,
/// each parameter given the next slot; no table is one outcome of probability 1.
fn parse_noise(
    origin: &str,
    doc: &toml::Table,
    names: &mut formula::Names,
    declared: &mut Vec<String>,
) -> Result<(Named, Vec<f64>)> {
    let (mut noise, mut probs) = (Vec::new(), vec![1.0]);
    if let Some(v) = doc.get("noise") {
        let t = table(origin, "noise", v)?;
        let p = t
            .get("prob")
            .ok_or_else(|| merr(origin, "noise.prob", "missing: the outcomes' probabilities"))?;
        probs = number_list(origin, "noise.prob", p)?;
        check_probs(origin, "noise.prob", &probs)?;
        for (k, x) in t {
            if k == "prob" {
                continue;
            }
            check_name(origin, "noise", k, declared)?;
            let vals = number_list(origin, &format!("noise.{k}"), x)?;
            if vals.len() != probs.len() {
                return Err(merr(
                    origin,
                    &format!("noise.{k}"),
                    format!(
                        "{} values, but noise.prob has {} outcomes",
                        vals.len(),
                        probs.len()
                    ),
                ));
            }
            names.add(k);
            declared.push(k.clone());
            noise.push((k.clone(), vals));
        }
    }
    Ok((noise, probs))
}

/// `[actions]`: per state, its action parameters' values per option (the lists of one state
/// zipped), then each `a.<state>.<param>` given the next slot.
fn parse_actions(
    origin: &str,
    doc: &toml::Table,
    states: &[String],
    names: &mut formula::Names,
) -> Result<Vec<Named>> {
    let d = states.len();
    let state_of = |s: &str| states.iter().position(|x| x == s);
    let mut actions: Vec<Vec<(String, Vec<f64>)>> = vec![Vec::new(); d];
    if let Some(v) = doc.get("actions") {
        for (s, per) in table(origin, "actions", v)? {
            let x = state_of(s).ok_or_else(|| {
                merr(
                    origin,
                    &format!("actions.{s}"),
                    format!("`{s}` is not a state: the states are {}", states.join(", ")),
                )
            })?;
            let per = table(origin, &format!("actions.{s}"), per)?;
            for (k, vals) in per {
                let key = format!("actions.{s}.{k}");
                if !is_ident(k) {
                    return Err(merr(origin, &key, "not a parameter name"));
                }
                let vals = number_list(origin, &key, vals)?;
                if let Some((k0, v0)) = actions[x].first() {
                    if v0.len() != vals.len() {
                        return Err(merr(
                            origin,
                            &key,
                            format!("{} options, but actions.{s}.{k0} has {}: the lists of one state are zipped and must have the same length", vals.len(), v0.len()),
                        ));
                    }
                }
                actions[x].push((k.clone(), vals));
            }
            if per.is_empty() {
                return Err(merr(origin, &format!("actions.{s}"), "an empty action table: give at least one list, or leave the state out (one option)"));
            }
        }
    }
    for (x, acts) in actions.iter().enumerate() {
        for (k, _) in acts {
            names.add(&format!("a.{}.{k}", states[x]));
        }
    }
    Ok(actions)
}

/// `gamma` (per step) or `discount` (per unit of time): exactly one of them.
fn parse_discount(origin: &str, doc: &toml::Table) -> Result<(Option<f64>, Option<f64>)> {
    let gamma = doc
        .get("gamma")
        .map(|v| number(origin, "gamma", v))
        .transpose()?;
    let discount = doc
        .get("discount")
        .map(|v| number(origin, "discount", v))
        .transpose()?;
    match (gamma, discount) {
        (Some(_), Some(_)) => {
            return Err(merr(
                origin,
                "discount",
                "give gamma (per step) or discount (per unit of time), not both",
            ))
        }
        (None, None) => {
            return Err(merr(
                origin,
                "gamma",
                "missing: gamma (per step) or discount (per unit of time)",
            ))
        }
        _ => {}
    }
    Ok((gamma, discount))
}

/// What `[dynamics]` gives.
struct Dynamics {
    kind: Kind,
    dt: f64,
    dt_given: bool,
    scheme: Scheme,
    formulas: Vec<Formula>,
}

/// `[dynamics]`: its kind, `dt` and `scheme`, and its formulas in order, complete.
fn parse_dynamics(
    origin: &str,
    doc: &toml::Table,
    states: &[String],
    names: &formula::Names,
) -> Result<Dynamics> {
    let dynv = doc
        .get("dynamics")
        .ok_or_else(|| merr(origin, "dynamics", "missing: the [dynamics] table"))?;
    let dy = table(origin, "dynamics", dynv)?;
    let kind = dynamics_kind(origin, dy)?;
    let (section, allowed): (&str, &[&str]) = match kind {
        Kind::Map => ("next", &["kind", "next", "dt"]),
        Kind::Kernel => ("P", &["kind", "P", "dt"]),
        Kind::Rates => ("rate", &["kind", "rate", "dt", "scheme"]),
    };
    unknown_keys(origin, "dynamics", dy, allowed)?;
    let dt_given = dy.contains_key("dt");
    let dt = match dy.get("dt") {
        Some(v) => number(origin, "dynamics.dt", v)?,
        None if kind == Kind::Rates => {
            return Err(merr(
                origin,
                "dynamics.dt",
                "missing: the time step of the rates",
            ))
        }
        None => 1.0,
    };
    let scheme = match dy.get("scheme").map(|v| v.as_str()) {
        None => Scheme::Euler,
        Some(Some("euler")) => Scheme::Euler,
        Some(Some("expm")) => Scheme::Expm,
        Some(other) => {
            return Err(merr(
                origin,
                "dynamics.scheme",
                format!("{other:?}: expected \"euler\" or \"expm\""),
            ))
        }
    };
    let mut formulas = dynamics_formulas(origin, dy, section, kind, states, names)?;
    order_formulas(origin, kind, states, &mut formulas)?;
    Ok(Dynamics {
        kind,
        dt,
        dt_given,
        scheme,
        formulas,
    })
}

/// `dynamics.kind`: `map`, `kernel` or `rates`.
fn dynamics_kind(origin: &str, dy: &toml::Table) -> Result<Kind> {
    let kind = match dy.get("kind").and_then(|v| v.as_str()) {
        Some("map") => Kind::Map,
        Some("kernel") => Kind::Kernel,
        Some("rates") => Kind::Rates,
        Some(other) => {
            return Err(merr(
                origin,
                "dynamics.kind",
                format!("unknown kind `{other}`: expected one of map, kernel, rates"),
            ))
        }
        None => {
            return Err(merr(
                origin,
                "dynamics.kind",
                "missing: \"map\", \"kernel\" or \"rates\"",
            ))
        }
    };
    Ok(kind)
}

/// One formula, its errors naming the key and the column (and the names, for an unknown one).
fn parse_formula(
    origin: &str,
    states: &[String],
    names: &formula::Names,
    key: &str,
    src: &str,
) -> Result<Expr> {
    let resolve = |n: &str| names.get(n);
    formula::parse(src, &resolve).map_err(|e| {
            let mut m = format!("column {}: {}", e.column, e.message);
            if e.message.starts_with("unknown name") {
                m += &format!(
                    " (names: mu.<state>, a.<state>.<param>, the [params] and [noise] names; states: {})",
                    states.join(", ")
                );
            }
            merr(origin, key, m)
        })
}

/// The formulas of `dynamics.<section>` (`next.<y>`, `P.<x>.<y>` or `rate.<x>.<y>`), each with
/// its target, in the file's order.
fn dynamics_formulas(
    origin: &str,
    dy: &toml::Table,
    section: &str,
    kind: Kind,
    states: &[String],
    names: &formula::Names,
) -> Result<Vec<Formula>> {
    let state_of = |s: &str| states.iter().position(|x| x == s);
    let parse = |key: &str, src: &str| parse_formula(origin, states, names, key, src);
    let sec = dy.get(section).ok_or_else(|| {
        merr(
            origin,
            &format!("dynamics.{section}"),
            "missing: the formulas of the dynamics",
        )
    })?;
    let sec = table(origin, &format!("dynamics.{section}"), sec)?;
    let mut formulas = Vec::new();
    for (from, v) in sec {
        let key0 = format!("dynamics.{section}.{from}");
        let x = state_of(from).ok_or_else(|| {
            merr(
                origin,
                &key0,
                format!(
                    "`{from}` is not a state: the states are {}",
                    states.join(", ")
                ),
            )
        })?;
        if kind == Kind::Map {
            let src = formula_text(origin, &key0, v)?;
            formulas.push(Formula {
                expr: parse(&key0, &src)?,
                key: key0,
                target: Target::Next(x),
            });
            continue;
        }
        let row = table(origin, &key0, v)?;
        for (to, f) in row {
            let key = format!("{key0}.{to}");
            let y = state_of(to).ok_or_else(|| {
                merr(
                    origin,
                    &key,
                    format!(
                        "`{to}` is not a state: the states are {}",
                        states.join(", ")
                    ),
                )
            })?;
            if kind == Kind::Rates && x == y {
                return Err(merr(origin, &key, "a rate from a state to itself: give the off-diagonal rates only (the diagonal is minus their sum)"));
            }
            let src = formula_text(origin, &key, f)?;
            formulas.push(Formula {
                expr: parse(&key, &src)?,
                key,
                target: Target::Entry(x, y),
            });
        }
    }
    Ok(formulas)
}

/// The formulas sorted by target (`next` by state, entries by (from, to)), and complete: a map
/// has one formula per state, a kernel a row per state.
fn order_formulas(
    origin: &str,
    kind: Kind,
    states: &[String],
    formulas: &mut [Formula],
) -> Result<()> {
    match kind {
        Kind::Map => {
            for (y, s) in states.iter().enumerate() {
                if !formulas.iter().any(|f| f.target == Target::Next(y)) {
                    return Err(merr(
                        origin,
                        &format!("dynamics.next.{s}"),
                        "missing: a map needs one formula per state",
                    ));
                }
            }
            formulas.sort_by_key(|f| match f.target {
                Target::Next(y) => y,
                Target::Entry(..) => unreachable!(),
            });
        }
        _ => formulas.sort_by_key(|f| match f.target {
            Target::Entry(x, y) => (x, y),
            Target::Next(_) => unreachable!(),
        }),
    }
    if kind == Kind::Kernel {
        for (x, s) in states.iter().enumerate() {
            if !formulas
                .iter()
                .any(|f| matches!(f.target, Target::Entry(a, _) if a == x))
            {
                return Err(merr(
                    origin,
                    &format!("dynamics.P.{s}"),
                    "missing: every state needs a row of transition probabilities (summing to 1)",
                ));
            }
        }
    }
    Ok(())
}

/// `[reward]`: `cost = "…"` or `reward = "…"`, and whether it is a cost.
fn parse_reward(
    origin: &str,
    doc: &toml::Table,
    states: &[String],
    names: &formula::Names,
) -> Result<(Formula, bool)> {
    let parse = |key: &str, src: &str| parse_formula(origin, states, names, key, src);
    let rv = doc.get("reward").ok_or_else(|| {
        merr(
            origin,
            "reward",
            "missing: the [reward] table with cost = \"…\" or reward = \"…\"",
        )
    })?;
    let rt = table(origin, "reward", rv)?;
    unknown_keys(origin, "reward", rt, &["cost", "reward"])?;
    let (key, is_cost) = match (rt.get("cost"), rt.get("reward")) {
        (Some(_), Some(_)) => return Err(merr(origin, "reward", "give cost or reward, not both")),
        (Some(_), None) => ("cost", true),
        (None, Some(_)) => ("reward", false),
        (None, None) => {
            return Err(merr(
                origin,
                "reward",
                "missing: cost = \"…\" or reward = \"…\"",
            ))
        }
    };
    let rkey = format!("reward.{key}");
    let src = formula_text(origin, &rkey, &rt[key])?;
    let reward = Formula {
        expr: parse(&rkey, &src)?,
        key: rkey,
        target: Target::Next(0),
    };
    Ok((reward, is_cost))
}

/// `starts`: a non-empty list of distributions on the d states, if given.
fn parse_starts(origin: &str, doc: &toml::Table, d: usize) -> Result<Option<Vec<Vec<f64>>>> {
    let starts = match doc.get("starts") {
        None => None,
        Some(v) => {
            let arr = v
                .as_array()
                .ok_or_else(|| merr(origin, "starts", "expected a list of distributions"))?;
            let mut out = Vec::new();
            for (i, m) in arr.iter().enumerate() {
                let key = format!("starts[{i}]");
                let mu = number_list(origin, &key, m)?;
                crate::error::check_distribution(&key, &mu, d)
                    .map_err(|e| merr(origin, &key, e.to_string()))?;
                out.push(mu);
            }
            if out.is_empty() {
                return Err(merr(origin, "starts", "an empty list"));
            }
            Some(out)
        }
    };
    Ok(starts)
}

/// `[robust]`: the Wasserstein ball around the noise law (proofs/robust.md R8): `radius` m ≥ 0
/// (default 0), `order` q ≥ 1 (default 1), the ground metric as the name of a noise list
/// (`ground`, d(e, e') = |x_e − x_e'|) or an explicit K × K matrix (`metric`, rows of numbers,
/// checked to be a metric), and the dual's λ rule (`lambda_grid`: "exact", "peer" or a list).
/// A model without common noise (one outcome) may declare only radius 0 and no ground metric.
fn parse_robust(
    origin: &str,
    doc: &toml::Table,
    noise: &Named,
    k: usize,
) -> Result<Option<super::RobustDecl>> {
    use crate::exact::robust::{Ambiguity, LambdaRule};
    let Some(v) = doc.get("robust") else {
        return Ok(None);
    };
    let t = table(origin, "robust", v)?;
    unknown_keys(
        origin,
        "robust",
        t,
        &["radius", "order", "ground", "metric", "lambda_grid"],
    )?;
    let radius = match t.get("radius") {
        Some(x) => number(origin, "robust.radius", x)?,
        None => 0.0,
    };
    if radius < 0.0 {
        return Err(merr(
            origin,
            "robust.radius",
            format!("{radius} is out of range: allowed a radius m ≥ 0"),
        ));
    }
    let order = match t.get("order") {
        Some(x) => number(origin, "robust.order", x)?,
        None => 1.0,
    };
    if order < 1.0 {
        return Err(merr(
            origin,
            "robust.order",
            format!("{order} is out of range: allowed an order q ≥ 1"),
        ));
    }
    let lambda_grid = match t.get("lambda_grid") {
        None => None,
        Some(toml::Value::String(s)) => Some(s.clone()),
        Some(x @ toml::Value::Array(_)) => Some(
            number_list(origin, "robust.lambda_grid", x)?
                .iter()
                .map(|v| format!("{v:?}"))
                .collect::<Vec<_>>()
                .join(","),
        ),
        Some(x) => {
            return Err(merr(
                origin,
                "robust.lambda_grid",
                format!(
                    "expected \"exact\", \"peer\" or a list of λ ≥ 0, found {}",
                    x.type_str()
                ),
            ))
        }
    };
    if let Some(l) = &lambda_grid {
        LambdaRule::parse(l).map_err(|e| merr(origin, "robust.lambda_grid", e.to_string()))?;
    }
    let ground = match t.get("ground") {
        None => None,
        Some(toml::Value::String(s)) => {
            if !noise.iter().any(|(n, _)| n == s) {
                let names: Vec<&str> = noise.iter().map(|(n, _)| n.as_str()).collect();
                return Err(merr(
                    origin,
                    "robust.ground",
                    if names.is_empty() {
                        format!(
                            "`{s}`: this model has no common noise ([noise]), so no ground metric"
                        )
                    } else {
                        format!(
                            "`{s}` is not a noise parameter: expected one of {}",
                            names.join(", ")
                        )
                    },
                ));
            }
            Some(s.clone())
        }
        Some(x) => {
            return Err(merr(
                origin,
                "robust.ground",
                format!(
                    "expected the name of a noise parameter, found {}",
                    x.type_str()
                ),
            ))
        }
    };
    let metric = match t.get("metric") {
        None => None,
        Some(x) => {
            if ground.is_some() {
                return Err(merr(
                    origin,
                    "robust.metric",
                    "give ground (a noise parameter's name) or metric (a matrix), not both",
                ));
            }
            let rows = x.as_array().ok_or_else(|| {
                merr(
                    origin,
                    "robust.metric",
                    format!(
                        "expected a K × K matrix (a list of rows), found {}",
                        x.type_str()
                    ),
                )
            })?;
            if rows.len() != k {
                return Err(merr(
                    origin,
                    "robust.metric",
                    format!(
                        "{} rows, but noise.prob has K = {k} outcomes: a K × K matrix",
                        rows.len()
                    ),
                ));
            }
            let mut flat = Vec::with_capacity(k * k);
            for (i, r) in rows.iter().enumerate() {
                let key = format!("robust.metric[{i}]");
                let row = number_list(origin, &key, r)?;
                if row.len() != k {
                    return Err(merr(
                        origin,
                        &key,
                        format!(
                            "{} entries, but noise.prob has K = {k} outcomes: a K × K matrix",
                            row.len()
                        ),
                    ));
                }
                flat.extend(row);
            }
            Some(flat)
        }
    };
    if k < 2 {
        if radius > 0.0 {
            return Err(merr(
                origin,
                "robust.radius",
                format!("{radius}: a model without common noise (one outcome) has only radius 0"),
            ));
        }
        if metric.is_some() {
            return Err(merr(
                origin,
                "robust.metric",
                "a model without common noise (one outcome) has no ground metric",
            ));
        }
    }
    if let Some(m) = &metric {
        Ambiguity::from_metric(m.clone(), k, radius, order)
            .map_err(|e| merr(origin, "robust.metric", e.to_string()))?;
    }
    Ok(Some(super::RobustDecl {
        radius,
        order,
        ground,
        metric,
        lambda_grid,
    }))
}

/// A finite law: every probability in [0, 1], summing to 1 (tolerance 1e-9).
pub(super) fn check_probs(origin: &str, key: &str, probs: &[f64]) -> Result<()> {
    for (i, p) in probs.iter().enumerate() {
        if !(0.0..=1.0).contains(p) {
            return Err(merr(
                origin,
                &format!("{key}[{i}]"),
                format!("{p} is not a probability in [0, 1]"),
            ));
        }
    }
    let s: f64 = probs.iter().sum();
    if (s - 1.0).abs() > 1e-9 {
        return Err(merr(
            origin,
            key,
            format!("the probabilities sum to {s}, not 1 (tolerance 1e-9)"),
        ));
    }
    Ok(())
}
