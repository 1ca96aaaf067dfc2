//! The order of a function's statements, chosen to keep few values live.
//!
//! Lowering emits temporaries in the DAG's id order, which is the order the
//! mechanics built them: a tree's kinematics for every joint, then every
//! body's inertia and wrench, then the solve. Past the registers every live
//! value is a spill, and on x86 a spill or reload with a stack offset over
//! 127 bytes is a 9–10 byte instruction: in the 3-D 20-link chain's rhs
//! they were 60 % of its 110 KB of machine code, which runs from L2 at
//! about 0.3 ns per operation (the N = 12 chain, in L1i, at 0.17).
//!
//! This pass is a list scheduler: of the statements whose operands are
//! ready, it takes the one that leaves the fewest values live (values it
//! defines that something reads, minus operands it reads last), the
//! earliest in the old order among equals. Values do not change (each
//! statement computes what it did), so neither do the results' bits.
//! Stores and checks keep their order among themselves; sin/cos pairs
//! the lowering made stay side by side where both are ready together.

use std::collections::BTreeSet;

use super::Stmt;

/// Past this many values live at once a function is worth reordering (and
/// its checks worth moving, `checks.rs`). The zoo's functions keep at most
/// 35 live, and reordering them cost 2–5 % (the dependent chains they make
/// are what bounds them, not spills); the chains of tests/peers/tree_bench.py
/// keep 60 to 420.
pub(super) const CROWDED: usize = 64;

/// The most values live at once in the statements' order.
pub(super) fn max_live(stmts: &[Stmt]) -> usize {
    let u: Vec<Vec<u32>> = stmts.iter().map(Stmt::vars_read).collect();
    let mut last = std::collections::HashMap::new();
    for (i, us) in u.iter().enumerate() {
        for &v in us {
            last.insert(v, i);
        }
    }
    let (mut live, mut most) = (0usize, 0usize);
    for (i, s) in stmts.iter().enumerate() {
        live += defs(s).iter().filter(|v| last.contains_key(v)).count();
        most = most.max(live);
        live -= u[i].iter().filter(|v| last[v] == i).count();
    }
    most
}

/// The variables a statement defines.
fn defs(s: &Stmt) -> Vec<u32> {
    match s {
        Stmt::Let { var, .. } => vec![*var],
        Stmt::SinCos { sin, cos, .. } => vec![*sin, *cos],
        _ => Vec::new(),
    }
}

fn is_pure(s: &Stmt) -> bool {
    matches!(s, Stmt::Let { .. } | Stmt::SinCos { .. })
}

