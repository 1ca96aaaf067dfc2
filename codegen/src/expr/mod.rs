//! The symbolic engine: a hash-consed expression DAG in an arena.
//!
//! Every node is interned: building a structurally equal expression twice
//! returns the same [`ExprId`], so sharing is never lost, equality is an
//! integer compare, and memory grows with the number of *distinct*
//! subexpressions. Constructors (in `build.rs`) put expressions into a
//! canonical form as they are made: sums and products are flattened, their
//! operands ordered, numbers folded, like terms and like factors collected.
//!
//! **Invariant:** nodes are immutable once interned, and every operand of a
//! node has a smaller id than the node itself, so ids are a topological order.
//! Every traversal in this module is iterative (no recursion on expression
//! depth), so deep expressions cannot overflow the stack.

mod build;
mod diff;
mod eval;
mod number;
mod print;
mod subst;

use std::collections::HashMap;

pub use eval::{Evaluator, Inputs, pow};
pub use number::{Num, Rational};
pub use print::{Notation, SharedPrint};

/// A handle to an interned expression node in an [`Arena`].
#[derive(Copy, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct ExprId(u32);

impl ExprId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// A leaf that stands for a value supplied at evaluation time.
#[derive(Copy, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub enum Symbol {
    /// A model parameter, by its index in the parameter list.
    Param(u32),
    /// The generalized coordinate q_i(t).
    Coord(u32),
    /// Its first derivative q̇_i(t) (the generalized speed).
    Speed(u32),
    /// Its second derivative q̈_i(t).
    Accel(u32),
    /// The first-order state z_i(t) (an activation, a fiber length), whose
    /// rate the model gives.
    State(u32),
    /// The input u_i(t) (an excitation, a torque), given at evaluation time.
    Input(u32),
}

/// Unary elementary functions.
#[derive(Copy, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub enum Func {
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Exp,
    Ln,
    Abs,
    Sinh,
    Cosh,
    Tanh,
    /// The largest integer ≤ x (the angle identities reduce by whole turns).
    Floor,
}

impl Func {
    /// The name SymPy and C both use.
    pub fn name(self) -> &'static str {
        match self {
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Tan => "tan",
            Func::Asin => "asin",
            Func::Acos => "acos",
            Func::Atan => "atan",
            Func::Exp => "exp",
            Func::Ln => "log",
            Func::Abs => "Abs",
            Func::Sinh => "sinh",
            Func::Cosh => "cosh",
            Func::Tanh => "tanh",
            Func::Floor => "floor",
        }
    }

    pub fn apply(self, x: f64) -> f64 {
        match self {
            Func::Sin => x.sin(),
            Func::Cos => x.cos(),
            Func::Tan => x.tan(),
            Func::Asin => x.asin(),
            Func::Acos => x.acos(),
            Func::Atan => x.atan(),
            Func::Exp => x.exp(),
            Func::Ln => x.ln(),
            Func::Abs => x.abs(),
            Func::Sinh | Func::Cosh | Func::Tanh => crate::trig::hyperbolic(self, x),
            Func::Floor => x.floor(),
        }
    }
}

/// One node of the DAG. Operands are ids of earlier nodes.
#[derive(Clone, PartialEq, Eq, Hash, Debug)]
pub enum Node {
    Rat(Rational),
    /// An f64 that is not a small dyadic rational, stored by its bits.
    Float(u64),
    Sym(Symbol),
    /// A sum of at least two terms; a numeric term, if any, comes first.
    Add(Box<[ExprId]>),
    /// A product of at least two factors; a numeric coefficient, if any, first.
    Mul(Box<[ExprId]>),
    /// `base ** exponent`; `sqrt(x)` is `x ** (1/2)`.
    Pow(ExprId, ExprId),
    Func(Func, ExprId),
    /// `atan2(y, x)`.
    Atan2(ExprId, ExprId),
    /// Piecewise: `if cond > 0 { then } else { otherwise }`.
    Select(ExprId, ExprId, ExprId),
    /// A sum kept whole: numerically its operand (always an `Add`), but a sum
    /// or product it appears in does not flatten it. The recursive
    /// derivation builds each body's quantities from its parent's through
    /// groups, so a chain of N links stays N small sums instead of N sums of
    /// growing length.
    Group(ExprId),
    /// The result of an operation with no real value (a literal `1/0`,
    /// `sqrt(-1)`, `acos(2)`); it absorbs every operation applied to it so the
    /// model language can report it where it was written.
    Undefined,
}

