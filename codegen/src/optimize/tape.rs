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

/// Where an input value comes from, for the loads before a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Region {
    Coord,
    Speed,
    State,
    U,
    Rate,
    Const,
    Param,
}

/// Every operand is a register: the inputs a function reads are loaded into
/// registers first, its literals sit in registers, so each instruction is a
/// few indexed loads and no dispatch on where an operand lives.
#[derive(Clone, Copy, Debug)]
enum Ins {
    Add(u32, u32, u32),
    Sub(u32, u32, u32),
    Neg(u32, u32),
    Mul(u32, u32, u32),
    Div(u32, u32, u32),
    Sqrt(u32, u32),
    Call(u32, Func, u32),
    Atan2(u32, u32, u32),
    Powf(u32, u32, u32),
    /// reg[dst] = reg[cond] > 0 ? reg[a] : reg[b]
    Select(u32, u32, u32, u32),
    /// reg[sin], reg[cos] = sin_cos(reg[src]), by the kernel (`true`) or libm
    SinCos(u32, u32, u32, bool),
    /// out[slot] = reg[src]
    Store(u32, u32),
    /// return code unless src > tol·|scale| (or > 0 without scale)
    Pivot(u32, Option<u32>, i32),
    FiniteOutputs(i32),
    /// return CODE_INVALID_PARAMETERS unless src passes the test
    Condition(u32, Test, Option<u32>),
}

/// One function of a program, ready to run.
#[derive(Clone, Debug)]
pub struct CompiledFunction {
    pub kind: Kind,
    /// Registers 0.. hold these literals.
    literals: Vec<f64>,
    /// (register, where, index): the inputs read, loaded before the code.
    loads: Vec<(u32, Region, u32)>,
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
    literals: Vec<f64>,
    literal_reg: std::collections::HashMap<u64, u32>,
    loads: Vec<(u32, Region, u32)>,
    load_reg: std::collections::HashMap<(Region, u32), u32>,
    /// sin and cos by the kernel rather than libm.
    kernel: bool,
}

impl Builder {
    fn reg(&mut self) -> u32 {
        self.next += 1;
        self.next - 1
    }

    fn literal(&mut self, x: f64) -> u32 {
        if let Some(&r) = self.literal_reg.get(&x.to_bits()) {
            return r;
        }
        let r = self.literals.len() as u32 | LITERAL;
        self.literals.push(x);
        self.literal_reg.insert(x.to_bits(), r);
        r
    }

    fn load(&mut self, region: Region, i: u32) -> u32 {
        if let Some(&r) = self.load_reg.get(&(region, i)) {
            return r;
        }
        let r = self.reg();
        self.loads.push((r, region, i));
        self.load_reg.insert((region, i), r);
        r
    }

    fn set(&mut self, ins: impl FnOnce(u32) -> Ins) -> u32 {
        let r = self.reg();
        self.code.push(ins(r));
        r
    }

    /// Flattens an expression tree (depth bounded by the lowering).
    fn expr(&mut self, e: &Expr, vars: &[u32]) -> u32 {
        match e {
            Expr::Input(Input::Coord(i)) => self.load(Region::Coord, *i),
            Expr::Input(Input::Speed(i)) => self.load(Region::Speed, *i),
            Expr::Input(Input::State(i)) => self.load(Region::State, *i),
            Expr::Input(Input::U(i)) => self.load(Region::U, *i),
            Expr::Input(Input::Rate(i)) => self.load(Region::Rate, *i),
            Expr::Input(Input::Const(k)) => self.load(Region::Const, *k),
            Expr::Input(Input::Param(i)) => self.load(Region::Param, *i),
            Expr::Var(v) => vars[*v as usize],
            Expr::Lit(x) => self.literal(*x),
            Expr::Sum(ts) => {
                let mut acc: Option<u32> = None;
                for (neg, t) in ts {
                    let x = self.expr(t, vars);
                    acc = Some(match (acc, neg) {
                        (None, false) => x,
                        (None, true) => self.set(|d| Ins::Neg(d, x)),
                        (Some(a), false) => self.set(|d| Ins::Add(d, a, x)),
                        (Some(a), true) => self.set(|d| Ins::Sub(d, a, x)),
                    });
                }
                acc.unwrap_or_else(|| self.literal(0.0))
            }
            Expr::Neg(a) => {
                let x = self.expr(a, vars);
                self.set(|d| Ins::Neg(d, x))
            }
            Expr::Mul(fs) => {
                let mut acc: Option<u32> = None;
                for f in fs {
                    let x = self.expr(f, vars);
                    acc = Some(match acc {
                        None => x,
                        Some(a) => self.set(|d| Ins::Mul(d, a, x)),
                    });
                }
                acc.unwrap_or_else(|| self.literal(1.0))
            }
            Expr::Div(a, b) => {
                let (x, y) = (self.expr(a, vars), self.expr(b, vars));
                self.set(|d| Ins::Div(d, x, y))
            }
            Expr::Sqrt(a) => {
                let x = self.expr(a, vars);
                self.set(|d| Ins::Sqrt(d, x))
            }
            Expr::Call(f, a) => {
                let x = self.expr(a, vars);
                // A lone sin or cos is libm's, as in the generated code.
                self.set(|d| Ins::Call(d, *f, x))
            }
            Expr::Atan2(a, b) => {
                let (x, y) = (self.expr(a, vars), self.expr(b, vars));
                self.set(|d| Ins::Atan2(d, x, y))
            }
            Expr::Powf(a, b) => {
                let (x, y) = (self.expr(a, vars), self.expr(b, vars));
                self.set(|d| Ins::Powf(d, x, y))
            }
            Expr::Select(c, a, b) => {
                let (c, x, y) = (self.expr(c, vars), self.expr(a, vars), self.expr(b, vars));
                self.set(|d| Ins::Select(d, c, x, y))
            }
        }
    }
}