/// Reorders `stmts` for register pressure (see the module comment).
pub(super) fn by_pressure(stmts: &mut Vec<Stmt>) {
    let n = stmts.len();
    if n < 3 {
        return;
    }
    let d: Vec<Vec<u32>> = stmts.iter().map(defs).collect();
    let u: Vec<Vec<u32>> = stmts.iter().map(Stmt::vars_read).collect();
    let n_vars = d
        .iter()
        .chain(&u)
        .flatten()
        .map(|&v| v as usize + 1)
        .max()
        .unwrap_or(0);
    let mut def_at = vec![usize::MAX; n_vars];
    for (i, ds) in d.iter().enumerate() {
        for &v in ds {
            def_at[v as usize] = i;
        }
    }
    let mut users: Vec<Vec<usize>> = vec![Vec::new(); n_vars];
    for (i, us) in u.iter().enumerate() {
        for &v in us {
            users[v as usize].push(i);
        }
    }
    // Dependences: on the definitions read, and each store or check on the
    // one before it.
    let mut succs: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut indeg = vec![0usize; n];
    let mut last_anchor: Option<usize> = None;
    for i in 0..n {
        let mut preds: Vec<usize> = u[i]
            .iter()
            .map(|&v| def_at[v as usize])
            .filter(|&p| p != usize::MAX)
            .collect();
        if !is_pure(&stmts[i]) {
            preds.extend(last_anchor);
            last_anchor = Some(i);
        }
        preds.sort_unstable();
        preds.dedup();
        for p in preds {
            succs[p].push(i);
            indeg[i] += 1;
        }
    }
    let mut remaining: Vec<usize> = users.iter().map(Vec::len).collect();
    let born: Vec<i64> = d
        .iter()
        .map(|ds| ds.iter().filter(|&&v| remaining[v as usize] > 0).count() as i64)
        .collect();
    let mut kills: Vec<i64> = u
        .iter()
        .map(|us| us.iter().filter(|&&v| remaining[v as usize] == 1).count() as i64)
        .collect();
    let score = |i: usize, kills: &[i64]| born[i] - kills[i];
    let mut ready: BTreeSet<(i64, usize)> = (0..n)
        .filter(|&i| indeg[i] == 0)
        .map(|i| (score(i, &kills), i))
        .collect();
    let mut done = vec![false; n];
    let mut order = Vec::with_capacity(n);
    // Two sin/cos statements side by side share the two-lane kernel (the
    // emitters pair adjacent independent ones): one the lowering paired
    // takes its partner along when the partner is ready too. Nothing else
    // gathers them (gathering sin/cos statements lengthened the dependent
    // chain of double_pendulum's rhs, 36 → 43 ns), though two may meet.
    let mut pair_of = vec![usize::MAX; n];
    let mut k = 0;
    while k + 1 < n {
        if let (Stmt::SinCos { .. }, Stmt::SinCos { .. }) = (&stmts[k], &stmts[k + 1])
            && !u[k + 1].iter().any(|v| d[k].contains(v))
        {
            pair_of[k] = k + 1;
            pair_of[k + 1] = k;
            k += 2;
        } else {
            k += 1;
        }
    }
    let mut partner: Option<usize> = None;
    loop {
        let i = match partner.take() {
            Some(j) => {
                ready.remove(&(score(j, &kills), j));
                j
            }
            None => match ready.pop_first() {
                Some((_, i)) => i,
                None => break,
            },
        };
        done[i] = true;
        order.push(i);
        for &v in &u[i] {
            let r = &mut remaining[v as usize];
            *r -= 1;
            if *r == 1 {
                // The one reader left now reads v last.
                let s = users[v as usize]
                    .iter()
                    .copied()
                    .find(|&s| !done[s])
                    .expect("one reader left");
                let was = ready.remove(&(score(s, &kills), s));
                kills[s] += 1;
                if was {
                    ready.insert((score(s, &kills), s));
                }
            }
        }
        for &s in &succs[i] {
            indeg[s] -= 1;
            if indeg[s] == 0 {
                ready.insert((score(s, &kills), s));
            }
        }
        let j = pair_of[i];
        if j != usize::MAX && indeg[j] == 0 && !done[j] {
            partner = Some(j);
        }
    }
    assert_eq!(order.len(), n, "the statements form a DAG");
    let mut old: Vec<Option<Stmt>> = std::mem::take(stmts).into_iter().map(Some).collect();
    *stmts = order
        .into_iter()
        .map(|i| old[i].take().expect("each statement once"))
        .collect();
}

#[cfg(test)]
mod tests {
    use super::super::{Expr, Input};
    use super::*;

    fn let_(var: u32, value: Expr) -> Stmt {
        Stmt::Let { var, value }
    }

    fn sum(vars: &[u32]) -> Expr {
        Expr::Sum(vars.iter().map(|&v| (false, Expr::Var(v))).collect())
    }

    fn x(i: u32) -> Expr {
        Expr::Input(Input::Coord(i))
    }

    #[test]
    fn a_value_is_computed_when_its_reader_can_follow() {
        // t0, t1 read by t4 only; t2, t3 by t5: the old order keeps four
        // values live, the new one two.
        let mut s = vec![
            let_(0, x(0)),
            let_(1, x(1)),
            let_(2, x(2)),
            let_(3, x(3)),
            let_(4, sum(&[0, 1])),
            let_(5, sum(&[2, 3])),
            Stmt::Store {
                slot: 0,
                value: sum(&[4, 5]),
            },
        ];
        by_pressure(&mut s);
        let vars: Vec<Option<u32>> = s
            .iter()
            .map(|s| match s {
                Stmt::Let { var, .. } => Some(*var),
                _ => None,
            })
            .collect();
        assert_eq!(
            vars,
            vec![Some(0), Some(1), Some(4), Some(2), Some(3), Some(5), None]
        );
    }

    #[test]
    fn live_values_are_counted_from_definition_to_last_use() {
        let s = vec![
            let_(0, x(0)),
            let_(1, x(1)),
            let_(2, sum(&[0, 1])),
            let_(3, x(2)),
            Stmt::Store {
                slot: 0,
                value: sum(&[2, 3]),
            },
        ];
        // t0 and t1 die where t2 is born, but all three are live there.
        assert_eq!(max_live(&s), 3);
    }

