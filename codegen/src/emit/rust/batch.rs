//! `rhs_batch`: the rhs of many states at once, as the C backend's
//! `<model>_rhs_batch` (see `emit/c/batch.rs` for the layout and the
//! reasons). The rhs's statements are printed once more over arrays of `L`
//! lanes, each statement a loop over the lanes, which LLVM turns into vector
//! instructions; every lane runs the arithmetic of `rhs`, so each state gets
//! the bits `rhs` gives it.

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};

use super::super::At;
use super::super::{StatementBackend, walk};
use super::{PIVOT_TOLERANCE, Program, Test, error, expr, lit, receiver, var};
use crate::optimize::{Expr, Function, Input, ZERO_TOLERANCE};
use crate::trig::Trig;

/// `LANES`, `rhs_batch` and `rhs_lanes`, for the model's impl block.
pub(in crate::emit) fn tokens(p: &Program, f: &Function) -> TokenStream {
    if p.nx() == 0 {
        return quote!();
    }
    let u = Literal::usize_unsuffixed;
    let (nx, nu, nc) = (u(p.nx()), u(p.nu), u(p.nc));
    let [x_arg, u_arg, c_arg] = super::state_args(f);
    let lanes = f.op_counts().total() <= crate::optimize::BATCH_LANES_BUDGET;
    let (try_block, lanes_fn) = if lanes {
        let mut b = Lanes {
            p,
            ts: TokenStream::new(),
        };
        walk(p, f, &mut b);
        let body = b.ts;
        (
            quote! {
                if n - k >= L {
                    let block = |v: &[f64], i: usize| -> [f64; L] {
                        ::core::array::from_fn(|l| v[i * n + k..][..L][l])
                    };
                    let xs: [[f64; L]; #nx] = ::core::array::from_fn(|i| block(x, i));
                    let us: [[f64; L]; #nu] = ::core::array::from_fn(|i| block(u, i));
                    if let Ok(out) = Self::rhs_lanes::<L>(&xs, &us, c) {
                        for (i, lanes) in out.iter().enumerate() {
                            xdot[i * n + k..i * n + k + L].copy_from_slice(lanes);
                        }
                        k += L;
                        continue;
                    }
                }
            },
            quote! {
                /// [`Self::rhs`] over `L` states, lane by lane.
                #[inline]
                #[allow(clippy::needless_range_loop)]
                fn rhs_lanes<const L: usize>(#x_arg: &[[f64; L]; #nx], #u_arg: &[[f64; L]; #nu], #c_arg: &[f64; #nc]) -> Result<[[f64; L]; #nx], ::sinew::Error> {
                    let mut xdot = [[0.0; L]; #nx];
                    #body
                    Ok(xdot)
                }
            },
        )
    } else {
        // Over the budget: one state after the other.
        (quote!(), quote!())
    };
    quote! {
        /// States per block of [`Self::rhs_batch`]: one AVX-512 vector of
        /// doubles, or two AVX2 ones.
        pub const LANES: usize = if cfg!(target_feature = "avx512f") { 8 } else { 4 };

        /// ẋ for n states at once, in structure-of-arrays layout: component i
        /// of state k is `x[i * n + k]` (i < NX), likewise `u[i * n + k]`
        /// (i < NU) and `xdot[i * n + k]`, so n = `x.len() / NX`. The states
        /// go [`Self::LANES`] at a time through vector instructions, each with
        /// the bits [`Self::rhs`] gives it. The error names the first state
        /// that fails; the states before it are written.
        pub fn rhs_batch(t: f64, x: &[f64], u: &[f64], c: &[f64; #nc], xdot: &mut [f64]) -> Result<(), ::sinew::BatchError> {
            const L: usize = if cfg!(target_feature = "avx512f") { 8 } else { 4 };
            let n = ::sinew::batch_len(x.len(), u.len(), xdot.len(), #nx, #nu)?;
            let mut k = 0;
            while k < n {
                #try_block
                // The last states, or a block in which one fails: one at a time.
                let end = n.min(k + L);
                while k < end {
                    let xs: [f64; #nx] = ::core::array::from_fn(|i| x[i * n + k]);
                    let us: [f64; #nu] = ::core::array::from_fn(|i| u[i * n + k]);
                    let out = Self::rhs(t, &xs, &us, c).map_err(|error| ::sinew::BatchError { state: k, error })?;
                    for (i, v) in out.iter().enumerate() {
                        xdot[i * n + k] = *v;
                    }
                    k += 1;
                }
            }
            Ok(())
        }

        #lanes_fn
    }
}

/// The Rust spelling of each statement over the lanes.
struct Lanes<'a> {
    p: &'a Program,
    ts: TokenStream,
}

const AT: At = At::LANES_RHS;

/// Whether `e` differs between lanes (reads a temporary, a state or an
/// input); one that does not is computed once.
fn varies(e: &Expr) -> bool {
    e.any(|x| {
        matches!(
            x,
            Expr::Var(_)
                | Expr::Input(
                    Input::Coord(_)
                        | Input::Speed(_)
                        | Input::State(_)
                        | Input::U(_)
                        | Input::Rate(_)
                )
        )
    })
}

/// A temporary or a state's lanes as a whole array, for a plain copy.
fn whole_lanes(p: &Program, e: &Expr) -> Option<TokenStream> {
    let (name, k) = match e {
        Expr::Var(v) => {
            let v = var(*v);
            return Some(quote!(#v));
        }
        Expr::Input(Input::Coord(k)) => ("x", *k as usize),
        Expr::Input(Input::Speed(k)) => ("x", p.nq + *k as usize),
        Expr::Input(Input::State(k)) => ("x", 2 * p.nq + *k as usize),
        Expr::Input(Input::U(k)) => ("u", *k as usize),
        _ => return None,
    };
    let name = format_ident!("{name}");
    let k = Literal::usize_unsuffixed(k);
    Some(quote!(#name[#k]))
}

impl StatementBackend for Lanes<'_> {
    fn bind(&mut self, v: u32, value: &Expr) {
        let (v, e) = (var(v), expr(self.p, AT, value));
        self.ts
            .extend(if let Some(whole) = whole_lanes(self.p, value) {
                quote!(let #v = #whole;)
            } else if varies(value) {
                quote! {
                    let mut #v = [0.0; L];
                    for l in 0..L {
                        #v[l] = #e;
                    }
                }
            } else {
                quote!(let #v = [#e; L];)
            });
    }

    fn sin_cos(&mut self, sin: u32, cos: u32, arg: &Expr) {
        let (s, c) = (var(sin), var(cos));
        self.ts.extend(if self.p.trig == Trig::Kernel {
            let a = expr(self.p, AT, arg);
            let both = format_ident!("sc{sin}");
            let lane = if varies(arg) {
                format_ident!("l")
            } else {
                format_ident!("_l")
            };
            quote! {
                let #both = Self::sincos::<L>(::core::array::from_fn(|#lane| #a));
                let #s: [f64; L] = ::core::array::from_fn(|l| #both[l].0);
                let #c: [f64; L] = ::core::array::from_fn(|l| #both[l].1);
            }
        } else {
            let a = receiver(self.p, AT, arg);
            quote! {
                let mut #s = [0.0; L];
                let mut #c = [0.0; L];
                for l in 0..L {
                    (#s[l], #c[l]) = #a.sin_cos();
                }
            }
        });
    }

    fn sin_cos_pair(&mut self, [(s0, c0, a0), (s1, c1, a1)]: [(u32, u32, &Expr); 2]) {
        // The lanes are the states here; each angle is one kernel call.
        self.sin_cos(s0, c0, a0);
        self.sin_cos(s1, c1, a1);
    }

    fn store(&mut self, slot: u32, value: &Expr) {
        let e = expr(self.p, AT, value);
        let i = Literal::usize_unsuffixed(slot as usize);
        self.ts
            .extend(if let Some(whole) = whole_lanes(self.p, value) {
                quote!(xdot[#i] = #whole;)
            } else if varies(value) {
                quote! {
                    for l in 0..L {
                        xdot[#i][l] = #e;
                    }
                }
            } else {
                quote!(xdot[#i] = [#e; L];)
            });
    }

    fn require_pivot(&mut self, value: &Expr, scale: Option<&Expr>, code: i32) {
        let v = receiver(self.p, AT, value);
        let err = error(code);
        let failed = match scale {
            Some(sc) => {
                let sc = expr(self.p, AT, sc);
                let tol = lit(PIVOT_TOLERANCE);
                quote!(#v <= #tol * f64::abs(#sc) || #v.is_nan())
            }
            None => quote!(#v <= 0.0 || #v.is_nan()),
        };
        let varies = varies(value) || scale.is_some_and(varies);
        self.ts.extend(if varies {
            quote! {
                for l in 0..L {
                    if #failed {
                        return Err(#err);
                    }
                }
            }
        } else {
            quote! {
                if #failed {
                    return Err(#err);
                }
            }
        });
    }

    fn require_condition(&mut self, value: &Expr, test: Test, scale: Option<&Expr>, index: u32) {
        let v = expr(self.p, AT, value);
        let i = Literal::usize_unsuffixed(index as usize);
        let failed = match test {
            Test::Positive => quote!(v <= 0.0),
            Test::NonNegative => quote!(v < 0.0),
            Test::Zero => {
                let tol = lit(ZERO_TOLERANCE);
                let s = scale.map_or(quote!(1.0), |s| {
                    let s = expr(self.p, AT, s);
                    quote!(f64::max(1.0, f64::abs(#s)))
                });
                quote!(f64::abs(v) > #tol * #s)
            }
        };
        let check = quote! {
            let v: f64 = #v;
            if #failed || v.is_nan() {
                return Err(::sinew::Error::InvalidParameters {
                    constraint: Self::CONSTRAINTS[#i],
                });
            }
        };
        self.ts
            .extend(if varies(value) || scale.is_some_and(varies) {
                quote!(for l in 0..L { #check })
            } else {
                check
            });
    }

    fn require_finite_outputs(&mut self, n_out: usize, code: i32) {
        if n_out == 0 {
            return;
        }
        let err = error(code);
        self.ts.extend(quote! {
            if !xdot.iter().flatten().all(|v| v.is_finite()) {
                return Err(#err);
            }
        });
    }
}
