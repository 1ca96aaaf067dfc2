//! A compiled tape: the optimized straight-line program, flattened into
//! register instructions and interpreted in a tight loop. It evaluates a
//! model with no compiler at hand (the `simulate` command) and gives the same
//! numbers as the generated code, operation for operation.

use super::{
    CODE_INVALID_PARAMETERS, Expr, Function, Input, Kind, PIVOT_TOLERANCE, Program, Stmt, Test,
    ZERO_TOLERANCE,
};
use crate::expr::Func;
use crate::trig::{Trig, sin_cos};

/// Where an instruction reads a value.
#[derive(Clone, Copy, Debug)]
enum Src {
    Reg(u32),
    Coord(u32),
    Speed(u32),
    State(u32),
    U(u32),
    Rate(u32),
    Const(u32),
    Param(u32),
    Lit(f64),
}

#[derive(Clone, Copy, Debug)]
enum Op {
    Copy(Src),
    Add(Src, Src),
    Sub(Src, Src),
    Neg(Src),
    Mul(Src, Src),
    Div(Src, Src),
    Sqrt(Src),
    Call(Func, Src),
    Atan2(Src, Src),
    Powf(Src, Src),
    Select(Src, Src, Src),
}

#[derive(Clone, Copy, Debug)]
enum Ins {
    /// reg[dst] = op
    Set(u32, Op),
    /// reg[sin], reg[cos] = sin_cos(src), by the kernel (`true`) or libm
    SinCos(u32, u32, Src, bool),
    /// out[slot] = src
    Store(u32, Src),
    /// return code unless src > tol·|scale| (or > 0 without scale)
    Pivot(Src, Option<Src>, i32),
    FiniteOutputs(i32),
    /// return CODE_INVALID_PARAMETERS unless src passes the test
    Condition(Src, Test, Option<Src>),
}

/// One function of a program, ready to run.
#[derive(Clone, Debug)]
pub struct CompiledFunction {
    pub kind: Kind,
    code: Vec<Ins>,
    n_regs: usize,
    n_out: usize,
}

/// Every function of a program, compiled for the interpreter.
#[derive(Clone, Debug)]
pub struct Tape {
    pub nq: usize,
    pub np: usize,
    pub nc: usize,
    pub ny: usize,
    functions: Vec<CompiledFunction>,
}

struct Builder {
    code: Vec<Ins>,
    next: u32,
    /// sin and cos by the kernel rather than libm.
    kernel: bool,
}

impl Builder {
    fn reg(&mut self) -> u32 {
        self.next += 1;
        self.next - 1
    }

    fn set(&mut self, op: Op) -> Src {
        let r = self.reg();
        self.code.push(Ins::Set(r, op));
        Src::Reg(r)
    }

    /// Flattens an expression tree (depth bounded by the lowering).
    fn expr(&mut self, e: &Expr, vars: &[u32]) -> Src {
        match e {
            Expr::Input(Input::Coord(i)) => Src::Coord(*i),
            Expr::Input(Input::Speed(i)) => Src::Speed(*i),
            Expr::Input(Input::State(i)) => Src::State(*i),
            Expr::Input(Input::U(i)) => Src::U(*i),
            Expr::Input(Input::Rate(i)) => Src::Rate(*i),
            Expr::Input(Input::Const(k)) => Src::Const(*k),
            Expr::Input(Input::Param(i)) => Src::Param(*i),
            Expr::Var(v) => Src::Reg(vars[*v as usize]),
            Expr::Lit(x) => Src::Lit(*x),
            Expr::Sum(ts) => {
                let mut acc: Option<Src> = None;
                for (neg, t) in ts {
                    let x = self.expr(t, vars);
                    acc = Some(match (acc, neg) {
                        (None, false) => x,
                        (None, true) => self.set(Op::Neg(x)),
                        (Some(a), false) => self.set(Op::Add(a, x)),
                        (Some(a), true) => self.set(Op::Sub(a, x)),
                    });
                }
                acc.unwrap_or(Src::Lit(0.0))
            }
            Expr::Neg(a) => {
                let x = self.expr(a, vars);
                self.set(Op::Neg(x))
            }
            Expr::Mul(fs) => {
                let mut acc: Option<Src> = None;
                for f in fs {
                    let x = self.expr(f, vars);
                    acc = Some(match acc {
                        None => x,
                        Some(a) => self.set(Op::Mul(a, x)),
                    });
                }
                acc.unwrap_or(Src::Lit(1.0))
            }
            Expr::Div(a, b) => {
                let (x, y) = (self.expr(a, vars), self.expr(b, vars));
                self.set(Op::Div(x, y))
            }
            Expr::Sqrt(a) => {
                let x = self.expr(a, vars);
                self.set(Op::Sqrt(x))
            }
            Expr::Call(f, a) => {
                let x = self.expr(a, vars);
                // A lone sin or cos is libm's, as in the generated code.
                self.set(Op::Call(*f, x))
            }
            Expr::Atan2(a, b) => {
                let (x, y) = (self.expr(a, vars), self.expr(b, vars));
                self.set(Op::Atan2(x, y))
            }
            Expr::Powf(a, b) => {
                let (x, y) = (self.expr(a, vars), self.expr(b, vars));
                self.set(Op::Powf(x, y))
            }
            Expr::Select(c, a, b) => {
                let (c, x, y) = (self.expr(c, vars), self.expr(a, vars), self.expr(b, vars));
                self.set(Op::Select(c, x, y))
            }
        }
    }
}

