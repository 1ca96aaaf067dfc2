//! Lowering the DAG to straight-line statements.

// Matrix code reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

use std::collections::{HashMap, HashSet};

use super::{
    CODE_NON_FINITE, Expr, Function, Input, Kind, Program, Stmt, Test, articulated, solve,
};
use crate::expr::{Arena, Evaluator, ExprId, Func, Inputs, Node, Num, Rational, Symbol};
use crate::mechanics::tree::Articulated;
use crate::model::Model;

/// The rhs with q̈ from M's unrolled LDLᵀ.
fn rhs_by_ldlt(
    arena: &mut Arena,
    consts: &mut Consts,
    mass_matrix: &[ExprId],
    forcing: &[ExprId],
    rates: &[ExprId],
) -> Function {
    let n = forcing.len();
    let mut roots = Vec::new();
    for i in 0..n {
        for j in i..n {
            roots.push(mass_matrix[i * n + j]);
        }
    }
    roots.extend(forcing);
    roots.extend(rates);
    let mut lw = Lowerer::new(arena, consts, Mode::Step);
    let values = lw.values(&roots);
    let mut m = vec![vec![Expr::Lit(0.0); n]; n];
    let mut it = values.into_iter();
    for i in 0..n {
        for j in i..n {
            let v = it.next().expect("one value per root");
            m[i][j] = v.clone();
            m[j][i] = v;
        }
    }
    let f: Vec<Expr> = it.by_ref().take(n).collect();
    let zdot: Vec<Expr> = it.collect();
    let mut stmts = std::mem::take(&mut lw.stmts);
    let mut n_vars = lw.n_vars;
    let qdd = solve::ldlt(&mut stmts, &mut n_vars, &m, &f, &mut |k| lw.recip_const(k));
    lw.stmts = stmts;
    lw.n_vars = n_vars;
    finish_rhs(lw, qdd, zdot)
}

/// The rhs with q̈ from the articulated-body solve over the tree.
fn rhs_by_articulated(
    arena: &mut Arena,
    consts: &mut Consts,
    art: &Articulated,
    rates: &[ExprId],
) -> Function {
    let mut roots = art.values();
    let n_tree = roots.len();
    roots.extend(rates);
    let mut lw = Lowerer::new(arena, consts, Mode::Step);
    let mut values = lw.values(&roots);
    let zdot = values.split_off(n_tree);
    let blocks = art.with_values(values);
    let mut stmts = std::mem::take(&mut lw.stmts);
    let mut n_vars = lw.n_vars;
    let qdd = articulated::solve(&mut stmts, &mut n_vars, &blocks, &mut |k| lw.recip_const(k));
    lw.stmts = stmts;
    lw.n_vars = n_vars;
    let mut f = finish_rhs(lw, qdd, zdot);
    articulated::drop_unused(&mut f.stmts);
    f
}

/// The last step of every function. One too big for the registers (a long
/// chain's rhs) gets its checks last and its statements ordered for
/// pressure; the others stay as lowered.
fn settle(functions: &mut [Function]) {
    for f in functions {
        if super::schedule::max_live(&f.stmts) > super::schedule::CROWDED {
            super::checks::defer(f);
            super::schedule::by_pressure(&mut f.stmts);
        }
    }
}

/// Stores [q̇; q̈; ż] and checks them.
fn finish_rhs(mut lw: Lowerer<'_>, qdd: Vec<Expr>, zdot: Vec<Expr>) -> Function {
    let n = qdd.len();
    let nz = zdot.len();
    for i in 0..n {
        lw.stmts.push(Stmt::Store {
            slot: i as u32,
            value: Expr::Input(Input::Speed(i as u32)),
        });
    }
    for (i, v) in qdd.into_iter().chain(zdot).enumerate() {
        lw.stmts.push(Stmt::Store {
            slot: (n + i) as u32,
            value: v,
        });
    }
    lw.stmts.push(Stmt::RequireFiniteOutputs {
        code: CODE_NON_FINITE,
    });
    Function {
        kind: Kind::Rhs,
        stmts: lw.stmts,
        n_out: 2 * n + nz,
        n_vars: lw.n_vars,
        pattern: None,
    }
}

