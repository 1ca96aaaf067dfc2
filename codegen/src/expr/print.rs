//! Printers: SymPy's `str` form and LaTeX.
//!
//! Both work bottom-up over the reachable nodes in id order (operands before
//! users), memoizing one string per node, so no recursion is needed.

use std::collections::HashMap;

use super::{Arena, ExprId, Func, Node, Num, Rational, Symbol};

const PREC_ADD: u8 = 10;
const PREC_MUL: u8 = 20;
const PREC_POW: u8 = 30;
const PREC_ATOM: u8 = 100;

/// Which notation to print.
#[derive(Copy, Clone, PartialEq, Eq, Debug)]
pub enum Notation {
    /// SymPy's `str()`: `R**2*m*Derivative(theta(t), t)**2/2`.
    Sympy,
    /// LaTeX in SymPy's style: `\frac{R^{2} m \dot{\theta}^{2}}{2}`.
    Latex,
}

type Printed = (String, u8);

impl Arena {
    /// Prints `e` in SymPy's `str` notation.
    pub fn to_sympy(&self, e: ExprId) -> String {
        self.print(e, Notation::Sympy)
    }

    /// Prints `e` as LaTeX.
    pub fn to_latex(&self, e: ExprId) -> String {
        self.print(e, Notation::Latex)
    }

    pub fn print(&self, e: ExprId, notation: Notation) -> String {
        let mut memo: HashMap<ExprId, Printed> = HashMap::new();
        for n in self.reachable(&[e]) {
            let p = Printer {
                arena: self,
                memo: &memo,
                notation,
            }
            .node(n);
            memo.insert(n, p);
        }
        memo.remove(&e).map(|p| p.0).unwrap_or_default()
    }
}

/// Expressions printed with their shared sums named, as SymPy's `cse`
/// prints them: `(name, definition)` in dependency order, then the roots.
pub struct SharedPrint {
    pub definitions: Vec<(String, String)>,
    pub roots: Vec<String>,
}

impl Arena {
    /// Prints `roots` with every [`Node::Group`] that more than one node
    /// uses named (`x0`, `x1`, … or, if a model name takes those, with
    /// underscores added), so a recursively derived model prints in size
    /// proportional to its DAG rather than to its expansion.
    pub fn print_shared(&self, roots: &[ExprId], notation: Notation) -> SharedPrint {
        let order = self.reachable(roots);
        let mut uses: HashMap<ExprId, u32> = HashMap::new();
        for &n in &order {
            for c in self.operands(n) {
                *uses.entry(c).or_default() += 1;
            }
        }
        let taken = |s: &str| {
            self.param_names().iter().any(|p| p == s) || self.coord_names().iter().any(|p| p == s)
        };
        let mut prefix = String::from("x");
        while (0..order.len()).any(|i| taken(&format!("{prefix}{i}"))) {
            prefix.insert(0, '_');
        }
        let mut memo: HashMap<ExprId, Printed> = HashMap::new();
        let mut definitions = Vec::new();
        for n in order {
            let p = Printer {
                arena: self,
                memo: &memo,
                notation,
            }
            .node(n);
            let named =
                matches!(self.node(n), Node::Group(_)) && uses.get(&n).copied().unwrap_or(0) >= 2;
            if named {
                let name = format!("{prefix}{}", definitions.len());
                let shown = if notation == Notation::Latex {
                    format!("x_{{{}}}", definitions.len())
                } else {
                    name.clone()
                };
                definitions.push((shown.clone(), p.0));
                memo.insert(n, (shown, PREC_ATOM));
            } else {
                memo.insert(n, p);
            }
        }
        SharedPrint {
            definitions,
            roots: roots.iter().map(|r| memo[r].0.clone()).collect(),
        }
    }
}

struct Printer<'a> {
    arena: &'a Arena,
    memo: &'a HashMap<ExprId, Printed>,
    notation: Notation,
}

fn float_str(x: f64) -> String {
    let s = format!("{x:?}");
    s
}