fn compile(f: &Function, trig: Trig) -> CompiledFunction {
    let mut b = Builder {
        code: Vec::new(),
        next: 0,
        kernel: trig == Trig::Kernel,
    };
    let mut vars = vec![0u32; f.n_vars as usize];
    for s in &f.stmts {
        match s {
            Stmt::Let { var, value } => {
                let x = b.expr(value, &vars);
                let r = b.reg();
                b.code.push(Ins::Set(r, Op::Copy(x)));
                vars[*var as usize] = r;
            }
            Stmt::SinCos { sin, cos, arg } => {
                let x = b.expr(arg, &vars);
                let (rs, rc) = (b.reg(), b.reg());
                b.code.push(Ins::SinCos(rs, rc, x, b.kernel));
                vars[*sin as usize] = rs;
                vars[*cos as usize] = rc;
            }
            Stmt::Store { slot, value } => {
                let x = b.expr(value, &vars);
                b.code.push(Ins::Store(*slot, x));
            }
            Stmt::RequirePivot { value, scale, code } => {
                let x = b.expr(value, &vars);
                let s = scale.as_ref().map(|e| b.expr(e, &vars));
                b.code.push(Ins::Pivot(x, s, *code));
            }
            Stmt::RequireFiniteOutputs { code } => b.code.push(Ins::FiniteOutputs(*code)),
            Stmt::RequireCondition {
                value, test, scale, ..
            } => {
                let x = b.expr(value, &vars);
                let s = scale.as_ref().map(|e| b.expr(e, &vars));
                b.code.push(Ins::Condition(x, *test, s));
            }
        }
    }
    CompiledFunction {
        kind: f.kind,
        code: b.code,
        n_regs: b.next as usize,
        n_out: f.n_out,
    }
}

/// Scratch space for [`Tape::run`], reused across calls so that running a
/// function does not allocate.
#[derive(Clone, Debug, Default)]
pub struct Registers(Vec<f64>);

impl Tape {
    pub fn new(p: &Program) -> Tape {
        Tape {
            nq: p.nq,
            np: p.np,
            nc: p.nc,
            ny: p.ny,
            functions: p.functions.iter().map(|f| compile(f, p.trig)).collect(),
        }
    }

    pub fn function(&self, kind: Kind) -> &CompiledFunction {
        self.functions
            .iter()
            .find(|f| f.kind == kind)
            .expect("every kind is compiled")
    }

    /// Runs one function. `q`/`qd` are the state halves (unused ones may be
    /// empty), `c` the constants, `p` the parameters (prepare only). Returns
    /// the generated code's error code on failure.
    #[allow(clippy::too_many_arguments)]
    pub fn run(
        &self,
        kind: Kind,
        q: &[f64],
        qd: &[f64],
        c: &[f64],
        p: &[f64],
        out: &mut [f64],
        regs: &mut Registers,
    ) -> Result<(), i32> {
        self.exec(kind, [q, qd, &[], &[], &[]], c, p, out, regs)
    }

    #[allow(clippy::too_many_arguments)]
    /// [`Tape::run`] on a whole state x = [q; q̇; z] (or just q, for the mass
    /// matrix) and the inputs u.
    pub fn run_state(
        &self,
        kind: Kind,
        x: &[f64],
        u: &[f64],
        c: &[f64],
        p: &[f64],
        out: &mut [f64],
        regs: &mut Registers,
    ) -> Result<(), i32> {
        let n = self.nq;
        let at = |a: usize, b: usize| &x[a.min(x.len())..b.min(x.len())];
        self.exec(
            kind,
            [at(0, n), at(n, 2 * n), at(2 * n, x.len()), u, &[]],
            c,
            p,
            out,
            regs,
        )
    }