/// `check_parameters`: every constraint on parameters alone, lowered like
/// `prepare` (on `p`), one condition statement each. Constraints that
/// involve the configuration are not part of it.
fn check_parameters(
    arena: &mut Arena,
    consts: &mut Consts,
    model: &Model,
) -> (Function, Vec<String>) {
    let checked: Vec<&crate::model::Constraint> = model
        .constraints
        .iter()
        .filter(|c| {
            arena.is_parameter_only(c.expr) && c.scale.is_none_or(|s| arena.is_parameter_only(s))
        })
        .collect();
    let mut roots = Vec::new();
    for c in &checked {
        roots.push(c.expr);
        roots.extend(c.scale);
    }
    let mut lw = Lowerer::new(arena, consts, Mode::Prepare);
    let mut values = lw.values(&roots).into_iter();
    for (index, c) in checked.iter().enumerate() {
        let value = values.next().expect("one value per constraint");
        let scale = c.scale.map(|_| values.next().expect("its scale"));
        let test = match c.kind {
            crate::model::CondKind::Positive => Test::Positive,
            crate::model::CondKind::NonNegative => Test::NonNegative,
            crate::model::CondKind::Zero => Test::Zero,
        };
        lw.stmts.push(Stmt::RequireCondition {
            value,
            test,
            scale,
            index: index as u32,
        });
    }
    let f = Function {
        kind: Kind::CheckParameters,
        stmts: std::mem::take(&mut lw.stmts),
        n_out: 0,
        n_vars: lw.n_vars,
        pattern: None,
    };
    (f, checked.iter().map(|c| c.description.clone()).collect())
}

/// Inline subtrees deeper than this get a temporary, which bounds both the
/// emitted line length and the recursion of `build`.
const MAX_INLINE_DEPTH: u32 = 12;

/// The parameter-only expressions hoisted into `prepare`, by index in `c`.
#[derive(Clone, Default)]
pub(super) struct Consts {
    ids: Vec<ExprId>,
    index: HashMap<ExprId, u32>,
}