fn compile(f: &Function, trig: Trig) -> CompiledFunction {
    let mut b = Builder {
        code: Vec::new(),
        next: 0,
        literals: Vec::new(),
        literal_reg: Default::default(),
        loads: Vec::new(),
        load_reg: Default::default(),
        kernel: trig == Trig::Kernel,
    };
    let mut vars = vec![0u32; f.n_vars as usize];
    for s in &f.stmts {
        match s {
            Stmt::Let { var, value } => {
                // SSA: the value's register is the temporary's.
                vars[*var as usize] = b.expr(value, &vars);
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
    b.finish(f)
}

/// Marks a literal's register while building: literals are numbered apart
/// and placed first once their count is known.
const LITERAL: u32 = 1 << 31;

impl Builder {
    fn finish(self, f: &Function) -> CompiledFunction {
        let nl = self.literals.len() as u32;
        let at = |r: u32| {
            if r & LITERAL != 0 {
                r & !LITERAL
            } else {
                r + nl
            }
        };
        let code = self
            .code
            .iter()
            .map(|ins| match *ins {
                Ins::Add(d, a, b) => Ins::Add(at(d), at(a), at(b)),
                Ins::Sub(d, a, b) => Ins::Sub(at(d), at(a), at(b)),
                Ins::Neg(d, a) => Ins::Neg(at(d), at(a)),
                Ins::Mul(d, a, b) => Ins::Mul(at(d), at(a), at(b)),
                Ins::Div(d, a, b) => Ins::Div(at(d), at(a), at(b)),
                Ins::Sqrt(d, a) => Ins::Sqrt(at(d), at(a)),
                Ins::Call(d, g, a) => Ins::Call(at(d), g, at(a)),
                Ins::Atan2(d, a, b) => Ins::Atan2(at(d), at(a), at(b)),
                Ins::Powf(d, a, b) => Ins::Powf(at(d), at(a), at(b)),
                Ins::Select(d, c, a, b) => Ins::Select(at(d), at(c), at(a), at(b)),
                Ins::SinCos(s, c, a, k) => Ins::SinCos(at(s), at(c), at(a), k),
                Ins::Store(slot, a) => Ins::Store(slot, at(a)),
                Ins::Pivot(a, s, code) => Ins::Pivot(at(a), s.map(at), code),
                Ins::FiniteOutputs(code) => Ins::FiniteOutputs(code),
                Ins::Condition(a, t, s) => Ins::Condition(at(a), t, s.map(at)),
            })
            .collect();
        CompiledFunction {
            kind: f.kind,
            loads: self.loads.iter().map(|&(r, g, i)| (at(r), g, i)).collect(),
            literals: self.literals,
            code,
            n_regs: (nl + self.next) as usize,
            n_out: f.n_out,
        }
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
        let r = &mut regs.0[..f.n_regs];
        r[..f.literals.len()].copy_from_slice(&f.literals);
        for &(reg, region, i) in &f.loads {
            let from = match region {
                Region::Coord => q,
                Region::Speed => qd,
                Region::State => z,
                Region::U => u,
                Region::Rate => xdot,
                Region::Const => c,
                Region::Param => p,
            };
            r[reg as usize] = from[i as usize];
        }
        for ins in &f.code {
            match *ins {
                Ins::Add(d, a, b) => r[d as usize] = r[a as usize] + r[b as usize],
                Ins::Sub(d, a, b) => r[d as usize] = r[a as usize] - r[b as usize],
                Ins::Neg(d, a) => r[d as usize] = -r[a as usize],
                Ins::Mul(d, a, b) => r[d as usize] = r[a as usize] * r[b as usize],
                Ins::Div(d, a, b) => r[d as usize] = r[a as usize] / r[b as usize],
                Ins::Sqrt(d, a) => r[d as usize] = r[a as usize].sqrt(),
                Ins::Call(d, func, a) => r[d as usize] = func.apply(r[a as usize]),
                Ins::Atan2(d, a, b) => {
                    r[d as usize] = crate::trig::atan2(r[a as usize], r[b as usize])
                }
                Ins::Powf(d, a, b) => r[d as usize] = r[a as usize].powf(r[b as usize]),
                Ins::Select(d, cnd, a, b) => {
                    r[d as usize] = if r[cnd as usize] > 0.0 {
                        r[a as usize]
                    } else {
                        r[b as usize]
                    }
                }
                Ins::SinCos(s, co, a, kernel) => {
                    let x = r[a as usize];
                    let (sv, cv) = if kernel { sin_cos(x) } else { x.sin_cos() };
                    r[s as usize] = sv;
                    r[co as usize] = cv;
                }
                Ins::Store(slot, a) => out[slot as usize] = r[a as usize],
                Ins::Pivot(a, scale, code) => {
                    let d = r[a as usize];
                    let tol = scale.map_or(0.0, |s| PIVOT_TOLERANCE * r[s as usize].abs());
                    if d.is_nan() || d <= tol {
                        return Err(code);
                    }
                }
                Ins::Condition(a, test, scale) => {
                    let v = r[a as usize];
                    let holds = match test {
                        Test::Positive => v > 0.0,
                        Test::NonNegative => v >= 0.0,
                        Test::Zero => {
                            let s = scale.map_or(1.0, |s| r[s as usize].abs().max(1.0));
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