/// Dependency masks of a node, used to skip work: a derivative with respect
/// to a symbol the node cannot contain is zero without a traversal.
/// Bit `i % 64` of each mask is set when symbol `i` of that kind may occur.
#[derive(Copy, Clone, Default, Debug)]
struct Deps {
    param: u64,
    coord: u64,
    speed: u64,
    accel: u64,
    state: u64,
    input: u64,
}

impl Deps {
    fn union(self, o: Deps) -> Deps {
        Deps {
            param: self.param | o.param,
            coord: self.coord | o.coord,
            speed: self.speed | o.speed,
            accel: self.accel | o.accel,
            state: self.state | o.state,
            input: self.input | o.input,
        }
    }
    fn of_symbol(s: Symbol) -> Deps {
        let bit = |i: u32| 1u64 << (i % 64);
        let mut d = Deps::default();
        match s {
            Symbol::Param(i) => d.param = bit(i),
            Symbol::Coord(i) => d.coord = bit(i),
            Symbol::Speed(i) => d.speed = bit(i),
            Symbol::Accel(i) => d.accel = bit(i),
            Symbol::State(i) => d.state = bit(i),
            Symbol::Input(i) => d.input = bit(i),
        }
        d
    }
    fn may_contain(self, s: Symbol) -> bool {
        let bit = |i: u32| 1u64 << (i % 64);
        match s {
            Symbol::Param(i) => self.param & bit(i) != 0,
            Symbol::Coord(i) => self.coord & bit(i) != 0,
            Symbol::Speed(i) => self.speed & bit(i) != 0,
            Symbol::Accel(i) => self.accel & bit(i) != 0,
            Symbol::State(i) => self.state & bit(i) != 0,
            Symbol::Input(i) => self.input & bit(i) != 0,
        }
    }
}

/// The arena that owns every expression of one model.
#[derive(Clone, Debug, Default)]
pub struct Arena {
    nodes: Vec<Node>,
    deps: Vec<Deps>,
    map: HashMap<Node, ExprId>,
    diff_memo: HashMap<(ExprId, Symbol), ExprId>,
    param_names: Vec<String>,
    coord_names: Vec<String>,
    state_names: Vec<String>,
    input_names: Vec<String>,
}

impl Arena {
    pub fn new() -> Arena {
        Arena::default()
    }