impl Consts {
    fn get(&mut self, e: ExprId) -> u32 {
        if let Some(&k) = self.index.get(&e) {
            return k;
        }
        let k = self.ids.len() as u32;
        self.ids.push(e);
        self.index.insert(e, k);
        k
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Mode {
    /// A per-step function: parameter-only subexpressions are constants.
    Step,
    /// `prepare`: parameters are the inputs.
    Prepare,
}

pub(super) fn build(
    model: &Model,
    derivatives: super::Derivatives,
    solve: Option<super::RhsSolve>,
) -> Program {
    let mut arena = model.arena.clone();
    let mut consts = Consts::default();
    let n = model.nq();
    // Common factors out of sums, over everything the step functions compute.
    let energy = arena.add2(model.kinetic_energy, model.potential_energy);
    let mut all: Vec<ExprId> = model.mass_matrix.clone();
    all.extend(&model.forcing);
    all.push(energy);
    all.extend(model.outputs.iter().map(|o| o.expr));
    all.extend(&model.state_rates);
    let all = super::collect::collect_sums(&mut arena, &all);
    let all = super::factor::factor_sums(&mut arena, &all);
    let (mass_matrix, rest) = all.split_at(n * n);
    let (forcing, rest) = rest.split_at(n);
    let (energy, rest) = (rest[0], &rest[1..]);
    let (outs, rates) = rest.split_at(model.outputs.len());
    let (outs, rates) = (outs.to_vec(), rates.to_vec());
    let nz = rates.len();
    let mut functions = Vec::new();

    let mm = Lowerer::new(&mut arena, &mut consts, Mode::Step).store_all(
        mass_matrix,
        Kind::MassMatrix,
        true,
    );
    functions.push(mm);
    let fo =
        Lowerer::new(&mut arena, &mut consts, Mode::Step).store_all(forcing, Kind::Forcing, true);
    functions.push(fo);

    // rhs: M's upper triangle and f as values, then the unrolled LDLᵀ; for
    // a tree also the articulated-body solve, and the shorter one is kept.
    use super::RhsSolve;
    let tree = model
        .articulated
        .as_ref()
        .filter(|_| solve != Some(RhsSolve::Ldlt));
    let mut ldlt_ops = 0;
    let (rhs, rhs_solve) = match tree {
        Some(art) if solve == Some(RhsSolve::Articulated) => (
            rhs_by_articulated(&mut arena, &mut consts, art, &rates),
            RhsSolve::Articulated,
        ),
        Some(art) => {
            // The arena is shared (lowering only looks nodes up); the
            // constants are not, so the loser leaves none in prepare.
            let mut c2 = consts.clone();
            let by_ldlt = rhs_by_ldlt(&mut arena, &mut consts, mass_matrix, forcing, &rates);
            let by_tree = rhs_by_articulated(&mut arena, &mut c2, art, &rates);
            ldlt_ops = by_ldlt.op_counts().total();
            if by_tree.op_counts().total() < by_ldlt.op_counts().total() {
                consts = c2;
                (by_tree, RhsSolve::Articulated)
            } else {
                (by_ldlt, RhsSolve::Ldlt)
            }
        }
        None => (
            rhs_by_ldlt(&mut arena, &mut consts, mass_matrix, forcing, &rates),
            RhsSolve::Ldlt,
        ),
    };
    functions.push(rhs);

    functions.push(Lowerer::new(&mut arena, &mut consts, Mode::Step).store_all(
        &[energy],
        Kind::Energy,
        true,
    ));
    functions.push(Lowerer::new(&mut arena, &mut consts, Mode::Step).store_all(
        &outs,
        Kind::Outputs,
        true,
    ));
    settle(&mut functions);

    // The derivatives cost about NX rhs's: far over the budget, Auto does
    // not build them only to drop them (1 s for the 3-D 20-link chain).
    let rhs_ops = functions
        .iter()
        .find(|f| f.kind == Kind::Rhs)
        .map_or(0, |f| f.op_counts().total());
    // They solve with M's LDLᵀ factors whichever solve the rhs took, so an
    // articulated rhs counts as the LDLᵀ one (the planar 20-link chain's:
    // 1,992 operations against 5,540; its derivatives measure 144,593).
    let estimate = rhs_ops.max(ldlt_ops) * (2 * n + nz);
    let status = if derivatives == super::Derivatives::Off {
        super::DerivativeStatus::NotRequested
    } else if derivatives == super::Derivatives::Auto && estimate > 4 * super::DERIVATIVE_BUDGET {
        super::DerivativeStatus::OverBudget {
            operations: estimate,
            estimated: true,
        }
    } else {
        // Built on copies, so leaving them out leaves no trace (no
        // constants of theirs in prepare).
        let mut darena = arena.clone();
        let mut dconsts = consts.clone();
        let mut fs = super::jacobian::functions(
            &mut darena,
            &mut dconsts,
            mass_matrix,
            forcing,
            &rates,
            model.inputs.len(),
        );
        settle(&mut fs);
        let operations: usize = fs.iter().map(|f| f.op_counts().total()).sum();
        if derivatives == super::Derivatives::Auto && operations > super::DERIVATIVE_BUDGET {
            super::DerivativeStatus::OverBudget {
                operations,
                estimated: false,
            }
        } else {
            functions.extend(fs);
            arena = darena;
            consts = dconsts;
            super::DerivativeStatus::Generated
        }
    };

    let croots = consts.ids.clone();
    let mut prep = Lowerer::new(&mut arena, &mut consts, Mode::Prepare).store_all(
        &croots,
        Kind::Prepare,
        false,
    );
    prep.n_out = croots.len();
    let (check, constraints) = check_parameters(&mut arena, &mut consts, model);
    let mut last = [prep, check];
    settle(&mut last);
    let [prep, check] = last;
    functions.insert(0, prep);
    functions.push(check);

    Program {
        derivatives: status,
        nodes: arena.len(),
        arena_bytes: arena.heap_bytes(),
        constraints,
        trig: crate::trig::Trig::default(),
        formulation: model.formulation.name(),
        rhs_solve,
        model_name: model.name.clone(),
        source_file: model.file.clone(),
        nq: n,
        nz,
        nu: model.inputs.len(),
        states: model
            .states
            .iter()
            .map(|z| (z.name.clone(), z.initial_value))
            .collect(),
        inputs: model
            .inputs
            .iter()
            .map(|u| (u.name.clone(), u.default))
            .collect(),
        np: model.parameters.len(),
        nc: croots.len(),
        ny: model.outputs.len(),
        coordinates: model
            .coordinates
            .iter()
            .map(|c| (c.name.clone(), c.initial_value, c.initial_speed))
            .collect(),
        parameters: model
            .parameters
            .iter()
            .map(|p| (p.name.clone(), p.default))
            .collect(),
        outputs: model.outputs.iter().map(|o| o.name.clone()).collect(),
        functions,
    }
}

pub(super) struct Lowerer<'a> {
    arena: &'a mut Arena,
    consts: &'a mut Consts,
    mode: Mode,
    pub(super) stmts: Vec<Stmt>,
    pub(super) n_vars: u32,
    temps: HashSet<ExprId>,
    var_of: HashMap<ExprId, u32>,
    /// Temporaries that hold their node's value negated: the sign is left
    /// for the readers (sums and products) to absorb.
    negated: HashSet<u32>,
    /// Roots whose values other code reuses (`values`): their temporaries
    /// keep a product's sign in its constant, where it costs nothing.
    value_roots: HashSet<ExprId>,
    /// Set while such a root's value is built, for the first product built
    /// in it to take (the root itself when it is a product; a term of it
    /// when it is a sum, which is as correct, only a different choice).
    sign_into_constant: bool,
    /// Set while such a root that is a product is built: a negative sign
    /// left over goes into its literal factor (−4·x, not −(4·x)), so that
    /// the value needs no negation of its own.
    sign_into_literal: bool,
    /// sin(u) ↔ cos(u) when both are needed.
    partner: HashMap<ExprId, ExprId>,
    /// x → the node x^(1/2), when other half-integer powers of x can reuse it.
    sqrt_of: HashMap<ExprId, ExprId>,
    literal_cache: HashMap<ExprId, f64>,
}

impl<'a> Lowerer<'a> {
    pub(super) fn new(arena: &'a mut Arena, consts: &'a mut Consts, mode: Mode) -> Self {
        Lowerer {
            arena,
            consts,
            mode,
            stmts: Vec::new(),
            n_vars: 0,
            temps: HashSet::new(),
            var_of: HashMap::new(),
            negated: HashSet::new(),
            value_roots: HashSet::new(),
            sign_into_constant: false,
            sign_into_literal: false,
            partner: HashMap::new(),
            sqrt_of: HashMap::new(),
            literal_cache: HashMap::new(),
        }
    }