impl Printer<'_> {
    fn latex(&self) -> bool {
        self.notation == Notation::Latex
    }

    fn get(&self, e: ExprId) -> &Printed {
        &self.memo[&e]
    }

    /// The operand's text, parenthesized when it binds looser than `prec`.
    fn wrap(&self, p: &Printed, prec: u8) -> String {
        if p.1 < prec {
            if self.latex() {
                format!("\\left({}\\right)", p.0)
            } else {
                format!("({})", p.0)
            }
        } else {
            p.0.clone()
        }
    }

    fn symbol(&self, s: Symbol) -> String {
        let coord = |i: u32| -> String {
            self.arena
                .coord_names()
                .get(i as usize)
                .cloned()
                .unwrap_or_else(|| format!("q{i}"))
        };
        let named = |names: &[String], i: u32, stem: &str| -> String {
            names
                .get(i as usize)
                .cloned()
                .unwrap_or_else(|| format!("{stem}{i}"))
        };
        if self.latex() {
            return match s {
                Symbol::State(i) => latex_name(&named(self.arena.state_names(), i, "z")),
                Symbol::Input(i) => latex_name(&named(self.arena.input_names(), i, "u")),
                Symbol::Param(i) => latex_name(
                    self.arena
                        .param_names()
                        .get(i as usize)
                        .map(String::as_str)
                        .unwrap_or("p"),
                ),
                Symbol::Coord(i) => latex_name(&coord(i)),
                Symbol::Speed(i) => format!("\\dot{{{}}}", latex_name(&coord(i))),
                Symbol::Accel(i) => format!("\\ddot{{{}}}", latex_name(&coord(i))),
            };
        }
        match s {
            Symbol::Param(i) => self
                .arena
                .param_names()
                .get(i as usize)
                .cloned()
                .unwrap_or_else(|| format!("p{i}")),
            Symbol::Coord(i) => format!("{}(t)", coord(i)),
            Symbol::Speed(i) => format!("Derivative({}(t), t)", coord(i)),
            Symbol::Accel(i) => format!("Derivative({}(t), (t, 2))", coord(i)),
            Symbol::State(i) => format!("{}(t)", named(self.arena.state_names(), i, "z")),
            Symbol::Input(i) => format!("{}(t)", named(self.arena.input_names(), i, "u")),
        }
    }

    fn rational(&self, r: Rational) -> Printed {
        if r.is_integer() {
            let prec = if r.is_negative() { PREC_ADD } else { PREC_ATOM };
            return (r.to_string(), prec);
        }
        if self.latex() {
            let sign = if r.is_negative() { "-" } else { "" };
            (
                format!("{sign}\\frac{{{}}}{{{}}}", r.numer().abs(), r.denom()),
                if r.is_negative() { PREC_ADD } else { PREC_MUL },
            )
        } else {
            (
                r.to_string(),
                if r.is_negative() { PREC_ADD } else { PREC_MUL },
            )
        }
    }

    /// `base ** exp` for a numeric exponent, with sqrt for halves.
    fn pow_num(&self, base: &Printed, exp: Num) -> Printed {
        if exp.is_one() {
            return base.clone();
        }
        let half = matches!(exp, Num::Rat(r) if r == Rational::HALF);
        if self.latex() {
            if half {
                return (format!("\\sqrt{{{}}}", base.0), PREC_ATOM);
            }
            let e = match exp {
                Num::Rat(r) => r.to_string(),
                Num::Float(x) => float_str(x),
            };
            return (
                format!("{}^{{{}}}", self.wrap(base, PREC_ATOM), e),
                PREC_POW,
            );
        }
        if half {
            return (format!("sqrt({})", base.0), PREC_ATOM);
        }
        let e = match exp {
            Num::Rat(r) if r.is_integer() && !r.is_negative() => r.to_string(),
            Num::Rat(r) => format!("({r})"),
            Num::Float(x) if x >= 0.0 => float_str(x),
            Num::Float(x) => format!("({})", float_str(x)),
        };
        (format!("{}**{}", self.wrap(base, PREC_ATOM), e), PREC_POW)
    }

    fn node(&self, e: ExprId) -> Printed {
        let a = self.arena;
        match a.node(e) {
            Node::Rat(r) => self.rational(*r),
            Node::Float(b) => {
                let x = f64::from_bits(*b);
                (float_str(x), if x < 0.0 { PREC_ADD } else { PREC_ATOM })
            }
            Node::Sym(s) => (self.symbol(*s), PREC_ATOM),
            Node::Undefined => (
                if self.latex() { "\\text{NaN}" } else { "nan" }.into(),
                PREC_ATOM,
            ),
            Node::Add(xs) => self.add(xs),
            Node::Mul(xs) => self.mul(xs),
            Node::Pow(b, x) => {
                let base = self.get(*b);
                match a.as_num(*x) {
                    Some(n) if n.is_negative() => {
                        let pos = match n {
                            Num::Rat(r) => Num::Rat(r.negated()),
                            Num::Float(f) => Num::Float(-f),
                        };
                        let den = self.pow_num(base, pos);
                        if self.latex() {
                            (format!("\\frac{{1}}{{{}}}", den.0), PREC_MUL)
                        } else {
                            (format!("1/{}", self.wrap(&den, PREC_POW)), PREC_MUL)
                        }
                    }
                    Some(n) => self.pow_num(base, n),
                    None => {
                        let ex = self.get(*x);
                        if self.latex() {
                            (
                                format!("{}^{{{}}}", self.wrap(base, PREC_ATOM), ex.0),
                                PREC_POW,
                            )
                        } else {
                            (
                                format!(
                                    "{}**{}",
                                    self.wrap(base, PREC_ATOM),
                                    self.wrap(ex, PREC_ATOM)
                                ),
                                PREC_POW,
                            )
                        }
                    }
                }
            }
            Node::Func(f, x) => {
                let arg = &self.get(*x).0;
                if self.latex() {
                    let s = match f {
                        Func::Abs => format!("\\left|{{{arg}}}\\right|"),
                        Func::Floor => format!("\\left\\lfloor{{{arg}}}\\right\\rfloor"),
                        Func::Exp => format!("e^{{{arg}}}"),
                        Func::Ln => format!("\\log{{\\left({arg} \\right)}}"),
                        Func::Asin | Func::Acos | Func::Atan => {
                            format!("\\operatorname{{{}}}{{\\left({arg} \\right)}}", f.name())
                        }
                        _ => format!("\\{}{{\\left({arg} \\right)}}", f.name()),
                    };
                    (s, PREC_ATOM)
                } else {
                    (format!("{}({arg})", f.name()), PREC_ATOM)
                }
            }
            Node::Atan2(y, x) => {
                let (y, x) = (&self.get(*y).0, &self.get(*x).0);
                if self.latex() {
                    (
                        format!("\\operatorname{{atan2}}{{\\left({y},{x} \\right)}}"),
                        PREC_ATOM,
                    )
                } else {
                    (format!("atan2({y}, {x})"), PREC_ATOM)
                }
            }
            Node::Group(x) => self.get(*x).clone(),
            Node::Select(c, t, f) => {
                let (c, t, f) = (&self.get(*c).0, &self.get(*t).0, &self.get(*f).0);
                if self.latex() {
                    (
                        format!(
                            "\\begin{{cases}} {t} & \\text{{for}}\\: {c} > 0 \\\\ {f} & \\text{{otherwise}} \\end{{cases}}"
                        ),
                        PREC_ATOM,
                    )
                } else {
                    (format!("Piecewise(({t}, {c} > 0), ({f}, True))"), PREC_ATOM)
                }
            }
        }
    }

    fn add(&self, xs: &[ExprId]) -> Printed {
        // SymPy puts the constant last and orders the rest; sorting by the
        // printed text (sign aside) is deterministic and reads the same way.
        let mut terms: Vec<&Printed> = Vec::new();
        let mut constant = None;
        for &x in xs {
            if self.arena.as_num(x).is_some() {
                constant = Some(self.get(x));
            } else {
                terms.push(self.get(x));
            }
        }
        terms.sort_by(|a, b| a.0.trim_start_matches('-').cmp(b.0.trim_start_matches('-')));
        terms.extend(constant);
        let mut s = String::new();
        for (i, t) in terms.iter().enumerate() {
            let text = self.wrap(t, PREC_ADD);
            if i == 0 {
                s.push_str(&text);
            } else if let Some(rest) = text.strip_prefix('-') {
                s.push_str(" - ");
                s.push_str(rest);
            } else {
                s.push_str(" + ");
                s.push_str(&text);
            }
        }
        (s, PREC_ADD)
    }

    fn mul(&self, xs: &[ExprId]) -> Printed {
        let a = self.arena;
        let mut negative = false;
        let mut num: Vec<Printed> = Vec::new();
        let mut den: Vec<Printed> = Vec::new();
        for &x in xs {
            match (a.node(x), a.as_num(x)) {
                (_, Some(Num::Rat(r))) => {
                    negative ^= r.is_negative();
                    if r.numer().abs() != 1 {
                        num.push((r.numer().abs().to_string(), PREC_ATOM));
                    }
                    if r.denom() != 1 {
                        den.push((r.denom().to_string(), PREC_ATOM));
                    }
                }
                (_, Some(Num::Float(f))) => {
                    negative ^= f < 0.0;
                    num.push((float_str(f.abs()), PREC_ATOM));
                }
                (Node::Pow(b, e), _) if a.as_num(*e).is_some_and(Num::is_negative) => {
                    let pos = match a.as_num(*e) {
                        Some(Num::Rat(r)) => Num::Rat(r.negated()),
                        Some(Num::Float(f)) => Num::Float(-f),
                        None => unreachable!("checked numeric above"),
                    };
                    den.push(self.pow_num(self.get(*b), pos));
                }
                _ => num.push(self.get(x).clone()),
            }
        }
        // SymPy's factor order: symbols, then functions, then derivatives,
        // then parenthesized sums; alphabetical within each class.
        let class = |p: &Printed| -> u8 {
            let t = p.0.as_str();
            if p.1 < PREC_MUL {
                // Parenthesized when joined: sums and negated terms go last.
                return 4;
            }
            if t.starts_with(|c: char| c.is_ascii_digit()) {
                return 0;
            }
            let head: String = t
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == '\\')
                .collect();
            if head.starts_with("Derivative")
                || head.starts_with("\\dot")
                || head.starts_with("\\ddot")
            {
                3
            } else if t[head.len()..].starts_with('(')
                || t.starts_with("\\sin")
                || t.starts_with("\\cos")
            {
                2
            } else {
                1
            }
        };
        num.sort_by(|a, b| (class(a), &a.0).cmp(&(class(b), &b.0)));
        den.sort_by(|a, b| (class(a), &a.0).cmp(&(class(b), &b.0)));
        let sep = if self.latex() { " " } else { "*" };
        let join = |items: &[Printed]| -> String {
            items
                .iter()
                .map(|p| self.wrap(p, PREC_MUL))
                .collect::<Vec<_>>()
                .join(sep)
        };
        let sign = if negative { "-" } else { "" };
        let numer = if num.is_empty() {
            "1".to_string()
        } else {
            join(&num)
        };
        let prec = if negative { PREC_ADD } else { PREC_MUL };
        if den.is_empty() {
            return (format!("{sign}{numer}"), prec);
        }
        if self.latex() {
            let d = join(&den);
            return (format!("{sign}\\frac{{{numer}}}{{{d}}}"), prec);
        }
        let d = if den.len() == 1 {
            self.wrap(&den[0], PREC_POW)
        } else {
            format!("({})", join(&den))
        };
        (format!("{sign}{numer}/{d}"), prec)
    }
}