    /// [`Tape::run_state`] for the implicit form's functions, which also
    /// read the state's rate ẋ.
    #[allow(clippy::too_many_arguments)]
    pub fn run_implicit(
        &self,
        kind: Kind,
        x: &[f64],
        xdot: &[f64],
        u: &[f64],
        c: &[f64],
        out: &mut [f64],
        regs: &mut Registers,
    ) -> Result<(), i32> {
        let n = self.nq;
        let at = |a: usize, b: usize| &x[a.min(x.len())..b.min(x.len())];
        self.exec(
            kind,
            [at(0, n), at(n, 2 * n), at(2 * n, x.len()), u, xdot],
            c,
            &[],
            out,
            regs,
        )
    }

    /// The length of a function's result.
    pub fn n_out(&self, kind: Kind) -> usize {
        self.function(kind).n_out
    }

    /// `s` = [q, q̇, z, u, ẋ].
    fn exec(
        &self,
        kind: Kind,
        [q, qd, z, u, xdot]: [&[f64]; 5],
        c: &[f64],
        p: &[f64],
        out: &mut [f64],
        regs: &mut Registers,
    ) -> Result<(), i32> {
        let f = self.function(kind);
        if regs.0.len() < f.n_regs {
            regs.0.resize(f.n_regs, 0.0);
        }
        let r = &mut regs.0;
        let get = |r: &[f64], s: Src| -> f64 {
            match s {
                Src::Reg(i) => r[i as usize],
                Src::Coord(i) => q[i as usize],
                Src::Speed(i) => qd[i as usize],
                Src::State(i) => z[i as usize],
                Src::U(i) => u[i as usize],
                Src::Rate(i) => xdot[i as usize],
                Src::Const(k) => c[k as usize],
                Src::Param(i) => p[i as usize],
                Src::Lit(x) => x,
            }
        };
        for ins in &f.code {
            match *ins {
                Ins::Set(dst, op) => {
                    let v = match op {
                        Op::Copy(a) => get(r, a),
                        Op::Add(a, b) => get(r, a) + get(r, b),
                        Op::Sub(a, b) => get(r, a) - get(r, b),
                        Op::Neg(a) => -get(r, a),
                        Op::Mul(a, b) => get(r, a) * get(r, b),
                        Op::Div(a, b) => get(r, a) / get(r, b),
                        Op::Sqrt(a) => get(r, a).sqrt(),
                        Op::Call(func, a) => func.apply(get(r, a)),
                        Op::Atan2(a, b) => get(r, a).atan2(get(r, b)),
                        Op::Powf(a, b) => get(r, a).powf(get(r, b)),
                        Op::Select(cnd, a, b) => {
                            if get(r, cnd) > 0.0 {
                                get(r, a)
                            } else {
                                get(r, b)
                            }
                        }
                    };
                    r[dst as usize] = v;
                }
                Ins::SinCos(s, co, a, kernel) => {
                    let x = get(r, a);
                    let (sv, cv) = if kernel { sin_cos(x) } else { x.sin_cos() };
                    r[s as usize] = sv;
                    r[co as usize] = cv;
                }
                Ins::Store(slot, a) => out[slot as usize] = get(r, a),
                Ins::Pivot(a, scale, code) => {
                    let d = get(r, a);
                    let tol = scale.map_or(0.0, |s| PIVOT_TOLERANCE * get(r, s).abs());
                    if d.is_nan() || d <= tol {
                        return Err(code);
                    }
                }
                Ins::Condition(a, test, scale) => {
                    let v = get(r, a);
                    let holds = match test {
                        Test::Positive => v > 0.0,
                        Test::NonNegative => v >= 0.0,
                        Test::Zero => {
                            let s = scale.map_or(1.0, |s| get(r, s).abs().max(1.0));
                            v.abs() <= ZERO_TOLERANCE * s
                        }
                    };
                    if !holds {
                        return Err(CODE_INVALID_PARAMETERS);
                    }
                }
                Ins::FiniteOutputs(code) => {
                    if out[..f.n_out].iter().any(|v| !v.is_finite()) {
                        return Err(code);
                    }
                }
            }
        }
        Ok(())
    }
}