    /// A function storing each root into its output slot.
    fn store_all(mut self, roots: &[ExprId], kind: Kind, check_finite: bool) -> Function {
        self.schedule(roots, false);
        for (slot, &r) in roots.iter().enumerate() {
            let mut value = self.operand(r);
            // A lone root that got a temporary (for depth), defined by the
            // last statement: store its value rather than `let t = …; t`.
            let (neg, bare) = match &value {
                Expr::Neg(x) => (true, &**x),
                x => (false, x),
            };
            if let (Expr::Var(v), Some(Stmt::Let { var, .. })) = (bare, self.stmts.last())
                && v == var
                && roots.len() == 1
                && let Some(Stmt::Let { value: inner, .. }) = self.stmts.pop()
            {
                value = if neg {
                    Expr::Neg(Box::new(inner))
                } else {
                    inner
                };
            }
            self.stmts.push(Stmt::Store {
                slot: slot as u32,
                value,
            });
        }
        if check_finite {
            self.stmts.push(Stmt::RequireFiniteOutputs {
                code: CODE_NON_FINITE,
            });
        }
        Function {
            kind,
            stmts: self.stmts,
            n_out: roots.len(),
            n_vars: self.n_vars,
            pattern: None,
        }
    }

    /// Schedules `roots` and returns each as a leaf expression (a temporary,
    /// an input or a literal), for code that uses them further.
    pub(super) fn values(&mut self, roots: &[ExprId]) -> Vec<Expr> {
        self.value_roots.extend(roots.iter().copied());
        self.schedule(roots, true);
        roots
            .iter()
            .map(|&r| match self.operand(r) {
                // A leaf for the caller to reuse: the negation done once.
                x @ Expr::Neg(_) => {
                    let var = self.fresh();
                    self.stmts.push(Stmt::Let { var, value: x });
                    Expr::Var(var)
                }
                x => x,
            })
            .collect()
    }

    /// The constant 1/c[k], itself a constant from prepare.
    pub(super) fn recip_const(&mut self, k: u32) -> u32 {
        let node = self.consts.ids[k as usize];
        let r = self.arena.recip(node);
        self.consts.get(r)
    }

    fn has_symbols(&self, e: ExprId) -> bool {
        !self.arena.is_parameter_only(e)
            || self
                .arena
                .reachable(&[e])
                .iter()
                .any(|&n| matches!(self.arena.node(n), Node::Sym(_)))
    }

    fn is_literal(&mut self, e: ExprId) -> bool {
        if self.literal_cache.contains_key(&e) {
            return true;
        }
        if !self.arena.is_parameter_only(e) {
            return false;
        }
        if let Some(n) = self.arena.as_num(e) {
            self.literal_cache.insert(e, n.to_f64());
            return true;
        }
        if self.has_symbols(e) {
            return false;
        }
        let v = Evaluator::new(self.arena, &[e]).eval(&Inputs::default())[0];
        self.literal_cache.insert(e, v);
        true
    }

    fn is_leaf(&mut self, e: ExprId) -> bool {
        match self.arena.node(e) {
            Node::Sym(_) | Node::Rat(_) | Node::Float(_) => true,
            _ => match self.mode {
                Mode::Step => self.arena.is_parameter_only(e),
                Mode::Prepare => self.is_literal(e),
            },
        }
    }

    fn leaf(&mut self, e: ExprId) -> Expr {
        if let Node::Sym(s) = self.arena.node(e) {
            return Expr::Input(match *s {
                Symbol::Coord(i) => Input::Coord(i),
                Symbol::Speed(i) => Input::Speed(i),
                Symbol::State(i) => Input::State(i),
                Symbol::Input(i) => Input::U(i),
                Symbol::Param(i) if self.mode == Mode::Prepare => Input::Param(i),
                Symbol::Param(_) => Input::Const(self.consts.get(e)),
                Symbol::Accel(_) => unreachable!("M and f have no accelerations"),
            });
        }
        if self.is_literal(e) {
            return Expr::Lit(self.literal_cache[&e]);
        }
        Expr::Input(Input::Const(self.consts.get(e)))
    }