/// `theta` → `\theta`, `L_tot` → `L_{tot}`, `q1` → `q_{1}`.
fn latex_name(name: &str) -> String {
    const GREEK: &[&str] = &[
        "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
        "lambda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "upsilon", "phi", "chi", "psi",
        "omega", "Gamma", "Delta", "Theta", "Lambda", "Xi", "Pi", "Sigma", "Phi", "Psi", "Omega",
    ];
    let part = |s: &str| -> String {
        if GREEK.contains(&s) {
            format!("\\{s}")
        } else {
            s.to_string()
        }
    };
    if let Some((head, tail)) = name.split_once('_') {
        return format!("{}_{{{}}}", part(head), part(tail));
    }
    let digits = name.trim_start_matches(|c: char| !c.is_ascii_digit());
    if !digits.is_empty() && digits.len() < name.len() && digits.chars().all(|c| c.is_ascii_digit())
    {
        let head = &name[..name.len() - digits.len()];
        return format!("{}_{{{}}}", part(head), digits);
    }
    part(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prints_like_sympy() {
        let mut a = Arena::new();
        let r = a.new_param("R");
        let m = a.new_param("m");
        let th = a.new_coord("theta");
        let thd = a.sym(Symbol::Speed(0));
        let half = a.rational(Rational::HALF);
        let r2 = a.powi(r, 2);
        let v2 = a.powi(thd, 2);
        let s = a.func(Func::Sin, th);
        let t = a.mul(&[half, m, r2, v2, s]);
        assert_eq!(
            a.to_sympy(t),
            "R**2*m*sin(theta(t))*Derivative(theta(t), t)**2/2"
        );
        let x = a.sub(r, m);
        let y = a.sqrt(x);
        assert_eq!(a.to_sympy(y), "sqrt(R - m)");
        let inv = a.recip(y);
        assert_eq!(a.to_sympy(inv), "1/sqrt(R - m)");
        assert_eq!(
            a.to_latex(t),
            "\\frac{R^{2} m \\sin{\\left(\\theta \\right)} \\dot{\\theta}^{2}}{2}"
        );
    }
}