    /// Number of distinct nodes interned so far.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The heap the arena holds, in bytes, from its tables' capacities: the
    /// nodes, their dependency masks, the interning map (which keeps its own
    /// copy of each node, operand lists included) and the derivative memo.
    /// Hash tables count one control byte a bucket, as hashbrown's do.
    pub fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        let operands: usize = self
            .nodes
            .iter()
            .map(|n| match n {
                Node::Add(xs) | Node::Mul(xs) => xs.len() * size_of::<ExprId>(),
                _ => 0,
            })
            .sum();
        let names: usize = [
            &self.param_names,
            &self.coord_names,
            &self.state_names,
            &self.input_names,
        ]
        .iter()
        .flat_map(|v| v.iter())
        .map(|s| s.capacity() + size_of::<String>())
        .sum();
        self.nodes.capacity() * size_of::<Node>()
            + self.deps.capacity() * size_of::<Deps>()
            + self.map.capacity() * (size_of::<(Node, ExprId)>() + 1)
            + self.diff_memo.capacity() * (size_of::<((ExprId, Symbol), ExprId)>() + 1)
            + 2 * operands
            + names
    }

    pub fn node(&self, e: ExprId) -> &Node {
        &self.nodes[e.index()]
    }

    /// Operands of `e` (empty for leaves).
    pub fn operands(&self, e: ExprId) -> Vec<ExprId> {
        match self.node(e) {
            Node::Add(xs) | Node::Mul(xs) => xs.to_vec(),
            Node::Pow(a, b) | Node::Atan2(a, b) => vec![*a, *b],
            Node::Func(_, a) | Node::Group(a) => vec![*a],
            Node::Select(c, a, b) => vec![*c, *a, *b],
            _ => Vec::new(),
        }
    }

    /// Declares a new parameter and returns its symbol expression.
    pub fn new_param(&mut self, name: &str) -> ExprId {
        let i = self.param_names.len() as u32;
        self.param_names.push(name.to_string());
        self.sym(Symbol::Param(i))
    }

    /// Declares a new generalized coordinate and returns q_i(t).
    pub fn new_coord(&mut self, name: &str) -> ExprId {
        let i = self.coord_names.len() as u32;
        self.coord_names.push(name.to_string());
        self.sym(Symbol::Coord(i))
    }

    /// Declares a new first-order state z_i(t).
    pub fn new_state(&mut self, name: &str) -> ExprId {
        let i = self.state_names.len() as u32;
        self.state_names.push(name.to_string());
        self.sym(Symbol::State(i))
    }

    /// Declares a new input u_i(t).
    pub fn new_input(&mut self, name: &str) -> ExprId {
        let i = self.input_names.len() as u32;
        self.input_names.push(name.to_string());
        self.sym(Symbol::Input(i))
    }

    pub fn state_names(&self) -> &[String] {
        &self.state_names
    }

    pub fn input_names(&self) -> &[String] {
        &self.input_names
    }

    pub fn param_names(&self) -> &[String] {
        &self.param_names
    }

    pub fn coord_names(&self) -> &[String] {
        &self.coord_names
    }

    /// The numeric value of `e` when it is a number node.
    pub fn as_num(&self, e: ExprId) -> Option<Num> {
        match self.node(e) {
            Node::Rat(r) => Some(Num::Rat(*r)),
            Node::Float(bits) => Some(Num::Float(f64::from_bits(*bits))),
            _ => None,
        }
    }

    pub fn is_undefined(&self, e: ExprId) -> bool {
        matches!(self.node(e), Node::Undefined)
    }

    pub fn is_zero(&self, e: ExprId) -> bool {
        self.as_num(e).is_some_and(Num::is_zero)
    }

    /// True when `e` contains no symbol at all (a constant such as √2).
    pub fn is_constant(&self, e: ExprId) -> bool {
        self.is_parameter_only(e) && self.deps[e.index()].param == 0
    }

    /// True when `e` contains no coordinate, speed, acceleration, state or
    /// input: its value is fixed by the parameters alone.
    pub fn is_parameter_only(&self, e: ExprId) -> bool {
        let d = self.deps[e.index()];
        d.coord == 0 && d.speed == 0 && d.accel == 0 && d.state == 0 && d.input == 0
    }

    /// True when `e` contains a first-order state or an input, whose time
    /// derivatives the chain rule of [`Arena::time_derivative`] does not know.
    pub fn has_state_or_input(&self, e: ExprId) -> bool {
        let d = self.deps[e.index()];
        d.state != 0 || d.input != 0
    }

    /// True when `e` may contain symbol `s` (false means it certainly does not).
    pub fn may_contain(&self, e: ExprId, s: Symbol) -> bool {
        self.deps[e.index()].may_contain(s)
    }

    /// True when `e` contains any acceleration q̈.
    pub fn has_accel(&self, e: ExprId) -> bool {
        self.deps[e.index()].accel != 0
    }

    fn intern(&mut self, node: Node) -> ExprId {
        if let Some(&id) = self.map.get(&node) {
            return id;
        }
        let deps = match &node {
            Node::Sym(s) => Deps::of_symbol(*s),
            Node::Add(xs) | Node::Mul(xs) => xs
                .iter()
                .fold(Deps::default(), |d, x| d.union(self.deps[x.index()])),
            Node::Pow(a, b) | Node::Atan2(a, b) => self.deps[a.index()].union(self.deps[b.index()]),
            Node::Func(_, a) | Node::Group(a) => self.deps[a.index()],
            Node::Select(c, a, b) => self.deps[c.index()]
                .union(self.deps[a.index()])
                .union(self.deps[b.index()]),
            _ => Deps::default(),
        };
        let id = ExprId(u32::try_from(self.nodes.len()).expect("more than 2^32 expression nodes"));
        self.nodes.push(node.clone());
        self.deps.push(deps);
        self.map.insert(node, id);
        id
    }

    /// Every node reachable from `roots`, operands before users (ascending ids).
    pub fn reachable(&self, roots: &[ExprId]) -> Vec<ExprId> {
        let mut seen = vec![false; self.nodes.len()];
        let mut stack: Vec<ExprId> = roots.to_vec();
        let mut out = Vec::new();
        while let Some(e) = stack.pop() {
            if std::mem::replace(&mut seen[e.index()], true) {
                continue;
            }
            out.push(e);
            stack.extend(self.operands(e));
        }
        // Operands always have smaller ids than their users.
        out.sort_unstable();
        out
    }
}