    #[test]
    fn stores_and_checks_keep_their_order_and_follow_their_operands() {
        let mut s = vec![
            let_(0, x(0)),
            let_(1, x(1)),
            Stmt::Store {
                slot: 1,
                value: Expr::Var(1),
            },
            Stmt::Store {
                slot: 0,
                value: Expr::Var(0),
            },
            Stmt::RequirePivot {
                value: Expr::Var(0),
                scale: None,
                code: 1,
            },
        ];
        by_pressure(&mut s);
        let pos = |f: &dyn Fn(&Stmt) -> bool| s.iter().position(f).expect("present");
        let store1 = pos(&|s| matches!(s, Stmt::Store { slot: 1, .. }));
        let store0 = pos(&|s| matches!(s, Stmt::Store { slot: 0, .. }));
        let check = pos(&|s| matches!(s, Stmt::RequirePivot { .. }));
        let def0 = pos(&|s| matches!(s, Stmt::Let { var: 0, .. }));
        let def1 = pos(&|s| matches!(s, Stmt::Let { var: 1, .. }));
        assert!(def1 < store1 && store1 < store0 && store0 < check && def0 < store0);
    }

    /// A random straight-line program: lets and sin/cos statements reading
    /// earlier variables, with stores and pivot checks among them.
    fn random_program(choices: &[(u8, u16, u16)]) -> Vec<Stmt> {
        let mut stmts = Vec::new();
        let mut defined: Vec<u32> = Vec::new();
        let mut next = 0u32;
        let mut slot = 0u32;
        for &(kind, a, b) in choices {
            let pick = |k: u16, defined: &[u32]| -> Expr {
                if defined.is_empty() {
                    x(k as u32 % 3)
                } else {
                    Expr::Var(defined[k as usize % defined.len()])
                }
            };
            let (ea, eb) = (pick(a, &defined), pick(b, &defined));
            match kind % 6 {
                0..=2 => {
                    stmts.push(let_(next, Expr::Sum(vec![(false, ea), (true, eb)])));
                    defined.push(next);
                    next += 1;
                }
                3 => {
                    stmts.push(Stmt::SinCos {
                        sin: next,
                        cos: next + 1,
                        arg: ea,
                    });
                    defined.extend([next, next + 1]);
                    next += 2;
                }
                4 => {
                    stmts.push(Stmt::Store { slot, value: ea });
                    slot += 1;
                }
                // A code of its own, so that every statement is distinct.
                _ => stmts.push(Stmt::RequirePivot {
                    value: ea,
                    scale: Some(eb),
                    code: stmts.len() as i32,
                }),
            }
        }
        stmts
    }

    proptest::proptest! {
        #[test]
        fn the_order_is_a_permutation_that_keeps_every_dependence_and_every_pair(
            choices in proptest::collection::vec((0u8..6, 0u16..1000, 0u16..1000), 0..120)
        ) {
            let old = random_program(&choices);
            let mut new = old.clone();
            by_pressure(&mut new);
            proptest::prop_assert_eq!(new.len(), old.len());
            let at = |s: &Stmt| old.iter().position(|o| o == s).expect("a statement of the old program");
            let mut seen = vec![false; old.len()];
            for s in &new {
                let i = at(s);
                proptest::prop_assert!(!seen[i]);
                seen[i] = true;
            }
            // Every read after its definition.
            let mut defined = std::collections::HashSet::new();
            for s in &new {
                for v in s.vars_read() {
                    proptest::prop_assert!(defined.contains(&v), "t{} read before it is defined", v);
                }
                defined.extend(defs(s));
            }
            // Stores and checks in their old order.
            let anchors = |p: &[Stmt]| -> Vec<usize> {
                p.iter().filter(|s| !is_pure(s)).map(at).collect()
            };
            let kept = anchors(&new);
            let mut sorted = kept.clone();
            sorted.sort_unstable();
            proptest::prop_assert_eq!(kept, sorted);
            // A pair the emitters fuse (adjacent sin/cos, the second not
            // reading the first) stays adjacent when both were ready together.
            let pos: Vec<usize> = (0..old.len())
                .map(|i| new.iter().position(|s| *s == old[i]).expect("present"))
                .collect();
            let mut k = 0;
            while k + 1 < old.len() {
                if let (Stmt::SinCos { .. }, Stmt::SinCos { .. }) = (&old[k], &old[k + 1])
                    && !old[k + 1].vars_read().iter().any(|v| defs(&old[k]).contains(v))
                {
                    if old[k].vars_read().is_empty() && old[k + 1].vars_read().is_empty() {
                        proptest::prop_assert_eq!(pos[k].abs_diff(pos[k + 1]), 1);
                    }
                    k += 2;
                } else {
                    k += 1;
                }
            }
        }
    }
}