    /// A leaf with the sign of a negative parameter-only product taken out:
    /// −2k is the constant 2k, subtracted, so it shares 2k's entry of `c`.
    fn signed_leaf(&mut self, e: ExprId) -> (bool, Expr) {
        if self.mode == Mode::Step
            && !self.is_literal(e)
            && let Node::Mul(fs) = self.arena.node(e).clone()
            && let Some(c) = self.arena.as_num(fs[0])
            && c.is_negative()
        {
            let mut g = fs.to_vec();
            g[0] = self.arena.num(c.times(Num::Rat(Rational::MINUS_ONE)));
            let pos = self.arena.mul(&g);
            return (true, self.leaf(pos));
        }
        (false, self.leaf(e))
    }

    /// Decides which nodes get temporaries, then emits them in id order.
    fn schedule(&mut self, roots: &[ExprId], roots_are_values: bool) {
        // Reachable non-leaf nodes and their use counts.
        let mut uses: HashMap<ExprId, u32> = HashMap::new();
        let mut stack: Vec<ExprId> = Vec::new();
        for &r in roots {
            if !self.is_leaf(r) {
                *uses.entry(r).or_default() += if roots_are_values { 2 } else { 1 };
                stack.push(r);
            }
        }
        let mut seen: HashSet<ExprId> = HashSet::new();
        while let Some(e) = stack.pop() {
            if !seen.insert(e) {
                continue;
            }
            for c in self.arena.operands(e) {
                if !self.is_leaf(c) {
                    *uses.entry(c).or_default() += 1;
                    stack.push(c);
                }
            }
        }
        let mut order: Vec<ExprId> = seen.into_iter().collect();
        order.sort_unstable();
        let present: HashSet<ExprId> = order.iter().copied().collect();
        let mut depth: HashMap<ExprId, u32> = HashMap::new();
        // Bases a power reads twice: temporaries whoever reads them.
        let mut forced: HashSet<ExprId> = HashSet::new();
        for &e in &order {
            let mut temp = uses[&e] >= 2;
            match self.arena.node(e).clone() {
                Node::Func(f @ (Func::Sin | Func::Cos), u) => {
                    let other = if f == Func::Sin { Func::Cos } else { Func::Sin };
                    if let Some(p) = self.arena_lookup_func(other, u)
                        && present.contains(&p)
                    {
                        self.partner.insert(e, p);
                        temp = true;
                    }
                }
                Node::Pow(b, x) => {
                    if let Some(n) = self.arena.as_num(x)
                        && needs_base_twice(n)
                        && present.contains(&b)
                    {
                        self.temps.insert(b);
                        forced.insert(b);
                        depth.insert(b, 0);
                    }
                    // x^(k/2) next to sqrt(x): one sqrt, the rest by products.
                    if let Some(n) = self.arena.as_num(x)
                        && !n.is_one()
                        && n.times(Num::Rat(Rational::integer(2))).to_f64().fract() == 0.0
                        && n.to_f64().fract() != 0.0
                    {
                        let h = self.arena.rational(Rational::HALF);
                        let s = self.arena.pow(b, h);
                        if present.contains(&s) && s != e {
                            self.sqrt_of.insert(b, s);
                            self.temps.insert(s);
                        }
                    }
                }
                _ => {}
            }
            let d = 1 + self
                .arena
                .operands(e)
                .iter()
                .map(|c| depth.get(c).copied().unwrap_or(0))
                .max()
                .unwrap_or(0);
            if temp || d > MAX_INLINE_DEPTH {
                self.temps.insert(e);
            }
            let d = if self.temps.contains(&e) { 0 } else { d };
            depth.insert(e, d);
        }
        // Partners of temporaries are temporaries too.
        for (a, b) in self.partner.clone() {
            self.temps.insert(a);
            self.temps.insert(b);
        }
        self.repeat_in_branches(roots, &order, &forced);
        for e in order {
            if !self.temps.contains(&e) || self.var_of.contains_key(&e) {
                continue;
            }
            // A group is its operand: share the operand's temporary.
            if let Node::Group(x) = *self.arena.node(e)
                && let Some(&v) = self.var_of.get(&x)
            {
                self.var_of.insert(e, v);
                continue;
            }
            if let Some(&p) = self.partner.get(&e) {
                let (sin, cos) = if matches!(self.arena.node(e), Node::Func(Func::Sin, _)) {
                    (e, p)
                } else {
                    (p, e)
                };
                let Node::Func(_, u) = *self.arena.node(e) else {
                    unreachable!("partners are functions")
                };
                let arg = self.operand(u);
                let (vs, vc) = (self.fresh(), self.fresh());
                self.var_of.insert(sin, vs);
                self.var_of.insert(cos, vc);
                self.stmts.push(Stmt::SinCos {
                    sin: vs,
                    cos: vc,
                    arg,
                });
                continue;
            }
            self.emit_temporary(e);
        }
    }

