//! The bottom-up rewrite the DAG-to-DAG passes (`collect.rs`, `factor.rs`)
//! share: every node reachable from the roots is rebuilt once, children
//! first, from its operands' rewritten ids.

use std::collections::HashMap;

use crate::expr::{Arena, ExprId, Node};

/// The new id of every node rewritten so far.
pub(super) type Rewritten = HashMap<ExprId, ExprId>;

/// Rebuilds the DAG under `roots` and returns the new roots. `hook(arena,
/// node, done)` rebuilds the nodes its pass changes (their operands' new
/// ids are in `done`); for the others it answers `None`, and the node is
/// rebuilt as it was.
pub(super) fn bottom_up(
    a: &mut Arena,
    roots: &[ExprId],
    mut hook: impl FnMut(&mut Arena, ExprId, &Rewritten) -> Option<ExprId>,
) -> Vec<ExprId> {
    let mut done: Rewritten = HashMap::new();
    for n in a.reachable(roots) {
        let new = match hook(a, n, &done) {
            Some(x) => x,
            None => rebuild(a, n, &done),
        };
        done.insert(n, new);
    }
    roots.iter().map(|r| done[r]).collect()
}

/// The node with its operands replaced by their new ids.
fn rebuild(a: &mut Arena, n: ExprId, done: &Rewritten) -> ExprId {
    let get = |x: &ExprId| done[x];
    match a.node(n).clone() {
        Node::Add(xs) => {
            let v: Vec<ExprId> = xs.iter().map(get).collect();
            a.add(&v)
        }
        Node::Mul(xs) => {
            let v: Vec<ExprId> = xs.iter().map(get).collect();
            a.mul(&v)
        }
        Node::Pow(b, x) => a.pow(get(&b), get(&x)),
        Node::Func(f, x) => a.func(f, get(&x)),
        Node::Atan2(y, x) => a.atan2(get(&y), get(&x)),
        Node::Select(c, x, y) => a.select(get(&c), get(&x), get(&y)),
        Node::Group(x) => a.group(get(&x)),
        _ => n,
    }
}