    /// In prepare, a temporary that only the branches of choices read, one
    /// operation over values at hand, is repeated in them instead: as a
    /// statement it would run on every call, in a branch only when that is
    /// taken (the backends evaluate a choice's branches lazily). Prepare's
    /// choices are guards whose fallbacks hardly run (sphere_muscle_wrapped
    /// loses an atan2). Not in the state's functions: there both sides of a
    /// wrap run often, and a value two readers share in the taken side ran
    /// twice (elbow_wrap's rhs 3–8 % slower, measured).
    fn repeat_in_branches(&mut self, roots: &[ExprId], order: &[ExprId], forced: &HashSet<ExprId>) {
        if self.mode != Mode::Prepare {
            return;
        }
        // What every call computes: the roots and the temporaries'
        // operands, through inlined nodes, short of a choice's branches.
        let mut read = HashSet::new();
        let mut stack: Vec<ExprId> = roots.to_vec();
        for &t in order.iter().filter(|t| self.temps.contains(t)) {
            stack.extend(self.arena.operands(t));
        }
        let mut open = HashSet::new();
        while let Some(e) = stack.pop() {
            if self.is_leaf(e) || !open.insert(e) {
                continue;
            }
            read.insert(e);
            if self.temps.contains(&e) {
                continue;
            }
            match *self.arena.node(e) {
                Node::Select(c, _, _) => stack.push(c),
                _ => stack.extend(self.arena.operands(e)),
            }
        }
        let mut repeated: HashSet<ExprId> = HashSet::new();
        for &e in order {
            if !self.temps.contains(&e)
                || read.contains(&e)
                || self.partner.contains_key(&e)
                || self.sqrt_of.values().any(|&s| s == e)
                || forced.contains(&e)
                || matches!(self.arena.node(e), Node::Group(_))
            {
                continue;
            }
            let at_hand =
                self.arena.operands(e).into_iter().all(|c| {
                    self.is_leaf(c) || (self.temps.contains(&c) && !repeated.contains(&c))
                });
            if at_hand {
                self.temps.remove(&e);
                repeated.insert(e);
            }
        }
    }

    /// Emits a scheduled temporary ahead of its id order, for a user that
    /// needs it sooner (its operands are older than that user, so ready).
    fn ensure_emitted(&mut self, e: ExprId) {
        if self.var_of.contains_key(&e) || !self.temps.contains(&e) {
            return;
        }
        self.emit_temporary(e);
    }

    /// `let t = value`, with a negative value's sign kept out of it.
    fn emit_temporary(&mut self, e: ExprId) {
        self.sign_into_constant = self.value_roots.contains(&e);
        self.sign_into_literal =
            self.sign_into_constant && matches!(self.arena.node(e), Node::Mul(_));
        let (neg, value) = self.build_signed(e);
        self.sign_into_constant = false;
        self.sign_into_literal = false;
        let var = self.fresh();
        if neg {
            self.negated.insert(var);
        }
        self.var_of.insert(e, var);
        self.stmts.push(Stmt::Let { var, value });
    }

    /// A temporary as an operand, with its sign.
    fn var_signed(&self, v: u32) -> (bool, Expr) {
        (self.negated.contains(&v), Expr::Var(v))
    }

    fn arena_lookup_func(&mut self, f: Func, u: ExprId) -> Option<ExprId> {
        // Interning is idempotent, so asking for the node finds it if it exists;
        // a node created here is simply never reachable.
        Some(self.arena.func(f, u))
    }

    fn fresh(&mut self) -> u32 {
        self.n_vars += 1;
        self.n_vars - 1
    }

    /// An expression for `e` as an operand: a leaf, a temporary, or inline.
    fn operand(&mut self, e: ExprId) -> Expr {
        if self.is_leaf(e) {
            return self.leaf(e);
        }
        if let Some(&v) = self.var_of.get(&e) {
            return match self.var_signed(v) {
                (true, x) => Expr::Neg(Box::new(x)),
                (false, x) => x,
            };
        }
        self.build(e)
    }

    /// An operand with its sign taken out, for a product to absorb.
    fn operand_signed(&mut self, e: ExprId) -> (bool, Expr) {
        if self.is_leaf(e) {
            return self.signed_leaf(e);
        }
        if let Some(&v) = self.var_of.get(&e) {
            return self.var_signed(v);
        }
        self.build_signed(e)
    }

    fn build(&mut self, e: ExprId) -> Expr {
        let (neg, x) = self.build_signed(e);
        if neg { Expr::Neg(Box::new(x)) } else { x }
    }

    /// The expression with its sign taken out, so sums can subtract.
    fn build_signed(&mut self, e: ExprId) -> (bool, Expr) {
        match self.arena.node(e).clone() {
            Node::Add(terms) => self.sum_signed(&terms),
            Node::Group(x) => self.operand_signed(x),
            Node::Mul(fs) => self.product(&fs),
            // The shared sqrt itself.
            Node::Pow(b, _) if self.sqrt_of.get(&b) == Some(&e) => {
                (false, Expr::Sqrt(Box::new(self.operand(b))))
            }
            Node::Pow(b, x) => (false, self.power(b, x)),
            // |−x| = |x|: the operand's sign goes.
            Node::Func(Func::Abs, u) => (
                false,
                Expr::Call(Func::Abs, Box::new(self.operand_signed(u).1)),
            ),
            Node::Func(f, u) => (false, Expr::Call(f, Box::new(self.operand(u)))),
            Node::Atan2(y, x) => (
                false,
                Expr::Atan2(Box::new(self.operand(y)), Box::new(self.operand(x))),
            ),
            Node::Select(c, a, b) => (
                false,
                Expr::Select(
                    Box::new(self.operand(c)),
                    Box::new(self.operand(a)),
                    Box::new(self.operand(b)),
                ),
            ),
            _ => (false, self.leaf(e)),
        }
    }

    /// A term of a sum, with its sign.
    fn term(&mut self, t: ExprId) -> (bool, Expr) {
        if self.is_leaf(t) {
            return match self.signed_leaf(t) {
                (true, x) => (true, x),
                (false, Expr::Lit(v)) if v < 0.0 => (true, Expr::Lit(-v)),
                (_, x) => (false, x),
            };
        }
        if let Some(&v) = self.var_of.get(&t) {
            return self.var_signed(v);
        }
        self.build_signed(t)
    }

    /// A sum with its sign taken out (see `build_signed`).
    fn sum_signed(&mut self, terms: &[ExprId]) -> (bool, Expr) {
        // Parameter-only terms are summed once, in prepare.
        let (fixed, varying): (Vec<ExprId>, Vec<ExprId>) = terms
            .iter()
            .partition(|&&t| self.mode == Mode::Step && self.arena.is_parameter_only(t));
        let mut out: Vec<(bool, Expr)> = Vec::new();
        if !fixed.is_empty() {
            let g = if fixed.len() == 1 {
                fixed[0]
            } else {
                self.arena.add(&fixed)
            };
            out.push(self.term(g));
        }
        for t in varying {
            out.push(self.term(t));
        }
        if let Some(k) = out.iter().position(|t| !t.0) {
            let first = out.remove(k);
            out.insert(0, first);
        } else {
            // Every term subtracted: −(a + b) for the sum's user to absorb
            // (negation is exact, so −a − b and −(a + b) are the same bits).
            for t in &mut out {
                t.0 = false;
            }
            if out.len() == 1 {
                return (true, out.pop().expect("one term").1);
            }
            return (true, Expr::Sum(out));
        }
        if out.len() == 1 {
            return out.pop().expect("one term");
        }
        (false, Expr::Sum(out))
    }

    fn product(&mut self, fs: &[ExprId]) -> (bool, Expr) {
        let into_constant = std::mem::take(&mut self.sign_into_constant);
        let into_literal = std::mem::take(&mut self.sign_into_literal);
        let mut coeff = Num::Rat(Rational::ONE);
        let mut fixed: Vec<ExprId> = Vec::new();
        let mut varying: Vec<ExprId> = Vec::new();
        for &f in fs {
            if let Some(n) = self.arena.as_num(f) {
                coeff = coeff.times(n);
            } else if self.mode == Mode::Step && self.arena.is_parameter_only(f) {
                fixed.push(f);
            } else {
                varying.push(f);
            }
        }
        let mut neg;
        let mut num: Vec<Expr> = Vec::new();
        if fixed.is_empty() {
            neg = coeff.is_negative();
            let mag = coeff.to_f64().abs();
            if mag != 1.0 {
                num.push(Expr::Lit(mag));
            }
        } else {
            // The coefficient and the parameter-only factors are one
            // constant, positive: its sign goes to the term, so that c·x and
            // −c·x share one entry of `c` (negation is exact: same bits).
            neg = coeff.is_negative() && !into_constant;
            let c = if neg {
                self.arena.num(coeff.times(Num::Rat(Rational::MINUS_ONE)))
            } else {
                self.arena.num(coeff)
            };
            let mut g = fixed.clone();
            g.push(c);
            let g = self.arena.mul(&g);
            num.push(self.leaf(g));
        }
        let mut den: Vec<Expr> = Vec::new();
        for f in varying {
            if let Node::Pow(b, x) = self.arena.node(f).clone()
                && !self.var_of.contains_key(&f)
                && let Some(n) = self.arena.as_num(x)
                && n.is_negative()
            {
                let pos = self.arena.num(n.times(Num::Rat(Rational::MINUS_ONE)));
                den.push(self.power(b, pos));
                continue;
            }
            let (n, x) = self.operand_signed(f);
            neg ^= n;
            num.push(x);
        }
        if into_literal && neg && num.len() > 1 {
            if let Expr::Lit(m) = num[0] {
                num[0] = Expr::Lit(-m);
                neg = false;
            } else if !fixed.is_empty() {
                // A negated temporary among the factors: the constant's own
                // negative, an entry of `c` that costs nothing per call.
                let c = coeff.times(Num::Rat(Rational::MINUS_ONE));
                let mut g = fixed;
                g.push(self.arena.num(c));
                let g = self.arena.mul(&g);
                num[0] = self.leaf(g);
                neg = false;
            }
        }
        let numer = match num.len() {
            0 => Expr::Lit(1.0),
            1 => num.pop().expect("one factor"),
            _ => Expr::Mul(num),
        };
        let value = match den.len() {
            0 => numer,
            1 => Expr::Div(Box::new(numer), Box::new(den.pop().expect("one factor"))),
            _ => Expr::Div(Box::new(numer), Box::new(Expr::Mul(den))),
        };
        (neg, value)
    }

    /// `b^x`: multiplication chains for integers, sqrt for halves.
    fn power(&mut self, b: ExprId, x: ExprId) -> Expr {
        // A negated temporary t: (−t)^k is t^k, negated for odd k.
        let temp = if self.is_leaf(b) {
            None
        } else {
            self.var_of.get(&b).copied()
        };
        let (neg, bare) = match temp {
            Some(v) => self.var_signed(v),
            None => (false, self.operand(b)),
        };
        let base = if neg {
            Expr::Neg(Box::new(bare.clone()))
        } else {
            bare.clone()
        };
        let Some(n) = self.arena.as_num(x) else {
            let e = self.operand(x);
            return Expr::Powf(Box::new(base), Box::new(e));
        };
        let twice = n.times(Num::Rat(Rational::integer(2)));
        match (n, twice) {
            // Repeated squaring doubles the relative error at each step: a
            // chain only up to the 64th power (as the DAG's evaluator does),
            // powf beyond (q^(3·10⁹) was 2e-7 off by squaring).
            (Num::Rat(r), _) if r.is_integer() && r.numer().unsigned_abs() <= 64 => {
                let k = r.numer();
                let p = self.chain(bare, k.unsigned_abs());
                let p = if neg && k % 2 != 0 {
                    Expr::Neg(Box::new(p))
                } else {
                    p
                };
                if k < 0 {
                    Expr::Div(Box::new(Expr::Lit(1.0)), Box::new(p))
                } else {
                    p
                }
            }
            (_, Num::Rat(r2)) if r2.is_integer() && r2.numer().unsigned_abs() <= 64 => {
                let k = r2.numer();
                let s = match self.sqrt_of.get(&b).copied() {
                    Some(node) => {
                        self.ensure_emitted(node);
                        self.operand(node)
                    }
                    None => Expr::Sqrt(Box::new(base.clone())),
                };
                let whole = (k.unsigned_abs() - 1) / 2;
                let p = if whole == 0 {
                    s
                } else {
                    Expr::Mul(vec![self.chain(base, whole), s])
                };
                if k < 0 {
                    Expr::Div(Box::new(Expr::Lit(1.0)), Box::new(p))
                } else {
                    p
                }
            }
            _ => Expr::Powf(Box::new(base), Box::new(Expr::Lit(n.to_f64()))),
        }
    }

    /// base^k by multiplication: a product for small k, repeated squaring
    /// through temporaries beyond.
    fn chain(&mut self, base: Expr, k: u64) -> Expr {
        match k {
            0 => Expr::Lit(1.0),
            1..=4 => {
                if k == 1 {
                    base
                } else {
                    Expr::Mul(vec![base; k as usize])
                }
            }
            _ => {
                let mut acc: Option<Expr> = None;
                let mut sq = base;
                let mut k = k;
                loop {
                    if k & 1 == 1 {
                        acc = Some(match acc {
                            None => sq.clone(),
                            Some(a) => Expr::Mul(vec![a, sq.clone()]),
                        });
                    }
                    k >>= 1;
                    if k == 0 {
                        break;
                    }
                    let v = self.fresh();
                    self.stmts.push(Stmt::Let {
                        var: v,
                        value: Expr::Mul(vec![sq.clone(), sq]),
                    });
                    sq = Expr::Var(v);
                }
                acc.expect("k > 0")
            }
        }
    }
}

/// Whether `b^n` reads `b` more than once when lowered.
fn needs_base_twice(n: Num) -> bool {
    let twice = n.times(Num::Rat(Rational::integer(2))).to_f64();
    let k = n.to_f64().abs();
    (k >= 2.0 && k == k.trunc()) || (twice == twice.trunc() && twice.abs() >= 3.0)
}
